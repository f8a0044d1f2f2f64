"""Linear time-invariant systems from python-control as blocks."""
from __future__ import annotations

from functools import partial

import numpy as np

from ..core import Block, Param, register
from ..core.params import row_array, row_items
from .math import copy_kernel, matmul_into, matmul_kernel, ufunc_kernel

C2D_METHODS = ("zoh", "foh", "tustin", "bilinear", "euler", "backward_diff", "impulse", "matched")


# control.c2d methods that are scipy's generalised bilinear transform, with their alpha
_GBT_ALPHA = {"euler": 0.0, "tustin": 0.5, "bilinear": 0.5, "backward_diff": 1.0}


@register
class LTISystem(Block):
    """x[k+1] = A x[k] + B u[k],  y[k] = C x[k] + D u[k].

    Give a python-control system as ``sys`` (``control.ss``/``control.tf``; from Python) or its
    matrices ``A, B, C, D`` or a SISO ``num, den`` (from YAML); shapes as ``control.ss``
    accepts them (a 1-D B is a column, a 1-D C a row). Continuous systems are discretised with
    ``control.c2d`` at the block's sample time; discrete ones must have that sample time. The
    output reads u at the same tick (direct feedthrough) exactly when the *discretised* D is
    nonzero.

    The matrices (and ``sys``, ``num``, ``den``) are the same for every batch row; ``x0`` may
    be given per row.

    ``x0`` is the continuous system's state at t = 0 for every method: the discrete state
    starts at the method's image of it, so y[0] = C x0 + D u[0] and the free response matches
    the continuous one as closely as the method can (zoh, impulse: x[0] = x0; euler,
    tustin/bilinear, backward_diff: x[0] = (I − αTA) x0 − αT B u[0]; foh: x[0] = x0 − M u[0]
    with M from its matrix exponential). With ``matched`` (SISO only) there is no such map and
    x0 must be 0. For a system given as discrete, x0 is its own state.

    ``method: continuous`` keeps a continuous system continuous: ẋ = A x + B u, y = C x + D u,
    with x a continuous state (x(0) = x0) integrated by the diagram's solver between ticks,
    and y re-evaluated wherever the solver needs it (feedthrough exactly when D is nonzero).
    """

    replayable = True  # kernels read and write arena views and scratch only
    summary = "python-control state-space or transfer function"
    sys = Param(None, kind="object", optional=True, doc="control.StateSpace or TransferFunction")
    A = Param(None, kind="array", ndim=(0, 2), optional=True, doc="state matrix")
    B = Param(None, kind="array", ndim=(0, 1, 2), optional=True, doc="input matrix (1-D: a column)")
    C = Param(None, kind="array", ndim=(0, 1, 2), optional=True, doc="output matrix (1-D: a row)")
    D = Param(None, kind="array", ndim=(0, 1, 2), optional=True, doc="feedthrough matrix (default 0)")
    num = Param(None, kind="array", ndim=(0, 1), optional=True, doc="numerator coefficients (SISO)")
    den = Param(None, kind="array", ndim=(0, 1), optional=True, doc="denominator coefficients (SISO)")
    domain = Param("continuous", kind="choice", choices=("continuous", "discrete"),
                   doc="for A,B,C,D or num/den given in YAML: continuous (s) or discrete (z) at T")
    method = Param("zoh", kind="choice", choices=C2D_METHODS + ("continuous",),
                   doc="control.c2d method, or continuous: ẋ = Ax + Bu integrated by the "
                       "diagram's solver (no c2d)")
    x0 = Param(0.0, kind="array", ndim=(0, 1), per_row=True,
               doc="initial state of the system as given (continuous: mapped by the method)")

    def setup(self):
        self._given = self._system()
        try:
            self._source = _control().ss(self._given)
        except ValueError as exc:  # a non-proper transfer function
            raise self.param_error("sys" if self.sys is not None else "num", str(exc)) from None
        n_in, n_out, n_x = self._source.ninputs, self._source.noutputs, self._source.nstates
        self.add_input("u", n_in, doc="input")
        self.continuous = self.method == "continuous"
        if self.continuous and not self._source.isctime(strict=True):
            raise self.param_error("method", "'continuous' needs a continuous-time system "
                                   "(dt = 0); this one is discrete")
        if self.continuous:
            self._sysd = None
            feedthrough = bool(np.any(self._source.D != 0))
        elif self.sample_time is None:  # configured outside a diagram: assume the worst
            self._sysd = None
            feedthrough = True
        else:
            try:
                self._sysd = self.discrete(self.sample_time)
            except ValueError as exc:
                raise self.param_error("sys" if self.sys is not None else "method", str(exc)) from None
            feedthrough = bool(np.any(self._sysd.D != 0))
        self._feedthrough = feedthrough
        self.add_output("y", n_out, depends_on=("u",) if feedthrough else (), doc="output")
        for x0 in row_items(self.x0):
            if np.ndim(x0) == 1 and np.size(x0) != n_x:
                raise self.param_error("x0", f"has {np.size(x0)} values but the system has {n_x} states")
        x0 = row_array(self, "x0")
        self._x0 = np.broadcast_to(x0, x0.shape[:-1] + (n_x,)).copy()  # (n_x,) or (batch, n_x)
        self._state_map = self._initial_state_map() if self._sysd is not None else None
        if self.continuous:
            self.add_continuous_state("x", n_x, initial=0.0, doc="state of the continuous system")
        else:
            self.add_state("x", n_x, initial=0.0, doc="state of the discretised system")

    # ------------------------------------------------------------------ the system
    def _system(self):
        control = _control()
        given = [k for k in ("sys", "A", "num") if getattr(self, k) is not None]
        if len(given) != 1:
            raise self.param_error("sys", "give exactly one of: sys, A/B/C/D, num/den")
        if self.sys is not None:
            if not isinstance(self.sys, (control.StateSpace, control.TransferFunction)):
                raise self.param_error("sys", f"expected a python-control system, got {type(self.sys).__name__}")
            return self.sys
        dt = True if self.domain == "discrete" else 0
        if self.A is not None:
            if self.B is None or self.C is None:
                raise self.param_error("B" if self.B is None else "C", "A needs B and C as well")
            A, B, C, D = self._matrices()
            return control.ss(A, B, C, D, dt)
        if self.den is None:
            raise self.param_error("den", "num needs den")
        try:
            return control.tf(np.atleast_1d(self.num), np.atleast_1d(self.den), dt)
        except ValueError as exc:
            raise self.param_error("num", str(exc)) from None

    def _matrices(self):
        """A, B, C, D as 2-D arrays, shaped as control.ss reads them; errors name the matrix."""
        A = np.atleast_2d(self.A)
        if A.shape[0] != A.shape[1]:
            raise self.param_error("A", f"must be square, got shape {A.shape}")
        n = A.shape[0]
        B = np.asarray(self.B)
        B = B.reshape(-1, 1) if B.ndim < 2 else B
        if B.shape[0] != n:
            raise self.param_error("B", f"needs {n} rows (one per state), got shape {B.shape}")
        C = np.asarray(self.C)
        C = C.reshape(1, -1) if C.ndim < 2 else C
        if C.shape[1] != n:
            raise self.param_error("C", f"needs {n} columns (one per state), got shape {C.shape}")
        p, m = C.shape[0], B.shape[1]
        if self.D is None:
            return A, B, C, np.zeros((p, m))
        D = np.asarray(self.D)
        if D.ndim == 0 and (D == 0 or (p, m) == (1, 1)):
            D = np.full((p, m), float(D))
        elif D.ndim == 1 and D.size == p * m and 1 in (p, m):
            D = D.reshape(p, m)
        if D.shape != (p, m):
            raise self.param_error("D", f"must be {p}×{m} (outputs × inputs), got shape {D.shape}")
        return A, B, C, D

    def discrete(self, dt: float):
        """The system as run at sample time dt (s): c2d of a continuous one, or itself."""
        control = _control()
        if self._source.isctime(strict=True):
            if self.method == "matched":
                if not isinstance(self._given, control.TransferFunction) and \
                        (self._source.ninputs, self._source.noutputs) != (1, 1):
                    raise ValueError("method 'matched' needs a SISO system")
                tf = self._given if isinstance(self._given, control.TransferFunction) \
                    else control.tf(self._source)
                return control.ss(control.c2d(tf, dt, method="matched"))
            return control.c2d(self._source, dt, method=self.method)
        sysd = self._source
        if sysd.dt is not True and not np.isclose(sysd.dt, dt, rtol=1e-9, atol=0):
            raise ValueError(f"the system's sample time is {sysd.dt} s but the block runs every {dt} s")
        return sysd

    def _initial_state_map(self):
        """(P, Q) with x[0] = P x0 − Q u[0]: the image of the continuous state x0 under the
        discretisation's change of state (None: x[0] = x0)."""
        sysc = self._source
        if not sysc.isctime(strict=True) or self.method in ("zoh", "impulse"):
            return None
        n, m = sysc.nstates, sysc.ninputs
        dt = self.sample_time
        if self.method == "matched":
            if np.any(self._x0 != 0):
                raise self.param_error("x0", "method 'matched' has no map from the continuous "
                                       "state; x0 must be 0 (or use zoh, foh, tustin, ...)")
            return None
        if self.method == "foh":
            # scipy's foh: x_c = x_d + M u with M the third block of expm([[A, B, 0], [0, 0, I], 0]·dt)
            from scipy.linalg import expm

            em = np.zeros((n + 2 * m, n + 2 * m))
            em[:n, :n], em[:n, n:n + m] = sysc.A * dt, sysc.B * dt
            em[n:n + m, n + m:] = np.eye(m)
            return np.eye(n), expm(em)[:n, n + m:]
        # generalised bilinear: x_c = (I − αTA)⁻¹ (x_d + αT B u)
        alpha = _GBT_ALPHA[self.method]
        return np.eye(n) - alpha * dt * sysc.A, alpha * dt * sysc.B

    # ------------------------------------------------------------------ run time
    @property
    def initializes(self) -> bool:
        # only methods whose discrete state mixes in u[0] need it at t = 0
        return self._state_map is not None and bool(np.any(self._state_map[1] != 0))

    def init(self, ctx):
        sysd = self._source if self.continuous else \
            self._sysd if self._sysd is not None else self.discrete(ctx.dt)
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

    def reset(self, ctx):
        if self._state_map is None:
            ctx.x[...] = self._x0
        else:  # row by row, so a per-row x0 maps exactly as it does alone
            P = self._state_map[0]
            ctx.x[...] = P @ self._x0 if self._x0.ndim == 1 else [P @ x0 for x0 in self._x0]

    def initialize(self, ctx):
        if self.initializes:
            ctx.x -= ctx.u @ self._state_map[1].T

    def outputs(self, t, ctx):
        ctx._dot(ctx.x, ctx._CT, out=ctx.y)
        if ctx._has_d:
            ctx._dot(ctx.u, ctx._DT, out=ctx._du)
            np.add(ctx.y, ctx._du, out=ctx.y)  # not +=: no Context.__setattr__ per tick

    def derivatives(self, t, ctx, dx):
        ctx._dot(ctx.x, ctx._AT, out=ctx._ax)
        ctx._dot(ctx.u, ctx._BT, out=ctx._bu)
        np.add(ctx._ax, ctx._bu, out=dx.x)

    def derivative_kernels(self, ctx, dx):
        if ctx.batch == 1 and ctx._AT.shape == (1, 1) and ctx._BT.shape == (1, 1):
            return [_scalar_derivative(ctx.x, ctx.u, dx.x, float(ctx._AT[0, 0]),
                                       float(ctx._BT[0, 0]))]
        # the method's own calls on the same 2-D views (np.dot's array method: no dispatch)
        dot = (lambda a, b, out: partial(a.dot, b, out)) if ctx.batch == 1 else \
            (lambda a, b, out: partial(np.matmul, a, b, out))
        return [dot(ctx.x, ctx._AT, ctx._ax), dot(ctx.u, ctx._BT, ctx._bu),
                partial(np.add, ctx._ax, ctx._bu, dx.x)]

    def update(self, t, ctx):
        ctx._dot(ctx.x, ctx._AT, out=ctx._ax)
        ctx._dot(ctx.u, ctx._BT, out=ctx._bu)
        np.add(ctx._ax, ctx._bu, out=ctx.x)

    def kernels(self, ctx):
        x, u, y = ctx.x, ctx.u, ctx.y
        if ctx._has_d:
            outputs = None
        elif ctx._CT.shape[0] == ctx._CT.shape[1] and np.array_equal(ctx._CT, np.eye(ctx._CT.shape[0])):
            outputs = [copy_kernel(y, x)]  # full-state output: y = x
        else:
            outputs = [matmul_kernel(x, ctx._CT, y, ctx.batch)]
        if self.continuous:
            return outputs, None
        update = [matmul_kernel(x, ctx._AT, ctx._ax, ctx.batch),
                  matmul_kernel(u, ctx._BT, ctx._bu, ctx.batch), ufunc_kernel(np.add, ctx._ax, ctx._bu, x)]
        return outputs, update


def _scalar_derivative(x: np.ndarray, u: np.ndarray, dx: np.ndarray, a: float, b: float):
    """``write()``: dx = a x + b u for one state and one input of one row, in Python floats:
    the method's arithmetic exactly (each 1×1 product one rounded multiplication, then one
    rounded sum) in one call instead of three numpy calls."""
    x_item, u_item, dx_set = x.reshape(-1).item, u.reshape(-1).item, dx.reshape(-1).__setitem__

    def write() -> None:
        dx_set(0, x_item(0) * a + u_item(0) * b)
    return write


def _control():
    import control

    return control
