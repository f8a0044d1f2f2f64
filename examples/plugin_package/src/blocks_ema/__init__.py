"""An example plugin: importing this module registers the block types ``ExponentialAverage``
(here) and ``Pendulum`` (a ``NonlinearSystem`` made from a ``control.nlsys``, in ``pendulum``).

The contract (README, "User block types"): a module whose import registers block types with
``blocks.core.register``; ``blocks`` imports it because the user installed it (entry point
``blocks.blocks``), named it with ``blocks --plugin blocks_ema``, or listed it, an installed
module, in a diagram's ``plugins:``.
"""
from __future__ import annotations

from functools import partial

import numpy as np

from blocks.core import Block, Param, register
from blocks.core.params import row_array

from .pendulum import Pendulum, pendulum_system  # noqa: F401  (registers Pendulum)


@register
class ExponentialAverage(Block):
    """Exponential moving average: y[k] = x[k], x[k+1] = x[k] + alpha·(u[k] − x[k]), x[0] =
    ``initial``. The output is the state, so it reads no input at the same tick (a loop through
    it needs no other delay). In z: Y/U = alpha·z⁻¹ / (1 − (1 − alpha)·z⁻¹)."""

    summary = "exponential moving average (an example plugin)"
    replayable = True  # its kernels keep everything in the arena views
    alpha = Param(0.1, minimum=0.0, maximum=1.0, per_row=True,
                  doc="weight of the newest input per tick (1: a one-tick delay)")
    initial = Param(0.0, kind="array", ndim=(0, 1), doc="x[0], the first output")

    def setup(self):
        self.add_input("u", doc="signal to average")
        self.add_output("y", like="u", depends_on=(), doc="the average so far")
        self.add_state("x", like="u", initial=self.initial, doc="the average")

    def init(self, ctx):
        ctx._alpha = row_array(self, "alpha")  # (1,), or (batch, 1) with one alpha per row
        ctx._step = np.zeros_like(ctx.x)

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.x)

    def update(self, t, ctx):
        np.subtract(ctx.u, ctx.x, out=ctx._step)
        np.multiply(ctx._step, ctx._alpha, out=ctx._step)
        np.add(ctx.x, ctx._step, out=ctx.x)

    def kernels(self, ctx):
        return ([partial(np.copyto, ctx.y, ctx.x)],
                [partial(np.subtract, ctx.u, ctx.x, ctx._step),
                 partial(np.multiply, ctx._step, ctx._alpha, ctx._step),
                 partial(np.add, ctx.x, ctx._step, ctx.x)])
