"""Compile a diagram into a fixed execution plan and run it at the base sample time.

One tick k, at t = k·T::

    for each output computation, in dependency order:  outputs(t, ctx)   # from x[k], u[k]
    check every output and state is finite (and within its limits)       # else DivergenceError
    record the recorded signals
    for each stateful block due at k:                  update(t, ctx)    # x[k] -> x[k+1]

All outputs and states live side by side in one (batch, n) float64 array, the *arena*; block
inputs are views into the driving block's outputs. So the run loop does no graph work, copies
nothing but the recorded slice, and checks finiteness with one dot product (element-wise for
large batches, see _DOT_CHECK_MAX). A block only
reads its own state, so updating states in place equals a simultaneous update.

The Simulator publishes what it runs as an immutable :class:`~blocks.core.plan.ExecutionPlan`.
A loop backend (:mod:`blocks.core.loops`) may run chunks of its ticks faster and hand back
whatever needs checking: core's speculative loop for replayable diagrams, or an engine's own
(the compiled engine runs chunks of ticks in one C call), bit-identical to this loop. Which
implementation each block runs is chosen per engine (:mod:`blocks.core.engines`).
"""
from __future__ import annotations

import threading
from functools import partial
from typing import Any, Sequence

import numpy as np

from .block import Context, RowGenerators, block_context, stream_key
from . import engines
from .contract import Clock, at_clock, check_contract, check_init_wrote_nothing, overrides
from .diagram import Diagram
from .divergence import RowFreezing
from .loops import SpeculativeLoop
from .plan import ExecutionPlan, Limit, Step
from .errors import DiagramError, DivergenceError, RunStopped, RunTerminated, SimulationError
from .initialization import initialization_order, inputs_known_at_start
from .progress import Progress
from .recorder import Recorder
from .results import Results
from .settings import check_batch, seeds_per_row, steps_for

#: arenas up to this many values are checked for finiteness with one dot product (x·0 is 0 for
#: finite x, NaN otherwise); BLAS runs larger dots on several threads, which stalls on a busy
#: machine (2-25 ms for 325,000 values on two shared cores, 0.3 ms on one), so larger arenas
#: are checked element-wise
_DOT_CHECK_MAX = 10_000

#: a run given a ``stop`` event looks at it every this many row-ticks (at least every tick, at
#: most every 256): 15-40 ms of the compiled robot at any batch, the tick runner's own call
#: length, so a stopped thread ends soon after and the checks cost nothing next to the calls
_STOP_ROW_TICKS = 8192


def _call_at(fn, clock: Clock) -> None:
    fn(clock.t)


def _nonfinite_flag(values: np.ndarray) -> float:
    """0.0 if every value is finite, else 1.0 (what the dot check returns, but thread-free)."""
    return 0.0 if np.isfinite(values).all() else 1.0


