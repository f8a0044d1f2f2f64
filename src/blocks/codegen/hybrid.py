"""Hybrid plans on the compiled engine: fixed-step rk4 between ticks inside the native tick loop.

A hybrid plan (:class:`~blocks.core.plan.ExecutionPlan` with ``continuous``) ends every tick
with the integration of its continuous states from t_k to t_k+1
(:mod:`blocks.core.continuous`). When its solver is ``rk4`` and no block has events, the tick
runner (:mod:`blocks.codegen.runner`) runs that step too, as one C kernel (``hybrid_rk4`` in
``blocks_hybrid.c``): ``substeps`` classical rk4 steps over the whole batch, each of its four
stages writing the states into the arena, recomputing the live outputs with their C kernels
(the blocks evaluated inside the integration) and the derivatives with the C derivative
kernels of the continuous blocks; then the live outputs get their tick values back. It does
what ``ContinuousPart``'s rk4 does, operation for operation (times, step sizes, stages).

The C of a hybrid plan's blocks is of three kinds: what the plan's steps already carry (a
compiled implementation's kernels, the operations of ``Block.tick_ops``: Gain, Sum, Mux, ...),
the kernels registered here for block types whose numpy code the discrete tick runner does not
take (:func:`hybrid_kernels`: ``LTISystem``'s products, ``Step`` and ``Sine``, which read the
stage times from a clock the runner sets), and derivative kernels
(:func:`derivative_kernels`: ``LTISystem`` and ``Integrator`` with ``method: continuous``).
The products of ``LTISystem`` are summed in index order, where numpy's matmul sums in an order
of its own: a multi-state system agrees with the Python loop to round-off (a scalar one bit for
bit), which is why these kernels serve hybrid plans only and discrete ``LTISystem`` diagrams
keep the Python loop. A plan with any other step, an adaptive solver or events keeps numpy's
loop under ``auto``; ``--engine compiled`` refuses it in one line (:func:`why_not_compiled`).
"""
from __future__ import annotations

import ctypes
from types import SimpleNamespace
from typing import Callable

import numpy as np

from ..core.engines import keeps_methods
from ..core.plan import INTEGRATE
from .build import BuildError
from .csource import c_file
from .native_kernels import _View, _constant, _view, row_copy_kernel
from .runner import JOB, JOB_TICK, _LONG, NativeKernel, UnfitView, _Kernel, _natives_of, c_library

__all__ = ["hybrid_library", "hybrid_kernels", "derivative_kernels", "hybrid_phases",
           "why_not_compiled"]

_HYBRID_C = c_file("blocks_hybrid.c")
_c_long, _c_double, _c_void_p = ctypes.c_long, ctypes.c_double, ctypes.c_void_p


class _AffineJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("n_out", _c_long), ("n_x", _c_long), ("n_u", _c_long),
                ("y", _View), ("x", _View), ("u", _View), ("A", _c_void_p), ("B", _c_void_p),
                ("scratch", _c_void_p)]


class _ClockJob(ctypes.Structure):
    _fields_ = [("clock", _c_void_p), ("T", _c_double)]


class _StepJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("y", _View), ("clock", _c_void_p),
                ("T", _c_double), ("time", _c_void_p), ("time_step", _c_long),
                ("before", _c_void_p), ("after", _c_void_p), ("level_step", _c_long)]


class _SineJob(ctypes.Structure):
    _fields_ = [("rows", _c_long), ("width", _c_long), ("y", _View), ("clock", _c_void_p),
                ("omega", _c_void_p), ("phase", _c_void_p), ("amp", _c_void_p),
                ("offset", _c_void_p), ("param_step", _c_long)]


class _Rk4Job(ctypes.Structure):
    _fields_ = [("arena", _c_void_p), ("rows", _c_long), ("width", _c_long), ("n", _c_long),
                ("cols", _c_void_p), ("n_saved", _c_long), ("saved_cols", _c_void_p),
                ("live", _c_void_p), ("n_live", _c_long), ("deriv", _c_void_p),
                ("n_deriv", _c_long), ("dx", _c_void_p), ("work", _c_void_p),
                ("clock", _c_void_p), ("T", _c_double), ("substeps", _c_long)]


_STRUCTS = (("View", _View), ("HybridKernel", _Kernel), ("AffineJob", _AffineJob),
            ("ClockJob", _ClockJob), ("StepJob", _StepJob), ("SineJob", _SineJob),
            ("Rk4Job", _Rk4Job))
