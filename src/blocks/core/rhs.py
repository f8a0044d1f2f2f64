"""The right-hand side of a hybrid run's ODE, compiled once into straight-line Python.

The solver evaluates dX/dt a thousand times per simulated minute or more, so everything that
can be decided once is: which arena elements hold the packed states (flat indices, one
``put`` per evaluation instead of fancy indexing), the live output calls (the plan's own
steps: kernels where a block gives them), and each continuous block's derivative call (its
:meth:`~blocks.core.block.Block.derivative_kernels` where it gives them, else a call of its
``derivatives`` method at the clock's time). An evaluation is then: put the states, set the
clock, run the live calls, zero the derivative buffer (only where a block's ``derivatives``
method runs: kernels write every element), run the derivative calls.

The calls are written out one per line of a function made once per Simulator (as
``dataclasses`` writes its methods), not looped over: a tiny block's kernel costs a few
hundred nanoseconds, the loop's own bookkeeping a third of that again. A step reading the time
is called with t itself, a copy kernel written as its assignment. Which block's call
raised is read from the line the exception passed through, so a correct run pays nothing
for naming the culprit of a failing one.
"""
from __future__ import annotations

from functools import partial
from types import SimpleNamespace
from typing import Callable, Sequence

import numpy as np

from .contract import Clock
from .engines import AtTime, keeps_methods, owner_of

__all__ = ["flat_index", "derivative_calls", "compile_rhs", "straight_line"]


def flat_index(columns: Sequence[int], batch: int, n_columns: int) -> np.ndarray:
    """Indices into a C-contiguous (batch, n_columns) array's flat view of the elements
    (row, columns[j]), row by row: ``flat.take(index)`` is ``array[:, columns]`` flattened and
    ``flat.put(index, X)`` is ``array[:, columns] = X``, each one C call."""
    cols = np.asarray(columns, dtype=np.intp)
    return (np.arange(batch, dtype=np.intp)[:, None] * n_columns + cols[None, :]).reshape(-1)


class _AtClock:
    """``call()``: ``fn(clock.t)``, a step reading the time; the compiled right-hand side
    calls ``fn(t)`` itself (the same value: the clock is set to t first)."""

    __slots__ = ("fn", "clock")

    def __init__(self, fn: Callable[[float], None], clock: Clock):
        self.fn, self.clock = fn, clock

    def __call__(self) -> None:
        self.fn(self.clock.t)


def _method_at(method, clock: Clock, ctx, dx) -> None:
    method(clock.t, ctx, dx)


def derivative_calls(blocks, contexts, clock: Clock,
                     views: dict[str, SimpleNamespace]) -> list[tuple[str, Callable[[], None]]]:
    """(block, zero-argument call) writing each continuous block's derivatives into its
    ``views`` (state -> view of the derivative buffer), in ``blocks``' order: the block's
    derivative kernels, else its method at the clock's time (a ``functools.partial`` of
    it: the calls that may leave an element unwritten)."""
    calls = []
    for bname, dx in views.items():
        blk, ctx = blocks[bname], contexts[bname]
        fast = blk.derivative_kernels(ctx, dx)
        if not keeps_methods(type(blk), owner_of(type(blk), "derivative_kernels"), "derivatives"):
            fast = None  # a subclass's own derivatives, not its base's fast path
        if fast is None:
            calls.append((bname, partial(_method_at, blk.derivatives, clock, ctx, dx)))
        elif isinstance(fast, AtTime):
            calls.append((bname, _AtClock(fast.fn, clock)))
        else:
            calls.extend((bname, f) for f in fast)
    return calls


def _reads_clock(call, clock: Clock):
    """The function ``fn`` where ``call()`` is ``fn(clock.t)`` (this module's
    :class:`_AtClock`, or the plan's ``partial(_call_at, fn, clock)`` of a step reading the
    time), else None."""
    if isinstance(call, _AtClock) and call.clock is clock:
        return call.fn
    if isinstance(call, partial) and getattr(call.func, "__name__", None) == "_call_at" \
            and getattr(call.func, "__module__", None) == "blocks.core.planning" \
            and len(call.args) == 2 and call.args[1] is clock and not call.keywords:
        return call.args[0]
    return None


