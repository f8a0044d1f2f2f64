"""How a Simulator is compiled from its diagram: the arena, the contexts, and the plan.

:class:`Planning` is the part of :class:`~blocks.core.simulator.Simulator` that lays every
output and state out side by side in one (batch, n) float64 array (the arena, recorded
columns first), binds each block's context to its views, picks each block's implementation
for the run's engine (:mod:`blocks.core.engines`), publishes the immutable
:class:`~blocks.core.plan.ExecutionPlan` and chooses the loop backend that runs it.
"""
from __future__ import annotations

from functools import partial

import numpy as np

from . import engines
from .block import Context, block_context
from .contract import Clock, at_clock, check_contract, check_init_wrote_nothing, overrides
from .errors import DiagramError
from .initialization import initialization_order, inputs_known_at_start
from .loops import SpeculativeLoop
from .continuous import ContinuousPart, has_continuous_states, live_units
from .plan import INTEGRATE, ExecutionPlan, Integration, Limit, Step
from .recorder import Recorder

#: arenas up to this many values are checked for finiteness with one dot product (x·0 is 0 for
#: finite x, NaN otherwise); BLAS runs larger dots on several threads, which stalls on a busy
#: machine (2-25 ms for 325,000 values on two shared cores, 0.3 ms on one), so larger arenas
#: are checked element-wise
_DOT_CHECK_MAX = 10_000

def _call_at(fn, clock: Clock) -> None:
    fn(clock.t)


def _nonfinite_flag(values: np.ndarray) -> float:
    """0.0 if every value is finite, else 1.0 (what the dot check returns, but thread-free)."""
    return 0.0 if np.isfinite(values).all() else 1.0