_FUNCTIONS = ("hybrid_affine", "hybrid_set_clock", "hybrid_step", "hybrid_sine", "hybrid_rk4",
              "hybrid_derivatives")


def _declare(lib: ctypes.CDLL) -> None:
    for name in _FUNCTIONS:  # called by address from the runner: no argument types
        getattr(lib, name)


def hybrid_library() -> ctypes.CDLL:
    """The compiled ``blocks_hybrid.c``; raises :class:`~blocks.codegen.build.BuildError`
    when it cannot be had."""
    return c_library("blocks_hybrid", _HYBRID_C, _STRUCTS, _declare)


def _kernel(name: str, job, kind: int = JOB, keep=()) -> NativeKernel:
    address = ctypes.cast(getattr(hybrid_library(), name), _c_void_p).value
    return NativeKernel(address, ctypes.addressof(job), kind, 0, keep=(job, keep), function=name)


# ---------------------------------------------------------------------- registries
#: block type -> make(block, ctx, clock): (outputs, update) kernel lists (None: that part as the
#: tick runner finds it), for a hybrid plan; ``clock`` a 1-element array holding the time, s
_OUTPUT_MAKERS: dict[type, Callable] = {}
#: block type -> make(block, ctx, dx): the kernels writing the derivatives of its continuous
#: states into ``dx`` (state name -> (batch, width) view), or None (no C for this block)
_DERIVATIVE_MAKERS: dict[type, Callable] = {}


def hybrid_kernels(block_type: type):
    """Decorator: ``make(block, ctx, clock)`` gives ``block_type``'s (outputs, update) C
    kernels in hybrid plans (subclasses inherit it)."""
    def decorate(make):
        _OUTPUT_MAKERS[block_type] = make
        return make
    return decorate


def derivative_kernels(block_type: type):
    """Decorator: ``make(block, ctx, dx)`` gives the C kernels of ``block_type``'s
    ``derivatives`` (subclasses inherit it)."""
    def decorate(make):
        _DERIVATIVE_MAKERS[block_type] = make
        return make
    return decorate


def _maker(table: dict, blk, *methods: str):
    """The maker registered for ``blk``'s type or its nearest base, unless the block's class
    defines ``methods`` anew below that base (its own code then runs, not the base's C)."""
    owner = next((c for c in type(blk).__mro__ if c in table), None)
    if owner is None or not keeps_methods(type(blk), owner, *methods):
        return None
    return table[owner]


def affine_kernel(y, x, A, u=None, B=None) -> NativeKernel:
    """y = A x (+ B u) per row, each product summed in index order; y may be x (written once
    the row is computed). A is (rows of y, columns of x), B (rows of y, columns of u)."""
    rows, n_out = y.shape
    A = _constant(np.atleast_2d(A))
    Bc = None if B is None else _constant(np.atleast_2d(B))
    n_x, n_u = A.shape[1], 0 if Bc is None else Bc.shape[1]
    if A.shape[0] != n_out or x.shape[1] != n_x or (Bc is not None and (
            Bc.shape[0] != n_out or u.shape[1] != n_u)):
        raise UnfitView(f"matrices {A.shape} and {None if Bc is None else Bc.shape} for y "
                        f"{y.shape}, x {x.shape}")
    scratch = np.zeros(max(1, n_out))
    job = _AffineJob(rows=rows, n_out=n_out, n_x=n_x, n_u=n_u, y=_view(y, n_out),
                     x=_view(x, n_x), u=_View(0, 0) if Bc is None else _view(u, n_u),
                     A=A.ctypes.data, B=None if Bc is None else Bc.ctypes.data,
                     scratch=scratch.ctypes.data)
    return _kernel("hybrid_affine", job, keep=(A, Bc, scratch, y, x, u))


def _lti_outputs(blk, ctx, clock):
    sysd = ctx.system
    if ctx._has_d:
        outputs = [affine_kernel(ctx.y, ctx.x, sysd.C, ctx.u, sysd.D)]
    elif ctx._CT.shape[0] == ctx._CT.shape[1] and np.array_equal(ctx._CT, np.eye(ctx._CT.shape[0])):
        outputs = [row_copy_kernel(ctx.y, ctx.x)]  # y = x, as the block's own kernel
    else:
        outputs = [affine_kernel(ctx.y, ctx.x, sysd.C)]
    update = None if blk.continuous else [affine_kernel(ctx.x, ctx.x, sysd.A, ctx.u, sysd.B)]
    return outputs, update


def _lti_derivatives(blk, ctx, dx):
    return [affine_kernel(dx["x"], ctx.x, ctx.system.A, ctx.u, ctx.system.B)]


