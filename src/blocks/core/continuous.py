"""Continuous states integrated between ticks: the hybrid part of a run.

After the discrete updates of tick k, every continuous state of the diagram is integrated
together, as one ODE over the whole batch, from t_k to t_k+1 (:class:`ContinuousPart`). Inside
the integration the *live* outputs (:func:`live_units`) are recomputed wherever the solver
evaluates the right-hand side; every other output keeps the value it had at tick k (zero-order
hold). Zero-crossing events stop the integration at the located time (bisection on the
solver's own interpolant: the rk4 step shortened, or the adaptive method's dense output), and
time events at the time a block asks for; then the blocks' ``on_event`` runs and the
integration restarts from the states it leaves.

A crossing is a change of sign of an indicator from a nonzero value, so an indicator that
starts a segment at zero (the state an event update left, a ball on the ground) does not
trigger again at once.
"""
from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Callable, Sequence

import numpy as np

from .block import Block
from .contract import Clock, overrides
from .diagram import Diagram, Unit
from .errors import DiagramError, RunTerminated
from .rhs import compile_rhs, derivative_calls, flat_index
from .solver import Solver

__all__ = ["IntegrationError", "live_units", "has_continuous_states", "ContinuousPart"]

#: bisection of an event time stops when the bracket is this small relative to max(1, |t|), s
_EVENT_TOLERANCE = 1e-13
#: events handled in one sample interval before the run is refused (chattering)
_MAX_EVENTS_PER_INTERVAL = 1000


class IntegrationError(Exception):
    """A block's derivatives, indicators or event handling raised, or the solver failed,
    inside the integration: ``block`` (or None: the solver) and ``time`` (s) say where."""

    def __init__(self, message: str, *, block: str | None, time: float):
        self.block, self.time = block, time
        super().__init__(message)


def has_continuous_states(diagram: Diagram) -> bool:
    """Whether any block of ``diagram`` declares a continuous state."""
    return any(blk.continuous_states for blk in diagram.blocks.values())


def _held_block(blk: Block) -> bool:
    """A block whose outputs keep their discrete meaning (held between ticks)."""
    return bool(blk.discrete_states) or blk.every != 1 or blk.external_input


def live_units(diagram: Diagram) -> list[Unit]:
    """The output computations re-evaluated inside the integration, in schedule order: those
    of blocks with continuous states, and those of blocks without discrete state and with
    ``every: 1`` that depend on time (``time_varying``) or read a live output through a
    feedthrough input. Checks that continuous blocks run at every tick and define
    ``derivatives``."""
    live_ports: set[tuple[str, str]] = set()
    found = []
    for bname, blk in diagram.blocks.items():
        if blk.continuous_states:
            if blk.every != 1:
                raise DiagramError(f"{blk.type_label()} has continuous states, which are "
                                   f"integrated at every instant: it cannot run 'every' "
                                   f"{blk.every} ticks", block=bname, param="every",
                                   location=blk.param_locations.get("every", blk.location))
            if not overrides(blk, "derivatives"):
                raise DiagramError(f"{blk.type_label()} declares continuous states "
                                   f"{', '.join(blk.continuous_states)} but no derivatives() "
                                   f"method", block=bname, location=blk.location)
    for u in diagram.order:
        blk = diagram.blocks[u.block]
        if blk.continuous_states:
            live = True
        elif _held_block(blk):
            live = False
        else:
            reads = {i for p in u.ports for i in blk.output_ports[p].depends_on}
            live = blk.time_varying or any(diagram.driver[(u.block, i)] in live_ports for i in reads)
        if live:
            found.append(u)
            live_ports.update((u.block, p) for p in u.ports)
    return found


