"""Blocks with memory: unit delay, differencer (eq. 19 of Jung & Hsia), integrator (discrete
rules, or a continuous state integrated by the diagram's solver)."""
from __future__ import annotations

import numpy as np

from ..core import Block, Param, ops, register
from ..core.params import row_array
from .math import copy_kernel


@register
class UnitDelay(Block):
    """y[k] = u[k-1]; y[0] = initial. No feedthrough: it breaks algebraic loops."""

    replayable = True  # kernels read and write arena views and scratch only
    summary = "one-sample delay"
    initial = Param(0.0, kind="array", ndim=(0, 1), per_row=True, doc="output at the first tick")
    width = Param(None, kind="int", optional=True, minimum=1, doc="width (default: from the driver)")

    def setup(self):
        self.add_input("u", self.width, doc="input")
        self.add_output("y", self.width, like="u", depends_on=(), doc="input one tick ago")
        self.add_state("x", self.width, like="u", initial=row_array(self, "initial"), doc="stored input")

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.x)

    def update(self, t, ctx):
        np.copyto(ctx.x, ctx.u)

    def kernels(self, ctx):
        return [copy_kernel(ctx.y, ctx.x)], [copy_kernel(ctx.x, ctx.u)]

    def tick_ops(self, ctx):
        return [ops.Copy(ctx.y, ctx.x)], [ops.Copy(ctx.x, ctx.u)]


@register
class Differencer(Block):
    """Backward difference y[k] = (u[k] − u[k−1]) / dt (eq. 19: φ_a ≈ (φ_d(t) − φ_d(t−1))/T).

    With ``initial`` unset the first output is 0 (as if u[−1] = u[0]); otherwise u[−1] = initial.
    """

    summary = "backward difference divided by the sample time"
    initial = Param(None, kind="array", ndim=(0, 1), optional=True, per_row=True,
                    doc="u[-1]; unset: the first output is 0")
    width = Param(None, kind="int", optional=True, minimum=1, doc="width (default: from the driver)")

    def setup(self):
        self.add_input("u", self.width, doc="input")
        self.add_output("y", self.width, like="u", doc="(u[k] - u[k-1]) / dt, units of u per s")
        self.add_state("previous", self.width, like="u", doc="u[k-1]")
        self.add_state("primed", 1, doc="1 once u[k-1] is known")
        self._initial = row_array(self, "initial")  # None, (w,) or (batch, w)

    def reset(self, ctx):
        if self._initial is None:
            ctx.previous[...] = 0.0
            ctx.primed[...] = 0.0
        else:
            ctx.previous[...] = self._initial
            ctx.primed[...] = 1.0

    def init(self, ctx):
        ctx._inv_dt = 1.0 / ctx.dt

    def outputs(self, t, ctx):
        np.subtract(ctx.u, ctx.previous, out=ctx.y)
        np.multiply(ctx.y, ctx._inv_dt, out=ctx.y)  # ufunc calls, not *=: no Context.__setattr__
        np.multiply(ctx.y, ctx.primed, out=ctx.y)

    def update(self, t, ctx):
        np.copyto(ctx.previous, ctx.u)
        ctx.primed[...] = 1.0

    def tick_ops(self, ctx):
        op = ops.Difference(ctx.y, ctx.u, ctx.previous, ctx.primed, ctx.dt)
        return [op], [op]


@register
class Integrator(Block):
    """Discrete integrator of u over time (units of u·s), with y[0] = ``initial`` for every rule.

    forward:     y[k] = y[k−1] + dt·u[k−1]              (no feedthrough; first order)
    backward:    y[k] = y[k−1] + dt·u[k]                (first order)
    trapezoidal: y[k] = y[k−1] + dt/2·(u[k−1] + u[k])   (second order)

    continuous:  y(t) = initial + ∫₀ᵗ u dτ, a continuous state integrated by the diagram's
                 solver between ticks (no feedthrough; u is whatever the diagram makes of it
                 in between: held if it comes from a discrete block, live if from a
                 continuous one or a time source, see :mod:`blocks.core.continuous`)

    ``initial`` is the *output* at t = 0, as Simulink's Discrete-Time Integrator with
    "Initial condition setting: Output"; Simulink's default ("State") instead gives
    y[0] = initial + dt·u[0] (backward) or initial + dt/2·u[0] (trapezoidal), a constant
    O(dt) offset that would make the trapezoidal rule first-order accurate.
    """

    summary = "discrete-time integrator"
    method = Param("forward", kind="choice",
                   choices=("forward", "backward", "trapezoidal", "continuous"),
                   doc="integration rule (continuous: integrated by the diagram's solver)")
    initial = Param(0.0, kind="array", ndim=(0, 1), per_row=True, doc="output at t = 0 (units of u·s)")
    width = Param(None, kind="int", optional=True, minimum=1, doc="width (default: from the driver)")

    def setup(self):
        self.add_input("u", self.width, doc="integrand")
        if self.method == "continuous":
            self.add_output("y", self.width, like="u", depends_on=(), doc="integral")
            self.add_continuous_state("x", self.width, like="u",
                                      initial=row_array(self, "initial"), doc="integral so far")
            return
        deps = () if self.method == "forward" else ("u",)
        self.add_output("y", self.width, like="u", depends_on=deps, doc="integral")
        # forward: x = y[k]; backward: x = y[k−1]; trapezoidal: x = y[k−1] + dt/2·u[k−1]
        self.add_state("x", self.width, like="u", initial=row_array(self, "initial"),
                       doc="integral so far")
        if self.method != "forward":
            self.add_state("primed", 1, doc="0 at t = 0 (y = initial), 1 from the next tick on")

    def init(self, ctx):
        ctx._gain = {"forward": 0.0, "backward": ctx.dt, "trapezoidal": 0.5 * ctx.dt,
                     "continuous": 0.0}[self.method]

    def outputs(self, t, ctx):
        if ctx._gain:
            np.multiply(ctx.u, ctx._gain * ctx.primed, out=ctx.y)
            np.add(ctx.y, ctx.x, out=ctx.y)  # not +=: no Context.__setattr__ per tick
        else:
            np.copyto(ctx.y, ctx.x)

    def derivatives(self, t, ctx, dx):
        np.copyto(dx.x, ctx.u)

    def update(self, t, ctx):
        if self.method == "forward":
            np.add(ctx.x, ctx.dt * ctx.u, out=ctx.x)
            return
        np.copyto(ctx.x, ctx.y)
        if self.method == "trapezoidal":
            np.add(ctx.x, ctx._gain * ctx.u, out=ctx.x)
        ctx.primed[...] = 1.0

    def tick_ops(self, ctx):
        if self.method == "continuous":  # integrated by the solver, not per tick
            return None, None
        op = ops.Integrate(self.method, ctx.y, ctx.u, ctx.x, getattr(ctx, "primed", None), ctx.dt,
                           ctx._gain)
        return [op], [op]