def _integrator_outputs(blk, ctx, clock):
    if blk.method != "continuous":
        return None, None  # its tick_ops
    return [row_copy_kernel(ctx.y, ctx.x)], None


def _integrator_derivatives(blk, ctx, dx):
    return [row_copy_kernel(dx["x"], ctx.u)]


def _levels(values, rows: int, width: int) -> tuple[np.ndarray, int]:
    """(a C-contiguous (rows or 1, width) copy, its row step: width per row, 0 for all)."""
    a = np.asarray(values, dtype=np.float64)
    if a.ndim == 2:
        return _constant(a), width
    return _constant(np.broadcast_to(a, (1, width))), 0


def _step_outputs(blk, ctx, clock):
    rows, width = ctx.y.shape
    before, step = _levels(blk._before, rows, width)
    after, _ = _levels(blk._after, rows, width)
    if blk._before.ndim != blk._after.ndim:
        raise UnfitView("Step levels of different shapes")
    times = _constant(np.reshape(blk._time if blk._time is not None else [blk.time], -1))
    job = _StepJob(rows=rows, width=width, y=_view(ctx.y, width), clock=clock.ctypes.data,
                   T=ctx.T, time=times.ctypes.data, time_step=int(blk._time is not None),
                   before=before.ctypes.data, after=after.ctypes.data, level_step=step)
    return [_kernel("hybrid_step", job, keep=(before, after, times, clock, ctx.y))], None


def _sine_outputs(blk, ctx, clock):
    rows, width = ctx.y.shape
    parts = [_levels(v, rows, width) for v in (blk._omega, blk._phase, blk._amp, blk._offset)]
    if len({s for _, s in parts}) != 1:
        raise UnfitView("Sine parameters of different shapes")
    (omega, step), (phase, _), (amp, _), (offset, _) = parts
    job = _SineJob(rows=rows, width=width, y=_view(ctx.y, width), clock=clock.ctypes.data,
                   omega=omega.ctypes.data, phase=phase.ctypes.data, amp=amp.ctypes.data,
                   offset=offset.ctypes.data, param_step=step)
    return [_kernel("hybrid_sine", job, keep=(omega, phase, amp, offset, clock, ctx.y))], None


def _register_library() -> None:
    from ..library.discrete import Integrator
    from ..library.lti import LTISystem
    from ..library.sources import Sine, Step

    hybrid_kernels(LTISystem)(_lti_outputs)
    hybrid_kernels(Integrator)(_integrator_outputs)
    hybrid_kernels(Step)(_step_outputs)
    hybrid_kernels(Sine)(_sine_outputs)
    derivative_kernels(LTISystem)(_lti_derivatives)
    derivative_kernels(Integrator)(_integrator_derivatives)


_register_library()


# ---------------------------------------------------------------------- the plan
def _kernel_array(kernels) -> ctypes.Array:
    return (_Kernel * max(1, len(kernels)))(*(_Kernel(k.address, k.job, k.kind, k.extra)
                                              for k in kernels))


