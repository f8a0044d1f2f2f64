"""The FMU block's model-exchange side: a model-exchange FMU's continuous states are continuous
states of the diagram, integrated by the diagram's solver.

Wherever the solver evaluates the diagram, each batch row's FMU instance is given the time,
its states and its inputs, and asked for its outputs, derivatives or event indicators. A
crossing of an event indicator (located by the solver), a time event the FMU asked for, or a
step event (completedIntegratorStep after an accepted solver step) runs the FMU's event
update: enterEventMode, then fmi2NewDiscreteStates / fmi3UpdateDiscreteStates until it needs
no more, re-reading the states where it changed them, then enterContinuousTimeMode.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np

from ..core.errors import RunTerminated
from .instance import FMUError, _Instance

STATES = "fmu_states"  # the continuous state of the block: the FMU's states, in its order
CO_SIMULATION, MODEL_EXCHANGE, AUTO = "co_simulation", "model_exchange", "auto"


def variable_size(md, variable) -> int:
    """Elements of a variable: 1 for a scalar, the product of an FMI 3 array's dimensions (a
    structural parameter's start value where the size is one). ValueError if it has none."""
    size = 1
    for d in getattr(variable, "dimensions", None) or ():
        if d.start is not None:
            size *= int(d.start)
            continue
        ref = next((v for v in md.modelVariables if v.valueReference == d.valueReference), None)
        if ref is None or ref.start is None:
            raise ValueError(f"the size of {variable.name} has no start value")
        size *= int(ref.start)
    return size


def state_count(md) -> int:
    """The number of continuous states: the elements of the derivatives ModelStructure lists."""
    return sum(variable_size(md, d.variable) for d in md.derivatives)


def choose_interface(md, requested: str, fmu_name: str) -> str:
    """co_simulation or model_exchange: the one ``requested``, or for ``auto`` co-simulation
    where the FMU has it, else model exchange. ValueError (one line) where the FMU lacks it."""
    has = {CO_SIMULATION: md.coSimulation is not None, MODEL_EXCHANGE: md.modelExchange is not None}
    if requested == AUTO:
        if not any(has.values()):
            kind = "a scheduled-execution-only FMU" if md.scheduledExecution is not None else \
                "an FMU without any interface"
            raise ValueError(f"{fmu_name} is {kind}; the FMU block runs co-simulation and "
                             "model-exchange FMUs")
        return CO_SIMULATION if has[CO_SIMULATION] else MODEL_EXCHANGE
    if not has[requested]:
        other = [k for k, v in has.items() if v]
        hint = f"; it has {other[0]}: write interface: {other[0]} (or auto)" if other else ""
        raise ValueError(f"{fmu_name} has no {requested.replace('_', '-')} interface{hint}")
    return requested


def unsupported(md, fmu_name: str) -> str | None:
    """Why the FMU block cannot run this model-exchange FMU, or None."""
    if any(getattr(v, "type", None) == "Clock" for v in md.modelVariables):
        return f"{fmu_name} has clocks, which the FMU block does not run in model exchange"
    if md.modelExchange.needsExecutionTool:
        return f"{fmu_name} needs its execution tool (needsExecutionTool), which cannot run here"
    return None


