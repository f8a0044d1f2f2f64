"""Linear time-invariant systems from python-control as blocks."""
from __future__ import annotations

from functools import partial

import numpy as np

from ..core import Block, Param, register
from .math import matmul_into

C2D_METHODS = ("zoh", "foh", "tustin", "bilinear", "euler", "backward_diff", "impulse", "matched")


@register
class LTISystem(Block):
    """x[k+1] = A x[k] + B u[k],  y[k] = C x[k] + D u[k].

    Give a python-control system as ``sys`` (``control.ss``/``control.tf``; from Python) or its
    matrices ``A, B, C, D`` or a SISO ``num, den`` (from YAML). Continuous systems are
    discretised with ``control.c2d`` at the block's sample time; discrete ones must have that
    sample time. No direct feedthrough when D = 0.
    """

    summary = "python-control state-space or transfer function"
    sys = Param(None, kind="object", optional=True, doc="control.StateSpace or TransferFunction")
    A = Param(None, kind="array", ndim=(0, 2), optional=True, doc="state matrix")
    B = Param(None, kind="array", ndim=(0, 1, 2), optional=True, doc="input matrix")
    C = Param(None, kind="array", ndim=(0, 1, 2), optional=True, doc="output matrix")
    D = Param(None, kind="array", ndim=(0, 1, 2), optional=True, doc="feedthrough matrix (default 0)")
    num = Param(None, kind="array", ndim=(0, 1), optional=True, doc="numerator coefficients (SISO)")
    den = Param(None, kind="array", ndim=(0, 1), optional=True, doc="denominator coefficients (SISO)")
    domain = Param("continuous", kind="choice", choices=("continuous", "discrete"),
                   doc="for A,B,C,D or num/den given in YAML: continuous (s) or discrete (z) at T")
    method = Param("zoh", kind="choice", choices=C2D_METHODS, doc="control.c2d method")
    x0 = Param(0.0, kind="array", ndim=(0, 1), doc="initial state")

    def setup(self):
        self._source = self._system()
        n_in = self._source.ninputs
        n_out = self._source.noutputs
        self.add_input("u", n_in, doc="input")
        # Feedthrough is only known after discretisation, which needs the sample time, so decide
        # it from the continuous D as well: ZOH keeps D; other methods may create one.
        self._feedthrough = self.method != "zoh" or bool(np.any(self._source.D != 0))
        deps = ("u",) if self._feedthrough else ()
        self.add_output("y", n_out, depends_on=deps, doc="output")
        self.add_state("x", self._source.nstates, initial=self.x0, doc="state")

    def _system(self):
        import control

        given = [k for k in ("sys", "A", "num") if getattr(self, k) is not None]
        if len(given) != 1:
            raise self.param_error("sys", "give exactly one of: sys, A/B/C/D, num/den")
        if self.sys is not None:
            if not isinstance(self.sys, (control.StateSpace, control.TransferFunction)):
                raise self.param_error("sys", f"expected a python-control system, got {type(self.sys).__name__}")
            return control.ss(self.sys)
        dt = True if self.domain == "discrete" else 0
        try:
            if self.A is not None:
                A = np.atleast_2d(self.A)
                if self.B is None or self.C is None:
                    raise self.param_error("B", "A needs B and C as well")
                B, C = np.atleast_2d(self.B), np.atleast_2d(self.C)
                D = np.zeros((C.shape[0], B.shape[1])) if self.D is None else np.atleast_2d(self.D)
                return control.ss(A, B, C, D, dt)
            if self.den is None:
                raise self.param_error("den", "num needs den")
            return control.ss(control.tf(np.atleast_1d(self.num), np.atleast_1d(self.den), dt))
        except ValueError as exc:
            raise self.param_error("A" if self.A is not None else "num", str(exc)) from None

    def discrete(self, dt: float):
        """The system as run at sample time dt (s): c2d of a continuous one, or itself."""
        import control

        sysd = self._source
        if sysd.isctime(strict=True):
            return control.c2d(sysd, dt, method=self.method)
        if sysd.dt is not True and not np.isclose(sysd.dt, dt, rtol=1e-9, atol=0):
            raise ValueError(f"the system's sample time is {sysd.dt} s but the block runs every {dt} s")
        return sysd

    def init(self, ctx):
        sysd = self.discrete(ctx.dt)
        ctx.system = sysd
        ctx._AT = np.ascontiguousarray(sysd.A.T)
        ctx._BT = np.ascontiguousarray(sysd.B.T)
        ctx._CT = np.ascontiguousarray(sysd.C.T)
        ctx._DT = np.ascontiguousarray(sysd.D.T)
        ctx._dot = matmul_into(ctx.batch)
        ctx._has_d = bool(np.any(sysd.D != 0))
        if ctx._has_d and not self._feedthrough:
            raise ValueError("discretisation produced a feedthrough term")
        ctx._ax = np.empty_like(ctx.x)
        ctx._bu = np.empty_like(ctx.x)
        ctx._du = np.empty_like(ctx.y)

    def outputs(self, t, ctx):
        ctx._dot(ctx.x, ctx._CT, out=ctx.y)
        if ctx._has_d:
            ctx._dot(ctx.u, ctx._DT, out=ctx._du)
            ctx.y += ctx._du

    def update(self, t, ctx):
        ctx._dot(ctx.x, ctx._AT, out=ctx._ax)
        ctx._dot(ctx.u, ctx._BT, out=ctx._bu)
        np.add(ctx._ax, ctx._bu, out=ctx.x)

    def kernels(self, ctx):
        x, u, y = ctx.x, ctx.u, ctx.y
        if ctx._has_d:
            outputs = None
        elif ctx._CT.shape[0] == ctx._CT.shape[1] and np.array_equal(ctx._CT, np.eye(ctx._CT.shape[0])):
            outputs = [partial(np.copyto, y, x)]  # full-state output: y = x
        else:
            outputs = [partial(ctx._dot, x, ctx._CT, y)]
        update = [partial(ctx._dot, x, ctx._AT, ctx._ax), partial(ctx._dot, u, ctx._BT, ctx._bu),
                  partial(np.add, ctx._ax, ctx._bu, x)]
        return outputs, update