def hybrid_phases(plan, arena: np.ndarray | None, why: list | None = None,
                  origin: dict | None = None):
    """The phases of the hybrid ``plan`` as native kernels for the tick runner, the
    integration one ``hybrid_rk4`` kernel and every phase starting with the kernel that sets
    the clock to k·T; or None where the plan cannot run so (an adaptive solver, events, a step
    or a derivative without C), the reasons appended to ``why`` (a list) if given. With
    ``arena`` None only the check is done (True where it would run).

    The ``hybrid_rk4`` kernel keeps the kernels it calls (the live outputs' and the
    derivatives', :class:`~blocks.codegen.runner.NativeKernel` lists) with its job, so that
    the C exporter finds them as it finds the job's arrays. With ``origin`` (a dict),
    ``origin[id(kernel)]`` is the step each kernel stands for, for those inside the
    integration too (a derivative kernel's: a step of part ``derivatives``; the clock's and
    the integration's: the plan's integration step)."""
    integ = plan.integration
    reasons = [] if why is None else why
    if integ is None or integ.solver.adaptive:
        method = integ.solver.method if integ is not None else "none"
        reasons.append(f"its solver is {method}, and the compiled engine integrates with "
                       f"fixed-step rk4 only (solver.method=rk4)")
        return None
    if integ.events:
        reasons.append(f"blocks {', '.join(integ.events)} have events, which the compiled rk4 "
                       f"does not locate")
        return None
    clock = np.zeros(1)
    made: dict[str, tuple] = {}

    def override(step):
        if step.block == INTEGRATE or step.part not in ("outputs", "update"):
            return None
        blk = plan.blocks[step.block]
        make = _maker(_OUTPUT_MAKERS, blk, "outputs", "update")
        if make is None:
            return None
        if step.block not in made:
            made[step.block] = make(blk, plan.contexts[step.block], clock)
        listed = made[step.block][0 if step.part == "outputs" else 1]
        if listed is None:
            return None
        return listed if step.index == 0 else []

    missing: list = []
    live_plan = SimpleNamespace(phases=((tuple(integ.live), ()),), blocks=plan.blocks,
                                contexts=plan.contexts, steps=lambda: list(integ.live))
    live_phases = _natives_of(live_plan, missing, origin, override=override)
    live = live_phases[0][0] if live_phases else []
    n = sum(b - a for _, _, a, b in integ.states)
    dx = np.zeros((plan.batch, n))
    views, pos = {}, 0
    for bname, sname, a, b in integ.states:
        views.setdefault(bname, {})[sname] = dx[:, pos:pos + b - a]
        pos += b - a
    deriv, no_derivative = [], []
    for bname, states in views.items():
        blk = plan.blocks[bname]
        make = _maker(_DERIVATIVE_MAKERS, blk, "derivatives")
        found = make(blk, plan.contexts[bname], states) if make is not None else None
        if found is None:
            no_derivative.append(bname)
        else:
            deriv += found
            if origin is not None:
                step = SimpleNamespace(block=bname, part="derivatives")
                origin.update((id(k), step) for k in found)
    cols = np.array([c for _, _, a, b in integ.states for c in range(a, b)], dtype=_LONG)
    cols.flags.writeable = False  # read by the C only: constant data in an exported program

    phases = _natives_of(plan, missing, origin, override=lambda s: [] if s.block == INTEGRATE
                         else override(s))
    unknown = list(dict.fromkeys(s.block for s in missing if s.block != INTEGRATE))
    if any(k.kind == JOB_TICK for k in live):
        unknown += [b for b in dict.fromkeys(s.block for s in integ.live) if b not in unknown]
        reasons.append("a block evaluated inside the integration reads the tick")
    if unknown:
        reasons.append(f"blocks {', '.join(unknown)} have no C for their per-tick calls")
    if no_derivative:
        reasons.append(f"blocks {', '.join(no_derivative)} have no C derivatives")
    if unknown or no_derivative or phases is None:
        return None
    if arena is None:
        return True
    saved = np.array(integ.live_columns or (0,), dtype=_LONG)
    saved.flags.writeable = False
    work = np.zeros(plan.batch * (5 * n + len(integ.live_columns)) or 1)
    live_array, deriv_array = _kernel_array(live), _kernel_array(deriv)
    job = _Rk4Job(arena=arena.ctypes.data, rows=arena.shape[0], width=arena.shape[1], n=n,
                  cols=cols.ctypes.data, n_saved=len(integ.live_columns),
                  saved_cols=saved.ctypes.data, live=ctypes.addressof(live_array),
                  n_live=len(live), deriv=ctypes.addressof(deriv_array), n_deriv=len(deriv),
                  dx=dx.ctypes.data, work=work.ctypes.data, clock=clock.ctypes.data, T=plan.T,
                  substeps=integ.solver.substeps)
    rk4 = _kernel("hybrid_rk4", job, JOB_TICK,
                  keep=(cols, saved, work, dx, clock, live, deriv, live_array, deriv_array, arena))
    clock_job = _ClockJob(clock=clock.ctypes.data, T=plan.T)
    set_clock = _kernel("hybrid_set_clock", clock_job, JOB_TICK, keep=clock)
    if origin is not None:
        step = next(s for s in plan.steps() if s.block == INTEGRATE)
        origin[id(rk4)] = origin[id(set_clock)] = step
    # every phase ends with the integration (the plan's last update step, now empty)
    return [([set_clock] + list(outs), list(upds) + [rk4]) for outs, upds in phases]


def why_not_compiled(plan) -> str | None:
    """Why the compiled engine's loop cannot run the hybrid ``plan``, in one line naming the
    blocks, or None (it can)."""
    why: list[str] = []
    try:
        if hybrid_phases(plan, None, why):
            return None
    except BuildError:  # the loop meets it too and falls back, with its one-line notice
        return None
    except UnfitView as exc:
        return f"a signal the C cannot take ({exc})"
    return "; ".join(why) or "its plan has steps without C"