class ExchangeInstance(_Instance):
    """One model-exchange FMU instance (one batch row): what the block asks of it at a time."""

    def __init__(self, block, folder: str, name: str, n_states: int, n_indicators: int):
        super().__init__(block, folder, name)
        self.n_states, self.n_indicators = n_states, n_indicators
        # ctypes buffers: the states, their derivatives, the event indicators
        self._x, self._dx = np.zeros(max(n_states, 1)), np.zeros(max(n_states, 1))
        self._z = np.zeros(max(n_indicators, 1))
        self.next_time = math.inf  # s: the FMU's next time event
        interface = block.md.modelExchange
        self.needs_completed_step = (bool(interface.needsCompletedIntegratorStep) if self.v3
                                     else not interface.completedIntegratorStepNotNeeded)
        self.what = f"block '{block.name}': {block.fmu_path.name} ({name})"  # for _end's message

    def _call(self, what: str, function, *args):
        try:
            return function(*args)
        except Exception as exc:  # an FMICallException: Error, Fatal or Discard
            raise FMUError(f"{self.block.fmu_path.name} ({self.name}): {what} failed: {exc}"
                           f"{self._last_log()}") from None

    @staticmethod
    def _pointer(a: np.ndarray):
        return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def at(self, t: float, x: np.ndarray, inputs) -> None:
        """Time t (s), the states x and the inputs ((group, values) pairs) of the FMU."""
        s = self.slave
        self._call("setTime", s.setTime, float(t))
        if self.n_states:
            self._x[:] = x
            self._call("setContinuousStates", s.setContinuousStates, self._pointer(self._x), self.n_states)
        for group, values in inputs:
            self.set(group, values)

    def derivatives(self, out: np.ndarray) -> None:
        name = "getContinuousStateDerivatives" if self.v3 else "getDerivatives"
        self._call(name, getattr(self.slave, name), self._pointer(self._dx), self.n_states)
        out[:] = self._dx[:self.n_states]

    def indicators(self, out: np.ndarray) -> None:
        self._call("getEventIndicators", self.slave.getEventIndicators, self._pointer(self._z),
                   self.n_indicators)
        out[:] = self._z[:self.n_indicators]

    def states(self, out: np.ndarray) -> None:
        """The FMU's states now into ``out`` (after an event update changed them)."""
        if self.n_states:
            self._call("getContinuousStates", self.slave.getContinuousStates, self._pointer(self._x),
                       self.n_states)
            out[:] = self._x[:self.n_states]

    def event_update(self, t: float, x_out: np.ndarray) -> None:
        """The event iteration at t (in Event Mode), then Continuous-Time Mode; the states it
        leaves go to ``x_out``; sets ``next_time`` and, where the FMU ends the simulation,
        ``ended``."""
        update = self.slave.updateDiscreteStates if self.v3 else self.slave.newDiscreteStates
        name = "updateDiscreteStates" if self.v3 else "newDiscreteStates"
        changed, self.next_time = False, math.inf
        for _ in range(1000):
            more, terminate, _, values_changed, next_defined, next_time = self._call(name, update)
            changed |= bool(values_changed)
            if terminate:
                self._end(self.what, t)
                break
            if not more:
                if next_defined:
                    self.next_time = float(next_time)
                break
        else:
            raise FMUError(f"{self.block.fmu_path.name} ({self.name}): the event iteration at "
                           f"t = {t:.9g} s did not settle in 1000 updates")
        if changed or self.ended is not None:
            self.states(x_out)
        if self.ended is None:
            self._call("enterContinuousTimeMode", self.slave.enterContinuousTimeMode)

    def event(self, t: float, x_out: np.ndarray) -> None:
        """An event at t (the states and inputs already set by :meth:`at`)."""
        self._call("enterEventMode", self.slave.enterEventMode)
        self.event_update(t, x_out)

    def completed_step(self, t: float) -> bool:
        """completedIntegratorStep after an accepted solver step to t (s): whether the FMU asks
        for an event now (a step event); ends the simulation where it says so."""
        if not self.needs_completed_step:
            return False
        enter, terminate = self._call("completedIntegratorStep", self.slave.completedIntegratorStep)
        if terminate:
            self._end(self.what, t)
        return bool(enter)


