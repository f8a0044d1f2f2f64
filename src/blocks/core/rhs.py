"""The right-hand side of a hybrid run's ODE, compiled once into flat lists of calls.

The solver evaluates dX/dt a thousand times per simulated minute or more, so everything that
can be decided once is: which arena elements hold the packed states (flat indices, one
``put`` per evaluation instead of fancy indexing), the live output calls (the plan's own
steps: kernels where a block gives them), and each continuous block's derivative call (its
:meth:`~blocks.core.block.Block.derivative_kernels` where it gives them, else a call of its
``derivatives`` method at the clock's time). An evaluation is then: put the states, set the
clock, run the live calls, zero the derivative buffer, run the derivative calls.
"""
from __future__ import annotations

from functools import partial
from types import SimpleNamespace
from typing import Callable, Sequence

import numpy as np

from .contract import Clock
from .engines import AtTime, keeps_methods, owner_of

__all__ = ["flat_index", "derivative_calls", "compile_rhs"]


def flat_index(columns: Sequence[int], batch: int, n_columns: int) -> np.ndarray:
    """Indices into a C-contiguous (batch, n_columns) array's flat view of the elements
    (row, columns[j]), row by row: ``flat.take(index)`` is ``array[:, columns]`` flattened and
    ``flat.put(index, X)`` is ``array[:, columns] = X``, each one C call."""
    cols = np.asarray(columns, dtype=np.intp)
    return (np.arange(batch, dtype=np.intp)[:, None] * n_columns + cols[None, :]).reshape(-1)


def _call_at(fn, clock: Clock) -> None:
    fn(clock.t)


def _method_at(method, clock: Clock, ctx, dx) -> None:
    method(clock.t, ctx, dx)


def derivative_calls(blocks, contexts, clock: Clock,
                     views: dict[str, SimpleNamespace]) -> list[tuple[str, Callable[[], None]]]:
    """(block, zero-argument call) writing each continuous block's derivatives into its
    ``views`` (state -> view of the derivative buffer), in ``blocks``' order: the block's
    derivative kernels, else its method at the clock's time."""
    calls = []
    for bname, dx in views.items():
        blk, ctx = blocks[bname], contexts[bname]
        fast = blk.derivative_kernels(ctx, dx)
        if not keeps_methods(type(blk), owner_of(type(blk), "derivative_kernels"), "derivatives"):
            fast = None  # a subclass's own derivatives, not its base's fast path
        if fast is None:
            calls.append((bname, partial(_method_at, blk.derivatives, clock, ctx, dx)))
        elif isinstance(fast, AtTime):
            calls.append((bname, partial(_call_at, fast.fn, clock)))
        else:
            calls.extend((bname, f) for f in fast)
    return calls


def compile_rhs(flat_arena: np.ndarray, state_index: np.ndarray, clock: Clock,
                live_calls: Sequence[tuple[str, Callable[[], None]]],
                deriv_calls: Sequence[tuple[str, Callable[[], None]]], dx: np.ndarray,
                failed: Callable[[str, str | None, float, Exception], Exception]):
    """``(set_states, evaluate, solver_fun)``: ``set_states(t, X)`` puts the packed states X
    (any array of batch × width values, row by row) into the arena at ``state_index`` and
    computes the live outputs at t (s); ``evaluate(t, X)`` does that and writes dX/dt into
    ``dx`` (zeroed first: a block that leaves an element unwritten gives it 0), returning
    ``dx``; ``solver_fun(counter, dead, stopped)`` is the same evaluation as a scipy solver's
    ``fun(t, y)``, in one frame (see :func:`_solver_fun`). ``failed(what, block, t, exc)``
    makes the exception raised when a call raises."""
    put = flat_arena.put
    zero = partial(dx.fill, 0.0)
    live, derivs = tuple(live_calls), tuple(deriv_calls)

    def set_states(t: float, X) -> None:
        put(state_index, X)
        clock.t = t
        who = None
        try:
            for who, call in live:
                call()
        except Exception as exc:
            raise failed("outputs", who, t, exc) from exc

    def evaluate(t: float, X) -> np.ndarray:
        put(state_index, X)
        clock.t = t
        who = None
        try:
            for who, call in live:
                call()
        except Exception as exc:
            raise failed("outputs", who, t, exc) from exc
        zero()
        try:
            for who, call in derivs:
                call()
        except Exception as exc:
            raise failed("derivatives", who, t, exc) from exc
        return dx

    def solver_fun(counter, dead: np.ndarray, stopped: list):
        return _solver_fun(put, state_index, clock, live, derivs, zero, dx, failed, counter,
                           dead, stopped)

    return set_states, evaluate, solver_fun


def _solver_fun(put, state_index, clock, live, derivs, zero, dx, failed, counter, dead, stopped):
    """``fun(t, y)`` for a scipy OdeSolver: evaluate at (t, y) (y the packed states, flat),
    count the evaluation (``counter.evaluations``), stop the rows whose derivative is not
    finite (``dead``, rows whose derivative is set to 0; ``stopped[0]``: whether any is) and
    return a copy of dX/dt, flat (the solver keeps it while the next evaluations run)."""
    flat = dx.reshape(-1)
    nonfinite = partial(flat.dot, np.zeros(flat.size))  # x·0 is 0 for finite x, else NaN
    copy = flat.copy

    def fun(t: float, y: np.ndarray) -> np.ndarray:
        counter.evaluations += 1
        put(state_index, y)
        clock.t = t
        who = None
        try:
            for who, call in live:
                call()
        except Exception as exc:
            raise failed("outputs", who, t, exc) from exc
        zero()
        try:
            for who, call in derivs:
                call()
        except Exception as exc:
            raise failed("derivatives", who, t, exc) from exc
        if nonfinite() != 0.0:  # a row going non-finite: stop integrating it
            np.logical_or(dead, ~np.isfinite(dx).all(axis=1), out=dead)
            stopped[0] = True
        if stopped[0]:
            dx[dead] = 0.0
        return copy()

    return fun
