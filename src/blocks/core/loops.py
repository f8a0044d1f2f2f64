"""Loop backends: faster ways to run a plan's ticks than the checked loop, with its results.

The Simulator's own loop (``Simulator._ticks``) is the reference: tick by tick, checking
every value for finiteness and limits after the outputs, recording, updating, freezing the rows
that diverge. A backend runs the same ticks another way and hands back to it whatever needs
checking. The protocol::

    backend = factory(plan, arena, recorder)      # None: it cannot run this plan
    stop, resume = backend.run(k0, k1, frozen)

runs ticks k0 … stop − 1 exactly as the checked loop would (same values, same record, the
recorder's count advanced by the ticks recorded), and asks the checked loop to run ticks
stop … resume − 1 before it is called again (stop = resume = k1: all done). ``frozen`` is the
frozen rows and their donor row, ``(rows, donor)`` or None (see
:mod:`blocks.core.divergence`): a backend that runs with frozen rows parks them after every
output pass and every update, as the checked loop does.

:class:`SpeculativeLoop` is core's own; engines register theirs (:mod:`blocks.core.engines`;
the compiled engine's runs chunks of ticks in one C call).
"""
from __future__ import annotations

from functools import partial
from typing import Protocol

import numpy as np

from .continuous import IntegrationError
from .errors import DivergenceError, RunTerminated, SimulationError
from .plan import ExecutionPlan
from .recorder import Recorder
from .rhs import straight_line

__all__ = ["LoopBackend", "SpeculativeLoop", "CheckedLoop"]

#: a replayable plan runs chunks of up to this many ticks with one finiteness check per chunk,
#: keeping at most _SNAPSHOT_VALUES arena values of snapshots; chunks shorter than
#: _SPECULATE_MIN ticks are not worth the chunk's copies
_SPECULATE_TICKS, _SNAPSHOT_VALUES, _SPECULATE_MIN = 256, 1 << 16, 8


class LoopBackend(Protocol):
    def run(self, k0: int, k1: int, frozen) -> tuple[int, int]:
        """Run ticks k0 … stop − 1; return (stop, resume): the checked loop runs stop …
        resume − 1 next."""


