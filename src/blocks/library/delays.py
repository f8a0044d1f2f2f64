"""Transport delay: the input a whole number of ticks ago."""
from __future__ import annotations

import numpy as np

from ..core import Block, Param, ops, register
from ..core.params import row_array
from .math import copy_kernel


@register
class TransportDelay(Block):
    """y[k] = u[k − n] for n = ``ticks`` of the block's samples (a delay of n·dt s, dt its
    sample time), y[k] = initial for k < n; no feedthrough, so it breaks algebraic loops as
    UnitDelay does (which is n = 1). The past inputs are n states ``x1`` (oldest) … ``xn``
    (newest), shifted by one each tick: a tick costs n copies of the input."""

    replayable = True  # kernels read and write arena views only
    summary = "delay by a whole number of ticks"
    ticks = Param(1, kind="int", minimum=1, doc="delay n, in the block's samples")
    initial = Param(0.0, kind="array", ndim=(0, 1), per_row=True,
                    doc="output for the first n ticks (units of u)")
    width = Param(None, kind="int", optional=True, minimum=1, doc="width (default: from the driver)")

    def setup(self):
        self.add_input("u", self.width, doc="input")
        self.add_output("y", self.width, like="u", depends_on=(), doc=f"input {self.ticks} ticks ago")
        initial = row_array(self, "initial")
        for i in range(1, self.ticks + 1):
            self.add_state(f"x{i}", self.width, like="u", initial=initial,
                           doc=f"input {self.ticks - i + 1} ticks ago")

    def _shifts(self, ctx) -> list[tuple[np.ndarray, np.ndarray]]:
        """(destination, source) of the update, oldest first: x1 ← x2, …, xn ← u."""
        past = [getattr(ctx, f"x{i}") for i in range(1, self.ticks + 1)]
        return list(zip(past, past[1:] + [ctx.u]))

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.x1)

    def update(self, t, ctx):
        for dst, src in self._shifts(ctx):
            np.copyto(dst, src)

    def kernels(self, ctx):
        return ([copy_kernel(ctx.y, ctx.x1)],
                [copy_kernel(dst, src) for dst, src in self._shifts(ctx)])

    def tick_ops(self, ctx):
        return ([ops.Copy(ctx.y, ctx.x1)],
                [ops.Copy(dst, src) for dst, src in self._shifts(ctx)])
