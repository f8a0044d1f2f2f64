"""The execution plan a Simulator publishes: what one tick calls, in which order, on which arena.

A plan is fixed when the Simulator is built and never changes: the phases of the multirate
cycle, each a tuple of output steps (dependency order) and update steps; the signals with
limits; the arena's shape and the recorded columns; and which engine implements each block.
Loop backends (:mod:`blocks.core.loops`, and the ones engines register) read it and nothing
else of the Simulator, so a backend never depends on the Simulator's internals.
"""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Callable, Mapping

__all__ = ["Step", "Limit", "Integration", "ExecutionPlan", "INTEGRATE"]

#: the name the integration step of a hybrid plan goes by (no block can have it)
INTEGRATE = "(solver)"


@dataclass(frozen=True, eq=False)
class Step:
    """One call of the tick loop: ``call()`` computes ``part`` ("outputs", "update", or
    "compute": the output ``port`` of a block that computes it alone) of ``block``.

    ``index`` is the step's place among the block's steps for that part (a block's kernels are
    several steps, a method one). ``method`` is True where the loop calls the block's own
    method (no kernel or implementation stands for it); ``timed`` where the step reads the
    tick's time (a method, or an implementation's :class:`~blocks.core.engines.AtTime` step)."""

    block: str
    part: str
    port: str
    index: int
    call: Callable[[], None]
    method: bool
    timed: bool


@dataclass(frozen=True)
class Limit:
    """A signal whose magnitude is bounded: arena columns [start, stop) and the bound."""

    signal: str
    start: int
    stop: int
    bound: float


@dataclass(frozen=True, eq=False)
class Integration:
    """What the integration step of a hybrid plan integrates, for a loop that integrates on
    its own: ``solver`` (a :class:`~blocks.core.solver.Solver`); ``states`` (block, state,
    first arena column, column after the last) of every continuous state, in the order the
    integrator packs them; ``live`` the output steps recomputed inside the integration, in
    schedule order (:func:`~blocks.core.continuous.live_units`), and ``live_columns`` the
    arena columns of their outputs (back at their tick values after the interval);
    ``events`` the blocks with event indicators, time events or step events."""

    solver: Any
    states: tuple[tuple[str, str, int, int], ...]
    live: tuple[Step, ...]
    live_columns: tuple[int, ...]
    events: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class ExecutionPlan:
    """What the Simulator runs (see the module docstring). ``phases[k % len(phases)]`` is tick
    k's (outputs, updates); ``recorded_width`` the arena's first columns, which each tick
    records; ``blocks`` and ``contexts`` by block name; ``engines`` the engine each block with
    alternative implementations runs (numpy or another); ``replayable`` whether ticks may run
    speculatively (every block replayable, every step a kernel, no limits); ``continuous``
    whether the diagram has continuous states, integrated from t_k to t_k+1 by the last update
    step of every phase (block ``INTEGRATE``, part "integrate": a loop without an integrator
    of its own cannot run such a plan; ``integration`` says what it integrates)."""

    T: float
    batch: int
    width: int
    recorded_width: int
    phases: tuple[tuple[tuple[Step, ...], tuple[Step, ...]], ...]
    limits: tuple[Limit, ...]
    blocks: Mapping
    contexts: Mapping
    engines: Mapping[str, str]
    replayable: bool
    continuous: bool = False  # continuous states: the last update step integrates them
    integration: Integration | None = None  # what that step integrates (hybrid plans)

    def __post_init__(self):
        for name in ("blocks", "contexts", "engines"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))

    def steps(self):
        """Every distinct step of the plan once, in the order of their first call."""
        seen: dict[int, Step] = {}
        for outs, upds in self.phases:
            for step in (*outs, *upds):
                seen.setdefault(id(step), step)
        return list(seen.values())