class ContinuousPart:
    """Integrates a Simulator's continuous states over one sample interval (:meth:`advance`).

    ``diagram``, ``contexts`` (by block), ``view(signal)`` (the arena's (batch, width) view of
    a signal), ``offsets`` (signal -> arena columns), ``arena``, ``clock`` (set to the time of
    each evaluation, read by the live outputs' calls), ``live_calls`` ((block, call) in
    schedule order: the live outputs) and ``solver``."""

    def __init__(self, diagram: Diagram, contexts, arena: np.ndarray, offsets, clock: Clock,
                 live_calls: Sequence[tuple[str, Callable[[], None]]], solver: Solver):
        self.diagram, self.contexts, self.arena, self.clock = diagram, contexts, arena, clock
        if not arena.flags.c_contiguous:  # the flat indices below address it through one view
            raise ValueError("the arena must be C-contiguous")
        self._flat = arena.reshape(-1)
        batch, n_columns = arena.shape
        # the live outputs hold the tick's values again after the interval (signal() shows
        # the last tick's outputs, as in a discrete run)
        live = [offsets[f"{u.block}.{p}"] for u in live_units(diagram) for p in u.ports]
        self._live_index = flat_index([c for a, b in live for c in range(a, b)], batch, n_columns)
        self.solver = solver
        self.live_calls = list(live_calls)
        self.batch = batch
        columns, self.states = [], []  # states: (block, state, packed start, packed stop)
        pos = 0
        for bname, blk in diagram.blocks.items():
            for sname in blk.continuous_states:
                a, b = offsets[f"{bname}.{sname}"]
                columns.extend(range(a, b))
                self.states.append((bname, sname, pos, pos + b - a))
                pos += b - a
        self.width = pos
        self._index = flat_index(columns, batch, n_columns)  # the packed states, row by row
        self._dx = np.zeros((self.batch, self.width))
        views = {}
        for bname, blk in diagram.blocks.items():
            if blk.continuous_states:
                views[bname] = SimpleNamespace(**{s: self._dx[:, a:b] for n, s, a, b in self.states
                                                  if n == bname})
        self._set, self._evaluate, self._solver_fun = compile_rhs(
            self._flat, self._index, clock, self.live_calls,
            derivative_calls(diagram.blocks, contexts, clock, views), self._dx, _raised)
        self._no_row_stopped = bytes(self.batch)  # _dead's bytes while no row is stopped
        self._indicators = []  # (block, method, ctx, out, first column)
        n = 0
        for bname, blk in diagram.blocks.items():
            if blk.event_indicator_count:
                out = np.zeros((self.batch, blk.event_indicator_count))
                self._indicators.append((bname, blk, contexts[bname], out, n))
                n += blk.event_indicator_count
        self.n_indicators = n
        self._timed = [(bname, blk, contexts[bname]) for bname, blk in diagram.blocks.items()
                       if overrides(blk, "next_time_event")]
        self._stepped = [(bname, blk, contexts[bname]) for bname, blk in diagram.blocks.items()
                         if blk.continuous_states and overrides(blk, "step_completed")]
        self._dead = np.zeros(self.batch, dtype=bool)
        self._ended: RunTerminated | None = None  # rows a block's event ended, this interval
        self.evaluations = 0  # right-hand side evaluations since the Simulator was built
        # an adaptive solver may run on across ticks (one solve, values at the ticks from its
        # interpolant) where nothing the integration reads changes at a tick: every input of
        # the continuous part comes from the continuous part itself or from a block that only
        # sets its outputs at reset (Constant), and no block has events (nor step events)
        self.carries = (solver.adaptive and not self._indicators and not self._timed
                        and not self._stepped
                        and self._reads_nothing_held(diagram, live_units(diagram)))
        self._carried = None  # (solver object, time, states) where the last interval ended
        # the ticks inside the last solver step after the one it was taken for, and the
        # states there (one contiguous packed row per tick), the next one to use first
        self._ahead_ticks: list = []
        self._ahead_values: list = []
        self._ahead_next = 0

    @staticmethod
    def _reads_nothing_held(diagram: Diagram, live: list[Unit]) -> bool:
        live_blocks = {u.block for u in live}
        for u in live:
            blk = diagram.blocks[u.block]
            reads = set(blk.inputs) if blk.continuous_states else \
                {i for p in u.ports for i in blk.output_ports[p].depends_on}
            for name in reads:
                src, _ = diagram.driver[(u.block, name)]
                driver = diagram.blocks[src]
                if src in live_blocks:
                    continue
                if driver.external_input or driver.states or overrides(driver, "outputs") \
                        or any(p.compute for p in driver.output_ports.values()):
                    return False
        return True

    # ------------------------------------------------------------------ evaluation
    # _set(t, X): put the states X ((batch, width)) at time t into the arena and compute the
    # live outputs from them (compiled in __init__, see blocks.core.rhs)

    def derivative(self, t: float, X: np.ndarray) -> np.ndarray:
        """dX/dt at time t (s), (batch, width), into a buffer reused by the next call."""
        self.evaluations += 1
        return self._evaluate(t, X)

    def _states(self) -> np.ndarray:
        """The packed states now in the arena, (batch, width) (a new array)."""
        return self._flat.take(self._index).reshape(self.batch, self.width)

    def _rows_stopped(self) -> bool:
        """Whether a row's integration is stopped (``_dead.any()``, without a reduction)."""
        return self._dead.tobytes() != self._no_row_stopped

    def indicators(self, t: float, X: np.ndarray) -> np.ndarray:
        """Every event indicator at time t, (batch, n_indicators) (a new array)."""
        self._set(t, X)
        parts = []
        for bname, blk, ctx, out, _ in self._indicators:
            try:
                blk.event_indicators(t, ctx, out)
            except Exception as exc:
                raise IntegrationError(f"event_indicators() raised {type(exc).__name__}: {exc}",
                                       block=bname, time=t) from exc
            parts.append(out)
        return np.concatenate(parts, axis=1) if len(parts) > 1 else parts[0].copy()

    # ------------------------------------------------------------------ one interval
    def advance(self, t0: float, t1: float) -> None:
        """Integrate the arena's continuous states from t0 to t1 (s), handling the events in
        between; the clock is back at t0 afterwards."""
        X = self._flat.take(self._index)  # packed, row by row
        if self.carries:
            carried, j = self._carried, self._ahead_next
            if j < len(self._ahead_ticks) and self._ahead_ticks[j] == t1 and carried is not None \
                    and carried[1] == t0 and carried[2] == X.tobytes() \
                    and self._dead.tobytes() == self._no_row_stopped:
                # the most frequent interval, here rather than in _carry (a frame less): a
                # tick inside the carried solver's last step, its states already interpolated
                X1 = self._ahead_values[j]
                self._ahead_next = j + 1
                self._carried = (carried[0], t1, X1.tobytes())
                self._flat.put(self._index, X1)
                self.clock.t = t0
                return
            if self._carry(t0, t1, X):
                return
        X = X.reshape(self.batch, self.width)
        tick_outputs = self._flat.take(self._live_index)
        self._carried = None
        self._dead[...] = False
        self._ended = None
        t, events = t0, 0
        while t1 - t > _EVENT_TOLERANCE * max(1.0, abs(t1)):
            t_end, timed = t1, []
            if self._timed:
                self._set(t, X)
                for bname, blk, ctx in self._timed:
                    try:
                        when = blk.next_time_event(t, ctx)
                    except Exception as exc:
                        raise IntegrationError(f"next_time_event() raised {type(exc).__name__}: "
                                               f"{exc}", block=bname, time=t) from exc
                    if when is None or not when > t:
                        continue
                    if when < t_end - _EVENT_TOLERANCE * max(1.0, abs(when)):
                        t_end, timed = float(when), [(bname, blk, ctx)]
                    elif abs(when - t_end) <= _EVENT_TOLERANCE * max(1.0, abs(when)):
                        timed.append((bname, blk, ctx))
            t, X, crossed = self._segment(t, t_end, X)
            if crossed is not None:
                X = self._handle_crossing(t, X, crossed)
            elif timed and t_end - t <= _EVENT_TOLERANCE * max(1.0, abs(t_end)):
                X = self._handle_time_event(t, X, timed)  # (not where a step event stopped first)
            if crossed is not None or timed:
                events += 1
                if events > _MAX_EVENTS_PER_INTERVAL:
                    raise IntegrationError(f"more than {_MAX_EVENTS_PER_INTERVAL} events between "
                                           f"t = {t0:.6g} s and {t1:.6g} s (chattering)",
                                           block=None, time=t)
        if self._rows_stopped():  # rows whose derivative went non-finite: the tick freezes them
            X[self._dead] = np.nan
        self._flat.put(self._index, X)
        self._flat.put(self._live_index, tick_outputs)
        self.clock.t = t0
        if self._ended is not None:  # the tick's update ends those rows (Simulator._end_rows)
            raise self._ended

    def _carry(self, t0: float, t1: float, X: np.ndarray) -> bool:
        """Integrate to t1 with the solver left running by the last interval, if it ended at
        t0 with the states now in the arena (nothing wrote them since: no reset, no frozen
        row, no analysis setting them), else a new one; the states at t1 from its
        interpolant. False (nothing done, the arena as it was) where the solver fails: the
        caller integrates the interval on its own, finding the rows that fail."""
        carried = self._carried
        fresh = carried is None or carried[1] != t0 or carried[2] != X.tobytes() \
            or self._dead.tobytes() != self._no_row_stopped
        # a tick inside the solver's last step costs no evaluation (the live outputs keep the
        # tick's values, no row can stop); otherwise they are saved to be put back after them
        j = self._ahead_next
        if not fresh and j < len(self._ahead_ticks) and self._ahead_ticks[j] == t1:
            self._ahead_next = j + 1
            ode, X1 = carried[0], self._ahead_values[j]
        else:
            tick_outputs = self._flat.take(self._live_index)
            if fresh:
                ode = self._solver_from(t0, X, np.inf)
                self._ahead_ticks = []
            else:
                ode = carried[0]
            try:
                while ode.t < t1:
                    message = ode.step()
                    if ode.status == "failed":
                        raise IntegrationError(message or "failed", block=None, time=ode.t)
            except IntegrationError as exc:
                if exc.block is not None:
                    raise
                self._carried = None
                self._flat.put(self._index, X)
                self._flat.put(self._live_index, tick_outputs)
                self.clock.t = t0
                return False
            X1 = self._states_at_ticks(ode, t1)
            self._flat.put(self._live_index, tick_outputs)
            if self._rows_stopped():  # a row's derivative went non-finite: the tick freezes it
                X1 = X1.reshape(self.batch, self.width)
                X1[self._dead] = np.nan
        self._carried = (ode, t1, X1.tobytes())
        self._flat.put(self._index, X1)
        self.clock.t = t0
        return True

    def _states_at_ticks(self, ode, t1: float) -> np.ndarray:
        """The packed states at t1 (flat, a new array) and, kept for the next intervals, at
        every later tick inside the solver's last step: one interpolant call for all of them
        (as solve_ivp's t_eval)."""
        if ode.t == t1:
            self._ahead_ticks = []
            return ode.y.copy()
        T = self.diagram.T
        k1 = round(t1 / T)
        ticks = [k * T for k in range(k1, k1 + max(1, int((ode.t - t1) / T) + 1)) if k * T <= ode.t]
        values = ode.dense_output()(np.array(ticks))  # (n, len(ticks))
        rows = values.T.copy()  # one tick's states contiguous: put and tobytes copy nothing
        self._ahead_ticks, self._ahead_values, self._ahead_next = ticks, list(rows), 1
        return rows[0].copy()

    def _handle_crossing(self, t: float, X: np.ndarray, crossed: np.ndarray) -> np.ndarray:
        self._set(t, X)
        for bname, blk, ctx, out, first in self._indicators:
            rows = np.flatnonzero(crossed[:, first:first + out.shape[1]].any(axis=1))
            if rows.size:
                self._on_event(bname, blk, ctx, t, rows)
        return self._states()

    def _handle_time_event(self, t: float, X: np.ndarray, timed) -> np.ndarray:
        self._set(t, X)
        rows = np.arange(self.batch)
        for bname, blk, ctx in timed:
            self._on_event(bname, blk, ctx, t, rows)
        return self._states()

    def _end(self, exc: RunTerminated) -> None:
        """A block's event ended rows (an FMU's terminateSimulation): the block keeps them still
        from then on, the other rows integrate to the interval's end, and then the ending is
        raised, as from an update at this tick (ticks up to it kept, those rows frozen)."""
        if self._ended is None:
            self._ended = exc
        elif exc.rows is None or self._ended.rows is None:
            self._ended.rows = None
        else:
            self._ended.rows = sorted(set(self._ended.rows) | set(exc.rows))

    def _step_events(self, t: float, X: np.ndarray):
        """After an accepted step to t: the blocks' step_completed, and on_event for the rows
        that ask for a step event. The states the events leave, or None (no event)."""
        if not self._stepped:
            return None
        self._set(t, X)
        asked = False
        for bname, blk, ctx in self._stepped:
            try:
                rows = blk.step_completed(t, ctx)
            except RunTerminated as exc:
                self._end(exc)
                continue
            except Exception as exc:
                raise IntegrationError(f"step_completed() raised {type(exc).__name__}: {exc}",
                                       block=bname, time=t) from exc
            if rows is not None and len(rows):
                self._on_event(bname, blk, ctx, t, np.asarray(rows, dtype=np.intp))
                asked = True
        return self._states() if asked else None

    def _on_event(self, bname, blk, ctx, t, rows) -> None:
        try:
            blk.on_event(t, ctx, rows)
        except RunTerminated as exc:
            self._end(exc)
        except Exception as exc:
            raise IntegrationError(f"on_event() raised {type(exc).__name__}: {exc}", block=bname,
                                   time=t) from exc

    def _segment(self, t: float, t_end: float, X: np.ndarray):
        """Integrate from t towards t_end; stop early at the first zero crossing. Returns
        (time reached, states there, crossed (batch, n_indicators) bools or None)."""
        if self.solver.adaptive:
            return self._adaptive_rows(t, t_end, X)
        return self._rk4_segment(t, t_end, X)

    def _adaptive_rows(self, t: float, t_end: float, X: np.ndarray):
        """The adaptive segment; where the solver fails (a row blowing up makes the step
        vanish), the rows that fail alone are found, stopped (their states become NaN at the
        interval's end, so the tick's check reports and freezes them, as a diverged row) and
        the others integrated without them."""
        try:
            return self._adaptive_segment(t, t_end, X)
        except IntegrationError as exc:
            if exc.block is not None:
                raise
            failure = exc
        running = np.flatnonzero(~self._dead)
        failing = []
        for row in running:
            self._dead[...] = True
            self._dead[row] = False
            try:
                self._adaptive_segment(t, t_end, X)
            except IntegrationError as exc:
                if exc.block is not None:
                    raise
                failing.append(row)
        self._dead[...] = True
        self._dead[running] = False
        if not failing:
            raise failure
        self._dead[failing] = True
        return self._adaptive_segment(t, t_end, X)

    # ------------------------------------------------------------------ rk4
    def _rk4_step(self, t: float, X: np.ndarray, h: float) -> np.ndarray:
        f = self.derivative
        k1 = f(t, X).copy()
        k2 = f(t + 0.5 * h, X + (0.5 * h) * k1).copy()
        k3 = f(t + 0.5 * h, X + (0.5 * h) * k2).copy()
        k4 = f(t + h, X + h * k3)
        return X + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    def _rk4_segment(self, t: float, t_end: float, X: np.ndarray):
        h = self.diagram.T / self.solver.substeps
        n = max(1, math.ceil((t_end - t) / h - 1e-9))
        h = (t_end - t) / n
        g = self.indicators(t, X) if self.n_indicators else None
        for j in range(n):
            ts = t + j * h
            te = t_end if j == n - 1 else t + (j + 1) * h
            Xn = self._rk4_step(ts, X, te - ts)
            if g is not None:
                g_new = self.indicators(te, Xn)
                if _crossings(g, g_new).any():
                    return self._locate(ts, te, g, lambda s, X0=X, t0=ts: self._rk4_step(t0, X0, s - t0))
                g = g_new
            X = Xn
            after = self._step_events(te, X)
            if after is not None:  # a step event: the segment ends there
                return te, after, None
        return t_end, X, None

    # ------------------------------------------------------------------ adaptive
    def _solver_from(self, t: float, X: np.ndarray, t_bound: float):
        """A scipy OdeSolver of the method chosen, from states X at t towards t_bound."""
        from scipy import integrate

        s = self.solver
        # whether a row is stopped: checked once here, then kept up to date by fun
        fun = self._solver_fun(self, self._dead, [self._rows_stopped()])
        max_step = s.max_step if s.max_step is not None else np.inf
        return getattr(integrate, s.method)(fun, t, X.ravel(), t_bound, rtol=s.rtol, atol=s.atol,
                                            max_step=max_step)

    def _adaptive_segment(self, t: float, t_end: float, X: np.ndarray):
        s = self.solver
        shape = X.shape
        ode = self._solver_from(t, X, t_end)
        g = self.indicators(t, X) if self.n_indicators else None
        while ode.status == "running":
            t_prev = ode.t
            message = ode.step()
            if ode.status == "failed":
                raise IntegrationError(f"the {s.method} solver failed at t = {ode.t:.9g} s: "
                                       f"{message}", block=None, time=ode.t)
            if g is not None:
                y = ode.y.reshape(shape)
                g_new = self.indicators(ode.t, y)
                if _crossings(g, g_new).any():
                    dense = ode.dense_output()
                    return self._locate(t_prev, ode.t, g, lambda tm: dense(tm).reshape(shape))
                g = g_new
            after = self._step_events(ode.t, ode.y.reshape(shape).copy())
            if after is not None:  # a step event: the segment ends there
                return ode.t, after, None
        return t_end, ode.y.reshape(shape).copy(), None

    # ------------------------------------------------------------------ events
    def _locate(self, lo: float, hi: float, g_before: np.ndarray, states_at):
        """The first time in (lo, hi] at which an indicator has crossed (bisection on
        ``states_at(t)``, the step's own interpolant): (t, states, crossed)."""
        tol = _EVENT_TOLERANCE * max(1.0, abs(hi))
        X_hi = states_at(hi)
        crossed = _crossings(g_before, self.indicators(hi, X_hi))
        for _ in range(200):
            if hi - lo <= tol:
                break
            mid = 0.5 * (lo + hi)
            X_mid = states_at(mid)
            c = _crossings(g_before, self.indicators(mid, X_mid))
            if c.any():
                hi, X_hi, crossed = mid, X_mid, c
            else:
                lo = mid
        return hi, np.array(X_hi), crossed


def _raised(what: str, block: str | None, t: float, exc: Exception) -> IntegrationError:
    """The error of a block's method ``what`` (outputs, derivatives) raising at time t (s)."""
    return IntegrationError(f"{what}() raised {type(exc).__name__}: {exc}", block=block, time=t)


def _crossings(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """Where an indicator changed sign from a nonzero value (reaching zero counts)."""
    return (before != 0) & (np.sign(after) != np.sign(before))
