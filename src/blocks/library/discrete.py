"""Blocks with memory: unit delay, differencer (eq. 19 of Jung & Hsia), integrator."""
from __future__ import annotations

from functools import partial

import numpy as np

from ..core import Block, Param, register


@register
class UnitDelay(Block):
    """y[k] = u[k-1]; y[0] = initial. No feedthrough: it breaks algebraic loops."""

    summary = "one-sample delay"
    initial = Param(0.0, kind="array", ndim=(0, 1), doc="output at the first tick")
    width = Param(None, kind="int", optional=True, minimum=1, doc="width (default: from the driver)")

    def setup(self):
        self.add_input("u", self.width, doc="input")
        self.add_output("y", self.width, like="u", depends_on=(), doc="input one tick ago")
        self.add_state("x", self.width, like="u", initial=self.initial, doc="stored input")

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.x)

    def update(self, t, ctx):
        np.copyto(ctx.x, ctx.u)

    def kernels(self, ctx):
        return [partial(np.copyto, ctx.y, ctx.x)], [partial(np.copyto, ctx.x, ctx.u)]


@register
class Differencer(Block):
    """Backward difference y[k] = (u[k] − u[k−1]) / dt (eq. 19: φ_a ≈ (φ_d(t) − φ_d(t−1))/T).

    With ``initial`` unset the first output is 0 (as if u[−1] = u[0]); otherwise u[−1] = initial.
    """

    summary = "backward difference divided by the sample time"
    initial = Param(None, kind="array", ndim=(0, 1), optional=True,
                    doc="u[-1]; unset: the first output is 0")
    width = Param(None, kind="int", optional=True, minimum=1, doc="width (default: from the driver)")

    def setup(self):
        self.add_input("u", self.width, doc="input")
        self.add_output("y", self.width, like="u", doc="(u[k] - u[k-1]) / dt, units of u per s")
        self.add_state("previous", self.width, like="u", doc="u[k-1]")
        self.add_state("primed", 1, doc="1 once u[k-1] is known")

    def reset(self, ctx):
        if self.initial is None:
            ctx.previous[...] = 0.0
            ctx.primed[...] = 0.0
        else:
            ctx.previous[...] = self.initial
            ctx.primed[...] = 1.0

    def init(self, ctx):
        ctx._inv_dt = 1.0 / ctx.dt

    def outputs(self, t, ctx):
        np.subtract(ctx.u, ctx.previous, out=ctx.y)
        ctx.y *= ctx._inv_dt
        ctx.y *= ctx.primed

    def update(self, t, ctx):
        np.copyto(ctx.previous, ctx.u)
        ctx.primed[...] = 1.0


@register
class Integrator(Block):
    """Discrete integrator of u over time (units of u·s).

    forward:     y[k] = x[k],            x[k+1] = x[k] + dt·u[k]  (no feedthrough)
    backward:    y[k] = x[k] + dt·u[k],  x[k+1] = y[k]
    trapezoidal: y[k] = x[k] + dt/2·u[k], x[k+1] = y[k] + dt/2·u[k]
    """

    summary = "discrete-time integrator"
    method = Param("forward", kind="choice", choices=("forward", "backward", "trapezoidal"),
                   doc="integration rule")
    initial = Param(0.0, kind="array", ndim=(0, 1), doc="initial value of the integral")
    width = Param(None, kind="int", optional=True, minimum=1, doc="width (default: from the driver)")

    def setup(self):
        self.add_input("u", self.width, doc="integrand")
        deps = () if self.method == "forward" else ("u",)
        self.add_output("y", self.width, like="u", depends_on=deps, doc="integral")
        self.add_state("x", self.width, like="u", initial=self.initial, doc="integral so far")

    def init(self, ctx):
        ctx._gain = {"forward": 0.0, "backward": ctx.dt, "trapezoidal": 0.5 * ctx.dt}[self.method]

    def outputs(self, t, ctx):
        if ctx._gain:
            np.multiply(ctx.u, ctx._gain, out=ctx.y)
            ctx.y += ctx.x
        else:
            np.copyto(ctx.y, ctx.x)

    def update(self, t, ctx):
        if self.method == "forward":
            ctx.x += ctx.dt * ctx.u
        elif self.method == "backward":
            np.copyto(ctx.x, ctx.y)
        else:
            np.multiply(ctx.u, ctx._gain, out=ctx.x)
            ctx.x += ctx.y