class SpeculativeLoop:
    """Chunks of ticks of a replayable plan with one finiteness check per chunk, over arena
    snapshots taken where the checked loop would check. If the check fails or a kernel raises,
    the arena and the record are put back as they were at the chunk's start and the checked
    loop runs the chunk, which computes the same values, stops at the tick it should and names
    block, signal and time."""

    @classmethod
    def for_plan(cls, plan: ExecutionPlan, arena: np.ndarray, recorder: Recorder):
        """The backend, or None where the plan is not replayable or its arena too large for
        chunks worth their copies."""
        chunk = min(_SPECULATE_TICKS, _SNAPSHOT_VALUES // arena.size) if plan.replayable else 0
        return cls(plan, arena, recorder, chunk) if chunk >= _SPECULATE_MIN else None

    def __init__(self, plan: ExecutionPlan, arena: np.ndarray, recorder: Recorder, chunk: int):
        self._phases = [([s.call for s in outs], [s.call for s in upds]) for outs, upds in plan.phases]
        self._arena, self._recorder, self._chunk = arena, recorder, chunk
        self._saved = np.empty_like(arena)
        self._snapshots = np.empty((chunk,) + arena.shape)
        rows, flat = self._snapshots.reshape(chunk, -1), arena.reshape(-1)
        self._snap = [partial(rows[j].__setitem__, Ellipsis, flat) for j in range(chunk)]
        self._chunk_plans: dict[tuple[int, int], list] = {}

    def run(self, k0: int, k1: int, frozen) -> tuple[int, int]:
        if frozen is not None:  # parking rows every tick is the checked loop's job
            return k0, k1
        k = k0
        while k1 - k >= _SPECULATE_MIN:
            m = min(k1 - k, self._chunk)
            if not self._speculate(k, k + m):
                return k, k + m
            k += m
        return k, k1

    def _speculate(self, k0: int, k1: int) -> bool:
        """Ticks k0 … k1 − 1 with one check at the end. True: they are recorded. False: the
        arena and record are as they were at k0."""
        m = k1 - k0
        key = (k0 % len(self._phases), m)
        calls = self._chunk_plans.get(key)
        if calls is None:
            if len(self._chunk_plans) > 8:  # step(n) with many different n
                self._chunk_plans.clear()
            calls = self._chunk_plans[key] = [
                f for j in range(m) for outs, upds in [self._phases[(k0 + j) % len(self._phases)]]
                for f in (*outs, self._snap[j], *upds)]
        np.copyto(self._saved, self._arena)
        try:
            for f in calls:
                f()
        except Exception:
            np.copyto(self._arena, self._saved)
            return False
        except BaseException:  # KeyboardInterrupt: back to k0, clock and record in step
            np.copyto(self._arena, self._saved)
            raise
        snaps = self._snapshots[:m]
        if not np.isfinite(snaps).all():
            np.copyto(self._arena, self._saved)
            return False
        rec = self._recorder
        rec.buffer[rec.n:rec.n + m] = snaps[:, :, :rec.source.shape[1]]
        rec.n += m
        return True


class CheckedLoop:
    """The part of :class:`~blocks.core.simulator.Simulator` that runs ticks: the reference
    loop, which checks every tick (``_ticks``), and the backend's chunks between the ticks it
    hands back (``_loop``)."""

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
            if not k <= stop <= resume <= k1 or resume == k:  # a backend that makes no progress
                raise RuntimeError(f"loop backend {type(backend).__name__} returned ({stop}, "
                                   f"{resume}) for ticks {k} … {k1 - 1}")
            if stop < resume:
                self._ticks(stop, resume)
            k = resume

    def _straight_outputs(self, phase: int):
        """Phase ``phase``'s output calls as one straight-line call (no loop bookkeeping per
        call; :func:`~blocks.core.rhs.straight_line`) and the function naming the call an
        exception came from; made on a phase's first use, once per phase list."""
        made = getattr(self, "_straight", None)
        if made is None or made[0] is not self._phases:
            made = self._straight = (self._phases, [None] * len(self._phases))
        if made[1][phase] is None:
            made[1][phase] = straight_line(self._phases[phase][0], self._clock)
        return made[1][phase]

    def _ticks(self, k0: int, k1: int) -> None:
        """Run ticks k0 … k1 − 1 one by one, checking every tick."""
        T, phases, n_phases, clock = self.T, self._phases, len(self._phases), self._clock
        run_outs, raised_in = self._straight_outputs(0)
        straight = self._straight[1]  # by phase, None until a phase's first use
        nonfinite, limits = self._nonfinite, self._limits
        buf, src, i = self._recorder.rows, self._recorder.row_source, self._recorder.n
        i0 = i
        f = None
        k = k0
        upds = phases[0][1]
        try:
            for k in range(k0, k1):
                clock.t = t = k * T
                if n_phases > 1:
                    upds = phases[k % n_phases][1]
                    made = straight[k % n_phases]
                    run_outs, raised_in = made if made is not None else \
                        self._straight_outputs(k % n_phases)
                try:
                    run_outs()
                except BaseException as exc:
                    f = raised_in(exc)  # the call that raised, as the handlers below read it
                    raise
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
            when = k * T
            self.status = "failed"
            if isinstance(exc, IntegrationError):  # inside the integration: its own place
                owner, when = exc.block or owner, exc.time
                self.message = (f"{'the solver' if exc.block is None else f'block {owner!r}'} "
                                f"failed at t = {when:.9g} s while integrating the continuous "
                                f"states: {exc}")
            else:
                self.message = (f"block '{owner}' failed at t = {when:.6g} s: "
                                f"{type(exc).__name__}: {exc}{self._read_only_hint(owner, exc)}")
            err = SimulationError(self.message)
            err.block, err.time = owner, when
            err.results = self.results()
            raise err from exc
        self._recorder.n = i
        self.k = k1