def _array_store(call):
    """(array, key, value) where ``call()`` is ``array[key] = value`` (a copy kernel:
    ``partial(array.__setitem__, key, value)``), written out as the statement itself (no
    partial and method-wrapper call), else None."""
    if isinstance(call, partial) and len(call.args) == 2 and not call.keywords \
            and getattr(call.func, "__name__", None) == "__setitem__" \
            and isinstance(getattr(call.func, "__self__", None), np.ndarray):
        return (call.func.__self__, *call.args)
    return None


def _method_fallback(call) -> bool:
    return isinstance(call, partial) and call.func is _method_at


class _Lines:
    """Source lines of the compiled function, with the calls it names (``c0``, ``c1``, ...)
    and, for each line that runs one, the block it belongs to."""

    def __init__(self, clock: Clock, time: str = "t"):
        self.clock, self.time, self.text, self.names, self.owner = clock, time, [], {}, {}

    def add(self, line: str) -> None:
        self.text.append(line)

    def calls(self, indent: str, calls) -> None:
        for who, call in calls:
            name = f"c{len(self.names)}"
            self.owner[len(self.text) + 1] = who  # 1-based line numbers, as tracebacks give
            store = _array_store(call)
            if store is not None:
                self.names[name], self.names[f"{name}_key"], self.names[f"{name}_value"] = store
                self.add(f"{indent}{name}[{name}_key] = {name}_value")
                continue
            fn = _reads_clock(call, self.clock)
            self.names[name] = call if fn is None else fn
            self.add(f"{indent}{name}()" if fn is None else f"{indent}{name}({self.time})")


def _evaluation(lines: _Lines, live, derivs, zeroes: bool, indent: str = "    ") -> None:
    """The evaluation's body: put the states, set the clock, the live calls, zero, the
    derivative calls (each in its try, whose handler names the block from the line)."""
    lines.add(f"{indent}put(state_index, X)")
    lines.add(f"{indent}clock.t = t")
    lines.add(f"{indent}try:")
    lines.calls(indent + "    ", live)
    lines.add(f"{indent}    pass")
    lines.add(f"{indent}except Exception as exc:")
    lines.add(f"{indent}    raise failed('outputs', culprit(exc), t, exc) from exc")
    if derivs is None:
        return
    if zeroes:
        lines.add(f"{indent}zero()")
    lines.add(f"{indent}try:")
    lines.calls(indent + "    ", derivs)
    lines.add(f"{indent}    pass")
    lines.add(f"{indent}except Exception as exc:")
    lines.add(f"{indent}    raise failed('derivatives', culprit(exc), t, exc) from exc")


def _compiled(lines: _Lines, name: str, scope: dict):
    """The function ``name`` defined by ``lines`` with ``scope`` and the calls as globals."""
    namespace = {**scope, **lines.names}
    owner = lines.owner

    def culprit(exc: BaseException):
        tb = exc.__traceback__  # its first entry: the compiled function, at the call's line
        return owner.get(tb.tb_lineno) if tb is not None else None

    namespace["culprit"] = culprit
    exec(compile("\n".join(lines.text), f"<blocks right-hand side: {name}>", "exec"), namespace)
    return namespace[name]