class ModelExchange:
    """The FMU block's run-time methods in model exchange (the block delegates to these)."""

    def __init__(self, block):
        self.block = block

    def inputs(self, ctx, row: int):
        return [(g, getattr(ctx, _port(g))[row]) for g in self.block.inputs_fmu]

    @staticmethod
    def live_rows(ctx, ended: bool = False):
        """(row, instance) of the rows still running (``ended``: of those that have just ended,
        not yet frozen)."""
        return [(row, fmu) for row, fmu in enumerate(ctx.fmus)
                if not fmu.discarded and (fmu.ended is not None) == ended]

    @staticmethod
    def _finite(states: np.ndarray, row: int) -> bool:
        """Whether the solver's states of ``row`` are finite: a diverging row's are not, and its
        FMU is not asked (it would reject them); the row's outputs and derivatives become NaN,
        which the simulator reports and freezes as any divergence."""
        return bool(np.isfinite(states[row]).all())

    def leave_initialisation(self, ctx) -> None:
        states = getattr(ctx, STATES)
        for row, fmu in enumerate(ctx.fmus):
            fmu.exit_initialisation()  # to Event Mode: the event iteration at t = 0
            fmu.event_update(0.0, states[row])
            fmu.states(states[row])
        self._end_if_terminated(ctx, [r for r, f in enumerate(ctx.fmus) if f.ended is not None])

    def outputs(self, t: float, ctx, groups) -> None:
        states = getattr(ctx, STATES)
        for row, fmu in enumerate(ctx.fmus):
            if not fmu.stepping:
                for g in groups:
                    getattr(ctx, _port(g))[row] = 0.0
                continue
            if fmu.discarded or not self._finite(states, row):
                for g in groups:
                    getattr(ctx, _port(g))[row] = np.nan
                continue
            fmu.at(t, states[row], self.inputs(ctx, row))
            for g in groups:
                getattr(ctx, _port(g))[row] = fmu.read(g)

    def derivatives(self, t: float, ctx, dx) -> None:
        states, out = getattr(ctx, STATES), getattr(dx, STATES)
        for row, fmu in self.live_rows(ctx):
            if not self._finite(states, row):
                out[row] = np.nan
                continue
            fmu.at(t, states[row], self.inputs(ctx, row))
            fmu.derivatives(out[row])

    def event_indicators(self, t: float, ctx, out: np.ndarray) -> None:
        states = getattr(ctx, STATES)
        for row, fmu in enumerate(ctx.fmus):
            if fmu.discarded or fmu.ended is not None or not self._finite(states, row):
                out[row] = 1.0  # frozen: never crosses
                continue
            fmu.at(t, states[row], self.inputs(ctx, row))
            fmu.indicators(out[row])

    def on_event(self, t: float, ctx, rows) -> None:
        states = getattr(ctx, STATES)
        for row in rows:
            fmu = ctx.fmus[row]
            if fmu.discarded or fmu.ended is not None:
                continue
            fmu.at(t, states[row], self.inputs(ctx, row))
            fmu.event(t, states[row])
        self._end_if_terminated(ctx, [r for r in rows if ctx.fmus[r].ended is not None])

    def next_time_event(self, t: float, ctx) -> float | None:
        times = [fmu.next_time for _, fmu in self.live_rows(ctx) if t < fmu.next_time < math.inf]
        return min(times) if times else None

    def step_completed(self, t: float, ctx) -> np.ndarray:
        """The rows whose FMU asks for a step event after the solver's step that reached t."""
        states = getattr(ctx, STATES)
        rows = []
        for row, fmu in self.live_rows(ctx):
            if fmu.needs_completed_step and self._finite(states, row):
                fmu.at(t, states[row], self.inputs(ctx, row))
                if fmu.completed_step(t):
                    rows.append(row)
        self._end_if_terminated(ctx, [r for r, f in self.live_rows(ctx, ended=True)])
        return np.array(rows, dtype=np.intp)

    def _end_if_terminated(self, ctx, rows) -> None:
        """An FMU that ended the simulation ends the run there (in a batch, only its row)."""
        if not rows:
            return
        message, when = ctx.fmus[rows[0]].ended
        for r in rows:
            ctx.fmus[r].discarded = True
        raise RunTerminated(f"terminated at t = {when:.6g} s: {message}", block=self.block.name,
                            time=when, rows=list(rows))


def _port(group) -> str:
    from .ports import port_name

    return port_name(group.name)
