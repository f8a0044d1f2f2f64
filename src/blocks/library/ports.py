"""The boundary of a diagram used as a subsystem: its outputs (``Outport``; its inputs are
``Inport`` blocks, :mod:`blocks.library.sources`)."""
from __future__ import annotations

from functools import partial

import numpy as np

from ..core import Block, Param, register, ops


@register
class Outport(Block):
    """An output of the diagram when it is used as a subsystem (``ctl.y`` names the Outport
    ``y`` of subsystem ``ctl``): where it is included, the Outport is flattened away and ``ctl.y``
    is the signal that drives it, at no cost per tick. In a diagram run alone it passes its input
    through (y = u), and ``blocks.to_control`` makes the Outports the system's outputs."""

    summary = "output of a subsystem (y = u)"
    width = Param(None, kind="int", minimum=1, optional=True,
                  doc="signal width (default: the width of what drives it)")

    def setup(self):
        self.add_input("u", self.width, doc="the subsystem's output signal", width_param="width"
                       if self.width is not None else None)
        self.add_output("y", like="u", depends_on=("u",), doc="u, at the same tick")

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.u)

    def kernels(self, ctx):
        return [partial(np.copyto, ctx.y, ctx.u)], None

    def tick_ops(self, ctx):
        return [ops.Copy(ctx.y, ctx.u)], None