def straight_line(calls: Sequence[Callable[[], None]], clock: Clock):
    """``(run, raised_in)``: ``run()`` makes the zero-argument ``calls`` in order, written out
    as the right-hand side's are (a step ``fn(clock.t)`` calls fn with the clock's time when
    it runs); ``raised_in(exc)`` is the call of ``calls`` that ``exc``, raised by ``run()``,
    came from (None: none of them)."""
    lines = _Lines(clock, time="clock.t")
    lines.add("def run():")
    lines.calls("    ", [(call, call) for call in calls])
    lines.add("    pass")
    run = _compiled(lines, "run", {"clock": clock})
    owner = lines.owner

    def raised_in(exc: BaseException):
        tb = exc.__traceback__  # from the handler around run(): its caller's entry first
        while tb is not None and tb.tb_frame.f_code is not run.__code__:
            tb = tb.tb_next
        return owner.get(tb.tb_lineno) if tb is not None else None
    return run, raised_in


def compile_rhs(flat_arena: np.ndarray, state_index: np.ndarray, clock: Clock,
                live_calls: Sequence[tuple[str, Callable[[], None]]],
                deriv_calls: Sequence[tuple[str, Callable[[], None]]], dx: np.ndarray,
                failed: Callable[[str, str | None, float, Exception], Exception]):
    """``(set_states, evaluate, solver_fun)``: ``set_states(t, X)`` puts the packed states X
    (any array of batch × width values, row by row) into the arena at ``state_index`` and
    computes the live outputs at t (s); ``evaluate(t, X)`` does that and writes dX/dt into
    ``dx`` (zeroed first where a block's ``derivatives`` method runs, which may leave an
    element unwritten: it is 0), returning ``dx``; ``solver_fun(counter, dead, stopped)`` is
    the same evaluation as a scipy solver's ``fun(t, y)`` (see :func:`_solver_fun`).
    ``failed(what, block, t, exc)`` makes the exception raised when a call raises."""
    live, derivs = tuple(live_calls), tuple(deriv_calls)
    zeroes = any(_method_fallback(call) for _, call in derivs)
    scope = {"put": flat_arena.put, "state_index": state_index, "clock": clock,
             "zero": partial(dx.fill, 0.0), "failed": failed, "dx": dx}
    lines = _Lines(clock)
    lines.add("def set_states(t, X):")
    _evaluation(lines, live, None, zeroes)
    lines.add("def evaluate(t, X):")
    _evaluation(lines, live, derivs, zeroes)
    lines.add("    return dx")
    set_states = _compiled(lines, "set_states", scope)
    evaluate = _compiled(lines, "evaluate", scope)

    solver_fun = _solver_fun(scope, live, derivs, zeroes)
    return set_states, evaluate, solver_fun


def _solver_fun(scope: dict, live, derivs, zeroes: bool):
    """``make(counter, dead, stopped)``, compiled once (a solver is made every tick where it is
    not carried, and after every event): ``fun(t, y)`` for a scipy OdeSolver, which evaluates
    at (t, y) (y the packed states, flat), counts the evaluation (``counter.evaluations``),
    stops the rows whose derivative is not finite (``dead``, rows whose derivative is set to 0;
    ``stopped[0]``: whether any is) and returns a copy of dX/dt, flat (the solver keeps it
    while the next evaluations run)."""
    dx = scope["dx"]
    flat = dx.reshape(-1)
    lines = _Lines(scope["clock"])
    lines.add("def make(counter, dead, stopped):")
    lines.add("    def fun(t, X):")
    lines.add("        counter.evaluations += 1")
    _evaluation(lines, live, derivs, zeroes, indent="        ")
    lines.add("        if nonfinite() != 0.0:  # a row going non-finite: stop integrating it")
    lines.add("            logical_or(dead, ~isfinite(dx).all(axis=1), out=dead)")
    lines.add("            stopped[0] = True")
    lines.add("        if stopped[0]:")
    lines.add("            dx[dead] = 0.0")
    lines.add("        return copy()")
    lines.add("    return fun")
    return _compiled(lines, "make", {
        **scope, "nonfinite": partial(flat.dot, np.zeros(flat.size)),  # x·0: 0 if finite, else NaN
        "logical_or": np.logical_or, "isfinite": np.isfinite, "copy": flat.copy})
