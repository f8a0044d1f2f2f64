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
from typing import Any, Sequence

import numpy as np

from . import engines
from .block import RowGenerators, stream_key
from .diagram import Diagram
from .divergence import RowFreezing
from .loops import CheckedLoop
from .planning import Planning
from .errors import DiagramError, RunStopped, RunTerminated, SimulationError
from .progress import Progress
from .results import Results
from .settings import check_batch, seeds_per_row, steps_for
from .solver import check_solver

#: a run given a ``stop`` event looks at it every this many row-ticks (at least every tick, at
#: most every 256): 15-40 ms of the compiled robot at any batch, the tick runner's own call
#: length, so a stopped thread ends soon after and the checks cost nothing next to the calls
_STOP_ROW_TICKS = 8192


class Simulator(Planning, CheckedLoop, RowFreezing):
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
    "python", core's own loops, or the engine's, e.g. "native").
    """

    def __init__(self, diagram: Diagram, *, batch: int | None = None,
                 seed: int | Sequence[int] | None = None, meta: dict[str, Any] | None = None,
                 engine: str = engines.AUTO, solver=None):
        """``batch`` and ``seed`` default to the diagram's (``diagram.batch``, ``diagram.seed``;
        a list of seeds alone sets the batch to its length). ``meta`` is added to the
        metadata of every Results, after the diagram's own (:meth:`Diagram.metadata`).
        ``solver`` (a :class:`~blocks.core.solver.Solver`, a method name or a mapping of its
        settings) integrates the continuous states; default: the diagram's."""
        self.engine = engines.check_engine(engine)
        self.solver = diagram.solver if solver is None else check_solver(solver)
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
        if any(blk.continuous_states for blk in diagram.blocks.values()):
            self.meta["solver"] = self.solver.as_dict()
        self.seeds = seeds_per_row(seed, self.batch)
        self._layout()
        self._bind()
        self._plan()
        self.reset()

    # ------------------------------------------------------------------ compile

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
             progress: bool | None = None, engine: str = engines.AUTO, solver=None) -> Results:
    """One-call run: ``simulate(diagram)`` runs the diagram's duration, batch and seed (as
    ``blocks run`` does); each may be given to override it; ``engine`` and ``solver`` as for
    :class:`Simulator`. Returns :class:`Results`."""
    return Simulator(diagram, batch=batch, seed=seed, engine=engine,
                     solver=solver).run(duration, steps=steps, progress=progress)