class Simulator(RowFreezing):
    """Runs a :class:`Diagram` for ``batch`` configurations at once.

    >>> sim = Simulator(diagram, seed=1)          # doctest: +SKIP
    >>> res = sim.run(duration=2.0)               # doctest: +SKIP
    >>> sim.step(); sim.signal("plant.y")         # doctest: +SKIP

    ``seed`` is an int (every batch row uses it) or one int per batch row; each block draws
    from its own generator per row, seeded by (row seed, ``stream_key(block name)``), so
    results do not depend on the order of blocks and a batched row draws what an unbatched
    run with that row's seed draws. Its numbers agree to round-off, not always bit for bit:
    numpy's batched matrix kernels sum in another order than the batch-1 ones, and a chaotic
    run amplifies that.

    ``engine`` picks the implementation of blocks that have more than one
    (:mod:`blocks.core.engines`): ``"auto"`` (default: an available engine's implementation
    where a block has one, numpy elsewhere), ``"numpy"`` (every block's reference code, the
    same numbers on every machine) or a registered engine's name (``"compiled"``). Results'
    metadata say what ran: ``engine`` ("numpy", the engine, or "mixed" with ``engines`` per
    block that has alternatives), ``engine_requested`` and ``tick_loop`` (the loop backend:
    "python", "speculative" or the engine's, e.g. "native").
    """

    def __init__(self, diagram: Diagram, *, batch: int | None = None,
                 seed: int | Sequence[int] | None = None, meta: dict[str, Any] | None = None,
                 engine: str = engines.AUTO):
        """``batch`` and ``seed`` default to the diagram's (``diagram.batch``, ``diagram.seed``;
        a list of seeds alone sets the batch to its length). ``meta`` is added to the
        metadata of every Results, after the diagram's own (:meth:`Diagram.metadata`)."""
        self.engine = engines.check_engine(engine)
        if batch is None:
            batch = len(seed) if seed is not None and np.ndim(seed) == 1 else diagram.batch
        self.diagram = diagram
        self.batch = check_batch(batch)
        if seed is None:
            seed = diagram.seed
            if np.ndim(seed) == 1 and len(seed) != self.batch:
                raise DiagramError(f"the diagram gives {len(seed)} seeds (one per batch row) but "
                                   f"the batch is {self.batch}; give seed= as well")
        self.T = diagram.T
        self.meta = {**diagram.metadata(), **dict(meta or {}), "engine": engine}
        self.seeds = seeds_per_row(seed, self.batch)
        self._layout()
        self._bind()
        self._plan()
        self.reset()

    # ------------------------------------------------------------------ compile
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
                make = engines.implementation_for(blk, name)
                found = make(blk, ctx) if make is not None else None
                if found is not None:
                    chosen[bname] = name
                    break
            if found is None:
                found = blk.kernels(ctx)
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
                timed = fast is None or isinstance(fast, engines.AtTime)
                if fast is None:
                    calls = [at_clock(method, self._clock, self.contexts[bname], f"ctx.{writes}")]
                elif timed:  # an implementation's step that reads the time, as a method does
                    calls = [partial(_call_at, fast.fn, self._clock)]
                else:
                    calls = list(fast)
                made[key] = tuple(Step(bname, which, port, i, f, timed)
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
                if blk.states and not phase % blk.every and overrides(blk, "update"):
                    upds += steps(bname, "update", blk.update)
            phases.append((tuple(outs), tuple(upds)))
        init_plan = [(bname, [s for u in units for s in unit_steps(u)])
                     for bname, units in initialization_order(d)]
        self._init_plan = [(bname, [s.call for s in found]) for bname, found in init_plan]
        self._owner = {id(s.call): s.block for key in made for s in made[key]}
        for bname, _ in self._init_plan:
            self.contexts[bname].inputs_known_at_start = inputs_known_at_start(d, bname)
        self._limits = [(sig, self.view(sig), bound) for sig, bound in d.limits.items()]
        all_steps = [s for found in made.values() for s in found]
        self.plan = ExecutionPlan(
            T=self.T, batch=self.batch, width=self.arena.shape[1],
            recorded_width=self._recorder.source.shape[1], phases=tuple(phases),
            limits=tuple(Limit(sig, *self.offsets[sig], float(bound)) for sig, bound in d.limits.items()),
            blocks=d.blocks, contexts=self.contexts, engines=chosen,
            replayable=not any(s.method for s in all_steps) and not self._limits
            and all(blk.replayable for blk in d.blocks.values()))
        self._phases = [([s.call for s in outs], [s.call for s in upds]) for outs, upds in phases]
        self._choose_loop()

    def _choose_loop(self) -> None:
        """The loop backend: the first engine in use whose loop takes the plan, else core's
        speculative loop for a replayable plan, else none (the checked loop runs it all)."""
        self._backend, loop = None, "python"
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

    # ------------------------------------------------------------------ control
    def reset(self, seed: int | Sequence[int] | None = None) -> None:
        """Back to k = 0 with the initial state x[0]; same seed -> bit-identical rerun.

        ``seed``: an int, or one per batch row (default: the seeds in use). Then, in
        :func:`initialization_order`, every block's ``initialize`` runs after the outputs
        upstream of its initial-condition inputs are computed at t = 0."""
        if seed is not None:
            self.seeds = seeds_per_row(seed, self.batch)
        self.k = 0
        self.arena[...] = 0.0
        self._recorder.n = 0
        self.status, self.message = "running", ""
        self.meta.pop("diverged_at", None)
        self.meta.pop("terminated_at", None)
        self._clear_divergence()
        for bname, blk in self.diagram.blocks.items():
            ctx = self.contexts[bname]
            ctx.rngs = RowGenerators(self.seeds, stream_key(bname))
            try:
                blk.reset(ctx)
            except DiagramError:
                raise
            except Exception as exc:  # e.g. an 'initial' of the wrong length for the port width
                raise DiagramError(f"cannot set the initial state of {blk.type_label()}: {exc}",
                                   block=bname, location=blk.location) from exc
        self._clock.t = 0.0
        for bname, upstream in self._init_plan:
            # upstream outputs are computed for their values only: undo their random draws
            owners = {self._owner[id(f)] for f in upstream}
            saved = [(self.contexts[b].rngs, self.contexts[b].rngs.snapshot()) for b in owners]
            for f in upstream:
                self._preparing(self._owner[id(f)], "compute the outputs at t = 0 of", f)
            for rngs, snapshot in saved:
                rngs.restore(snapshot)
            self._preparing(bname, "set the initial state of", self.diagram.blocks[bname].initialize,
                            self.contexts[bname])

    def _preparing(self, bname: str, what: str, fn, *args) -> None:
        """Run one block function while setting up x[0]; failures name the block (DiagramError:
        no tick has run, so this is about the block's parameters or wiring)."""
        blk = self.diagram.blocks[bname]
        try:
            with np.errstate(all="ignore"):
                fn(*args)
        except DiagramError:
            raise
        except Exception as exc:
            raise DiagramError(f"cannot {what} {blk.type_label()}: {type(exc).__name__}: {exc}"
                               f"{self._read_only_hint(bname, exc)}",
                               block=bname, location=blk.location) from exc

    def _read_only_hint(self, bname: str, exc: Exception) -> str:
        """What numpy's "output array is read-only" means here: the block wrote into one of its
        inputs, which are views of the signals that drive them (see block_context)."""
        inputs = list(self.diagram.blocks[bname].inputs) if bname in self.diagram.blocks else []
        if not (isinstance(exc, ValueError) and "read-only" in str(exc) and inputs):
            return ""
        return (f" (its inputs {', '.join(inputs)} are read-only: they are the signals of the "
                f"blocks that drive them; compute into an output or into scratch of its own)")

    @property
    def t(self) -> float:
        """Time of the next tick, s."""
        return self.k * self.T

    def signal(self, name: str) -> np.ndarray:
        """A copy of an output, input (its driver's output) or state, shape (batch, width).
        After ``step()``/``run()`` outputs hold the last tick's values (k − 1) and states the
        next tick's (x[k]). A row that diverged at tick j shows its values at tick j (outputs
        y[j], states x[j]); a row a block ended at tick j, its recorded signals at tick j (as
        its Results) and the others as tick j left them (outputs y[j], states x[j + 1])."""
        if name not in self.offsets:
            raise KeyError(f"no signal '{name}'; known: {', '.join(self.offsets)}")
        out = self.view(name).copy()
        a, b = self.offsets[name]
        for row, held in self._held.items():
            out[row] = held[a:b]
        return out

    def set_input(self, name: str, value) -> None:
        """Set the value an external input block (``Inport``) emits from the next tick on."""
        bname = name.split(".")[0]
        blk = self.diagram.blocks.get(bname)
        if blk is None or not blk.external_input:
            raise KeyError(f"'{name}' is not an external input (Inport) of this diagram")
        port = next(iter(blk.output_ports))
        self.view(f"{bname}.{port}")[...] = value

    def step(self, steps: int = 1) -> None:
        """Advance ``steps`` ticks, recording as ``run`` does (SimulationError once a block
        has ended the run, until :meth:`reset`)."""
        self._advance(int(steps), None)

    def run(self, duration: float | None = None, *, steps: int | None = None,
            progress: bool | None = None, label: str | None = None,
            stop: threading.Event | None = None) -> Results:
        """Run ``duration`` seconds (default: the diagram's ``duration``) or ``steps`` ticks
        from the current tick; return everything recorded since the last reset.

        A duration must be a whole number of samples (:func:`~blocks.core.settings.steps_for`,
        the rule the CLI uses). From tick k the run computes ticks k … k + n − 1: the end
        time (k + n)·T is *not* included; it is the next tick, whose state ``signal`` shows.
        Raises DivergenceError/SimulationError with the partial results attached. A block
        that ends the run (:class:`~blocks.core.errors.RunTerminated`) ends it normally: the
        results up to that tick, status ``terminated``; ``step`` or ``run`` after that raise
        SimulationError (the run has no more ticks) until :meth:`reset`.

        ``stop`` (a :class:`threading.Event`, for runs on other threads) ends the run once it
        is set, within :data:`_STOP_ROW_TICKS` row-ticks, with :class:`RunStopped`; the
        numbers of a run that is not stopped are the same with or without it."""
        if duration is not None and steps is not None:
            raise ValueError("give duration (s) or steps, not both")
        if steps is None:
            if duration is None:
                duration = self.diagram.duration
                if duration is None:
                    raise DiagramError(f"diagram '{self.diagram.name}' sets no duration; give "
                                       f"run(duration=seconds) or run(steps=n)")
            n = steps_for(duration, self.T)
        else:
            if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
                raise ValueError(f"steps must be a non-negative integer, got {steps!r}")
            n = int(steps)
        bar = Progress(n, label or self.diagram.name, enabled=progress)
        self._advance(n, bar, stop)
        bar.close()
        if self.status != "terminated":
            self.status = "complete"
        return self.results()

    def _advance(self, n: int, bar: Progress | None, stop: threading.Event | None = None) -> None:
        if self.status == "terminated":  # what the block ended has no next tick to compute
            raise SimulationError(f"the run of '{self.diagram.name}' ended at t = "
                                  f"{self.meta['terminated_at']:.6g} s ({self.message}); reset() "
                                  f"to run it again")
        try:
            self._advance_ticks(n, bar, stop)
        except RunTerminated as exc:
            self.status, self.message = "terminated", str(exc)
            self.meta["terminated_at"] = exc.time

    def _advance_ticks(self, n: int, bar: Progress | None, stop: threading.Event | None) -> None:
        rec = self._recorder
        try:
            rec.reserve(n)
        except (MemoryError, ValueError, OverflowError):
            need = n * rec.source.size * 8 / 2**30
            raise DiagramError(f"recording {n} steps of {rec.source.size} values needs "
                               f"{need:.3g} GiB; run fewer steps or record fewer signals") from None
        chunk = 256 if bar is not None and bar.enabled else max(n, 1)
        if stop is not None:
            chunk = min(chunk, 256, max(1, _STOP_ROW_TICKS // self.batch))
        done = 0
        # overflow and invalid operations are caught by the finiteness check, which names the
        # signal; numpy's own warnings would only add noise without the place
        with np.errstate(all="ignore"):
            while done < n:
                if stop is not None and stop.is_set():
                    self.status, self.message = "interrupted", "stopped"
                    raise RunStopped(f"run of '{self.diagram.name}' stopped at t = {self.t:.6g} s")
                m = min(chunk, n - done)
                self._loop(self.k, self.k + m)
                done += m
                if bar is not None:
                    bar.update(done)
            # the last tick's update is only checked by the next tick: check x[k] now
            if n and self._nonfinite() != 0.0:
                self._diverged(self.k, self.k * self.T)

    def _loop(self, k0: int, k1: int) -> None:
        """Ticks k0 … k1 − 1: by the loop backend where there is one, the checked loop for
        what it hands back (see :mod:`blocks.core.loops`)."""
        backend, rec = self._backend, self._recorder
        k = k0
        while k < k1:
            if backend is None:
                self._ticks(k, k1)
                return
            n0 = rec.n
            try:
                stop, resume = backend.run(k, k1, self._parked)
            finally:  # even if interrupted: the clock follows what was recorded
                self.k = k + (rec.n - n0)
            if stop < resume:
                self._ticks(stop, resume)
            k = resume

    def _ticks(self, k0: int, k1: int) -> None:
        """Run ticks k0 … k1 − 1 one by one, checking every tick."""
        T, phases, n_phases, clock = self.T, self._phases, len(self._phases), self._clock
        nonfinite, limits = self._nonfinite, self._limits
        buf, src, i = self._recorder.rows, self._recorder.row_source, self._recorder.n
        i0 = i
        f = None
        k = k0
        outs, upds = phases[0]
        try:
            for k in range(k0, k1):
                clock.t = t = k * T
                if n_phases > 1:
                    outs, upds = phases[k % n_phases]
                for f in outs:
                    f()
                f = None
                if self._parked is not None:
                    self._park()
                if nonfinite() != 0.0 or (limits and self._beyond_limits()):
                    found = self._find_diverged(k, t, check_limits=True)
                    buf[i] = src
                    self._recorder.n = i + 1
                    self._freeze(found)
                else:
                    buf[i] = src
                i += 1
                try:
                    for f in upds:
                        f()
                except RunTerminated as exc:
                    self._end_rows(exc, k, i - 1, upds, f)
                f = None
                if self._parked is not None:
                    self._park()
        except DivergenceError as exc:
            if exc.results is None:  # raised by a block's own method (an FMU's Discard)
                self._recorder.n = i
                self.k = k0 + (i - i0)
                self.status, self.message = "diverged", str(exc)
                self.meta["diverged_at"] = exc.time
                exc.results = self.results()
                raise
            self.k = k + 1
            raise
        except (KeyboardInterrupt, RunTerminated):
            # keep the clock and the record in step: k = ticks recorded so far
            self._recorder.n = i
            self.k = k0 + (i - i0)
            raise
        except Exception as exc:
            self._recorder.n = i
            self.k = k0 + (i - i0)
            # every callable in the plan is its own object, made for one block
            owner = self._owner.get(id(f), "?") if f is not None else "?"
            self.status = "failed"
            self.message = (f"block '{owner}' failed at t = {k * T:.6g} s: {type(exc).__name__}: "
                            f"{exc}{self._read_only_hint(owner, exc)}")
            err = SimulationError(self.message)
            err.block, err.time = owner, k * T
            err.results = self.results()
            raise err from exc
        self._recorder.n = i
        self.k = k1

    # ------------------------------------------------------------------ results
    def results(self) -> Results:
        """Everything recorded since the last reset, as a :class:`Results` (copies)."""
        n = self._recorder.n
        data = self._recorder.buffer[:n]
        signals = {}
        for sig in self.diagram.recorded:
            a, b = self.offsets[sig]  # recorded columns are the arena's first
            signals[sig] = data[:, :, a:b].copy()
            for d in self.divergences + self.terminations:
                # frozen: held at the values of the diverging tick (the arena only parks it)
                signals[sig][d["tick"] + 1:, d["row"]] = self._held[d["row"]][a:b]
        meta = dict(self.meta)
        if self.divergences:
            meta["diverged_rows"] = [dict(d) for d in self.divergences]
        if self.terminations:
            meta["terminated_rows"] = [dict(d) for d in self.terminations]
        meta.update(T=self.T, batch=self.batch, seeds=list(self.seeds), steps=n, duration=n * self.T,
                    diagram_name=self.diagram.name, status=self.status, message=self.message)
        return Results(np.arange(n) * self.T, signals, meta)


def simulate(diagram: Diagram, duration: float | None = None, *, steps: int | None = None,
             batch: int | None = None, seed: int | Sequence[int] | None = None,
             progress: bool | None = None, engine: str = engines.AUTO) -> Results:
    """One-call run: ``simulate(diagram)`` runs the diagram's duration, batch and seed (as
    ``blocks run`` does); each may be given to override it; ``engine`` as for
    :class:`Simulator`. Returns :class:`Results`."""
    return Simulator(diagram, batch=batch, seed=seed, engine=engine).run(duration, steps=steps,
                                                                       progress=progress)