class Planning:
    def _layout(self) -> None:
        d = self.diagram
        outputs = [f"{b}.{p}" for b, blk in d.blocks.items() for p in blk.output_ports]
        states = [f"{b}.{s}" for b, blk in d.blocks.items() for s in blk.states]
        # the recorded signals' outputs and states first, so a tick records one slice
        recorded = list(dict.fromkeys(d.source_of(s) for s in d.recorded))
        ordered = recorded + [s for s in outputs + states if s not in recorded]
        self.offsets: dict[str, tuple[int, int]] = {}
        pos = 0
        for sig in ordered:
            w = d.widths[sig]
            self.offsets[sig] = (pos, pos + w)
            pos += w
        for (bname, port), (src, src_port) in d.driver.items():  # an input is its driver's view
            self.offsets[f"{bname}.{port}"] = self.offsets[f"{src}.{src_port}"]
        n_rec = sum(d.widths[s] for s in recorded)
        try:
            self.arena = np.zeros((self.batch, pos))
            self._flat = self.arena.reshape(-1)
            # nonzero when the arena holds a non-finite value
            self._nonfinite = (partial(self._flat.dot, np.zeros(self._flat.size))
                               if self._flat.size <= _DOT_CHECK_MAX else
                               partial(_nonfinite_flag, self._flat))
            self._recorder = Recorder(self.arena[:, :n_rec])
        except (MemoryError, ValueError, OverflowError) as exc:  # absurd widths or batch
            raise DiagramError(f"the signals of {self.batch} configuration(s) x {pos} values "
                               f"do not fit in memory: {exc}") from None
        self._state_signals = states
        self._output_signals = [f"{u.block}.{p}" for u in d.order for p in u.ports]

    def view(self, signal: str) -> np.ndarray:
        """The live (batch, width) array of an output, input or state: read it, do not keep
        it."""
        a, b = self.offsets[signal]
        return self.arena[:, a:b]

    def _bind(self) -> None:
        d = self.diagram
        self.contexts: dict[str, Context] = {}
        for bname, blk in d.blocks.items():
            fields = {p: ("output", self.view(f"{bname}.{p}")) for p in blk.output_ports}
            fields.update((s, ("state", self.view(f"{bname}.{s}"))) for s in blk.states)
            # an input's view is its driver's output (see _layout), made read-only
            fields.update((p, ("input", self.view(f"{bname}.{p}"))) for p in blk.inputs)
            self.contexts[bname] = block_context(
                fields, name=bname, batch=self.batch, T=self.T, dt=self.T * blk.every, rngs=[])
        for bname, blk in d.blocks.items():
            blk.check_batch(self.batch)
            try:
                blk.init(self.contexts[bname])
            except DiagramError:
                raise
            except Exception as exc:  # a block that cannot run with these widths/params
                raise DiagramError(f"cannot prepare {blk.type_label()}: {exc}", block=bname,
                                   location=blk.location) from exc
            check_init_wrote_nothing(bname, blk, self.view)

    def _implementations(self) -> tuple[dict, dict]:
        """Each block's (outputs, update) kernels (None: its method) from the implementation
        of the engine it runs, and that engine for the blocks that have alternatives."""
        candidates = engines.candidate_engines(self.engine)
        kernels, chosen = {}, {}
        for bname, blk in self.diagram.blocks.items():
            ctx = self.contexts[bname]
            found = None
            for name in candidates:
                make = engines.usable_implementation(blk, name, notice=name == self.engine)
                found = make(blk, ctx) if make is not None else None
                if found is not None:
                    chosen[bname] = name
                    break
            if found is None:
                found = engines.own_parts(blk, "kernels", ctx)
                if engines.offered_engines(blk):
                    chosen[bname] = engines.NUMPY
            kernels[bname] = tuple(found)
        return kernels, chosen

    def _plan(self) -> None:
        d = self.diagram
        period = d.rate_period
        # The loop calls zero-argument callables only: a block's kernels (C-level partials,
        # no Python frame) or a closure that passes the current time to its method.
        self._clock = Clock()
        kernels, chosen = self._implementations()
        made: dict[tuple, tuple[Step, ...]] = {}

        def steps(bname: str, which: str, method, port: str = "") -> tuple[Step, ...]:
            key = (bname, which, port)
            if key not in made:  # built once, shared by all phases: one object per step
                fast = kernels[bname][0 if which == "outputs" else 1] if which != "compute" else None
                writes = port or next(iter(d.blocks[bname].output_ports if which != "update"
                                           else d.blocks[bname].states), "?")
                if fast is None:
                    calls = [at_clock(method, self._clock, self.contexts[bname], f"ctx.{writes}")]
                elif isinstance(fast, engines.AtTime):  # an implementation's step reading t
                    calls = [partial(_call_at, fast.fn, self._clock)]
                else:
                    calls = list(fast)
                timed = fast is None or isinstance(fast, engines.AtTime)
                made[key] = tuple(Step(bname, which, port, i, f, fast is None, timed)
                                  for i, f in enumerate(calls))
            return made[key]

        def unit_steps(u) -> tuple[Step, ...]:
            blk = d.blocks[u.block]
            if u.own_compute:
                return steps(u.block, "compute", blk.output_ports[u.ports[0]].compute, u.ports[0])
            if overrides(blk, "outputs"):
                return steps(u.block, "outputs", blk.outputs)
            return ()  # outputs set once at reset (Constant) or from outside (Inport)

        check_contract(d, kernels)
        phases = []
        for phase in range(period):
            outs, upds = [], []
            for u in d.order:
                if not phase % d.blocks[u.block].every:
                    outs += unit_steps(u)
            for bname, blk in d.blocks.items():
                if blk.discrete_states and not phase % blk.every and overrides(blk, "update"):
                    upds += steps(bname, "update", blk.update)
            phases.append((tuple(outs), tuple(upds)))
        continuous = has_continuous_states(d)
        if continuous:
            phases = self._with_integration(phases, unit_steps)
        init_plan = [(bname, [s for u in units for s in unit_steps(u)])
                     for bname, units in initialization_order(d)]
        self._init_plan = [(bname, [s.call for s in found]) for bname, found in init_plan]
        self._owner = {id(s.call): s.block for key in made for s in made[key]}
        if continuous:
            self._owner[id(phases[0][1][-1].call)] = INTEGRATE
        for bname, _ in self._init_plan:
            self.contexts[bname].inputs_known_at_start = inputs_known_at_start(d, bname)
        self._limits = [(sig, self.view(sig), bound) for sig, bound in d.limits.items()]
        all_steps = [s for found in made.values() for s in found]
        self.plan = ExecutionPlan(
            T=self.T, batch=self.batch, width=self.arena.shape[1],
            recorded_width=self._recorder.source.shape[1], phases=tuple(phases),
            limits=tuple(Limit(sig, *self.offsets[sig], float(bound)) for sig, bound in d.limits.items()),
            blocks=d.blocks, contexts=self.contexts, engines=chosen,
            replayable=not any(s.timed for s in all_steps) and not self._limits
            and all(blk.replayable for blk in d.blocks.values()), continuous=continuous,
            integration=self._integration if continuous else None)
        self._phases = [([s.call for s in outs], [s.call for s in upds]) for outs, upds in phases]
        self._choose_loop()

    def _with_integration(self, phases, unit_steps) -> list:
        """``phases`` with the integration of the continuous states from t_k to t_k+1 as the
        last update of every phase (see :mod:`blocks.core.continuous`)."""
        d = self.diagram
        live_steps = tuple(s for u in live_units(d) for s in unit_steps(u))
        live = [(s.block, s.call) for s in live_steps]
        self._continuous = ContinuousPart(d, self.contexts, self.arena, self.offsets, self._clock,
                                         live, self.solver)
        states = tuple((b, s, *self.offsets[f"{b}.{s}"]) for b, blk in d.blocks.items()
                       for s in blk.continuous_states)
        with_events = [b for b, blk in d.blocks.items() if blk.event_indicator_count
                       or overrides(blk, "next_time_event")
                       or (blk.continuous_states and overrides(blk, "step_completed"))]
        live_columns = tuple(c for u in live_units(d) for p in u.ports
                             for c in range(*self.offsets[f"{u.block}.{p}"]))
        self._integration = Integration(self.solver, states, live_steps, live_columns,
                                        tuple(with_events))
        part, clock, T = self._continuous, self._clock, self.T

        def integrate() -> None:
            k = round(clock.t / T)
            part.advance(k * T, (k + 1) * T)

        step = Step(INTEGRATE, "integrate", "", 0, integrate, False, True)
        return [(outs, upds + (step,)) for outs, upds in phases]

    def _choose_loop(self) -> None:
        """The loop backend: the first engine in use whose loop takes the plan, else core's
        speculative loop for a replayable plan, else none (the checked loop runs it all)."""
        self._backend, loop = None, "python"
        if self.plan.continuous:
            engines.check_integrates(self.engine, self.plan)
        for name in engines.candidate_engines(self.engine, notice=False):
            factory = engines.loop_of(name)
            backend = factory(self.plan, self.arena, self._recorder) if factory else None
            if backend is not None:
                self._backend, loop = backend, getattr(backend, "name", name)
                break
        if self._backend is None:  # core's own: Python, with fewer checks where that is safe
            self._backend = SpeculativeLoop.for_plan(self.plan, self.arena, self._recorder)
        ran = {"engine_requested": self.engine, "tick_loop": loop}
        used = set(self.plan.engines.values())
        if not used or used == {engines.NUMPY}:
            ran["engine"] = engines.NUMPY
        elif len(used) == 1:
            ran["engine"] = used.pop()
        else:
            ran.update(engine="mixed", engines=dict(self.plan.engines))
        self.meta.pop("engines", None)
        self.meta.update(ran)
