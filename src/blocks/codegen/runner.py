"""The native tick runner of the compiled engine: whole chunks of ticks in one C call.

On the compiled engine the robot blocks' kernels are C functions, so a tick of the Python loop
(:meth:`blocks.core.simulator.Simulator._ticks`) spends most of its time crossing from Python
into C, a dozen times per tick. When *every* callable of a run's plan has a native form (a C
function and its job, :class:`NativeKernel`), :func:`tick_runner` plans the run for
``runner_ticks`` below, which performs exactly the tick of ``_ticks`` for a chunk of ticks:

    for each tick k:  the output kernels of k's phase, in order;  park the frozen rows;
                      if a value of the arena is non-finite or a limited signal is beyond its
                      bound: stop before recording tick k;
                      record the recorded columns;  the update kernels;  park again.

The Python loop then runs the tick that stopped it (outputs are pure, so running them again
gives the same values), which finds, records and freezes the diverged rows or raises exactly as
it does without the runner, and the runner goes on from the next tick with the new frozen rows.
The check after the last tick's update stays where it is, in ``Simulator._advance``. Results are
bit-identical to the Python loop's: the same C functions run in the same order on the same
arena, and the library blocks' kernels (:mod:`blocks.codegen.native_kernels`) do the same IEEE
operations in the same order as numpy.

A native kernel comes from one of two places: a callable made by :func:`job_call` (how
:mod:`blocks.jung_hsia.compiled.engine` binds the robot and NN kernels) carries its own; other blocks give
them from :meth:`Block.native_kernels <blocks.core.block.Block.native_kernels>`, built with the
functions of :mod:`blocks.codegen.native_kernels`. A plan with any other callable keeps the
Python loop.
"""
from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.block import Block
from .build import BuildError, fallback_notice, host_library
from .csource import c_file

__all__ = ["NativeKernel", "UnfitView", "c_library", "job_call", "runner_library", "tick_runner",
           "TickRunner"]

#: row-ticks per C call at most (a chunk is at most 1024 ticks): Python sees Ctrl-C only
#: between calls, and a row-tick of the compiled robot costs some 5 µs, so a call stays at
#: tens of ms at any batch (scheme_b: 11 ms at batch 1, 40 ms at batch 250, where a fixed 1024
#: ticks took 1.7 s); a Python call per chunk costs nothing next to it
_CHUNK_ROW_TICKS = 8192
_MAX_CHUNK = 1024

#: the runner's C (``blocks_runner.c``, next to this module)
_RUNNER_C = c_file("blocks_runner.c")

_c_long, _c_void_p = ctypes.c_long, ctypes.c_void_p
_LONG = np.int64 if ctypes.sizeof(_c_long) == 8 else np.int32

#: kinds of native kernel: f(job), f(job, extra), f(job, tick)
JOB, JOB_LONG, JOB_TICK = 0, 1, 2


class UnfitView(ValueError):
    """An arena view the runner's C cannot take (not a float64 row view): the run keeps the
    Python loop."""


class _Kernel(ctypes.Structure):
    _fields_ = [("fn", _c_void_p), ("job", _c_void_p), ("kind", _c_long), ("extra", _c_long)]


class _Runner(ctypes.Structure):
    _fields_ = [("arena", _c_void_p), ("rows", _c_long), ("width", _c_long), ("n_rec", _c_long),
                ("n_phases", _c_long), ("kernels", _c_void_p), ("bounds", _c_void_p),
                ("n_limits", _c_long), ("limit_cols", _c_void_p), ("limit_bounds", _c_void_p),
                ("n_parked", _c_long), ("parked", _c_void_p), ("donor", _c_long),
                ("done", _c_long)]


@dataclass(eq=False)
class NativeKernel:
    """A C function the tick runner calls: ``f(job)``, ``f(job, extra)`` (kind
    :data:`JOB_LONG`) or ``f(job, tick)`` (kind :data:`JOB_TICK`: a kernel that reads the time
    gets the tick k, t = k·T). ``address`` and ``job`` are addresses; ``keep`` holds whatever
    they point into, for as long as the kernel lives."""

    address: int
    job: int
    kind: int = JOB
    extra: int = 0
    keep: Any = field(default=None, repr=False)


def c_library(name: str, source: str, structs=(), declare=None) -> ctypes.CDLL:
    """The library compiled from one C file ``name``.c, through the one loader
    (:func:`blocks.codegen.build.host_library`), ``structs`` (``((c_struct, ctypes_class),
    ...)``) the structs Python fills, checked against the C at load, and ``declare(lib)``
    setting its entry points' types; raises :class:`BuildError` when it cannot be had."""
    return host_library(name, {f"{name}.c": source}, [f"{name}.c"],
                        mirrors=((f"{name}.c", tuple(structs)),) if structs else (),
                        declare=declare)


def _declare(lib: ctypes.CDLL) -> None:
    fn = lib.runner_ticks
    fn.argtypes, fn.restype = [ctypes.POINTER(_Runner), _c_long, _c_long, _c_void_p], _c_long


def runner_library() -> ctypes.CDLL:
    """The runner's compiled library; raises :class:`BuildError` when it cannot be had."""
    return c_library("blocks_runner", _RUNNER_C, (("RunnerKernel", _Kernel), ("Runner", _Runner)),
                     _declare)


def job_call(fn, job: ctypes.Structure, *extra: int) -> functools.partial:
    """``fn(ctypes.byref(job), *extra)`` as a callable for the Python loop, carrying its
    native form for the tick runner as its ``native_kernel`` attribute (a
    :class:`NativeKernel` that keeps ``job`` alive). ``fn`` is a ctypes function of a job
    pointer and at most one C long, returning nothing. A ``functools.partial``, so that a call
    from the Python loop costs no Python frame of its own; partial objects take attributes,
    as functions do."""
    if (fn.restype is not None or fn.argtypes is None or len(fn.argtypes) != 1 + len(extra)
            or any(t is not _c_long for t in fn.argtypes[1:]) or len(extra) > 1):
        raise TypeError(f"{fn.__name__}: a kernel takes a job pointer and at most one C long "
                        f"and returns nothing; declared {fn.argtypes} -> {fn.restype}")
    call = functools.partial(fn, ctypes.byref(job), *extra)
    call.native_kernel = NativeKernel(ctypes.cast(fn, _c_void_p).value, ctypes.addressof(job),
                                      JOB_LONG if extra else JOB, int(extra[0]) if extra else 0,
                                      keep=job)
    return call


class TickRunner:
    """A run's plan for ``runner_ticks``: its native kernels by phase, the limits, the arena
    and the recorder, and the frozen rows as of the last call."""

    def __init__(self, sim, phases: list[tuple[list, list]]):
        self.sim = sim
        self._lib = runner_library()
        arena = sim.arena
        if not arena.flags.c_contiguous or arena.dtype != np.float64:
            raise UnfitView("the arena must be a C-contiguous float64 array")
        kernels, bounds = [], []
        for outs, upds in phases:
            bounds += [len(kernels), len(kernels) + len(outs), len(kernels) + len(outs) + len(upds)]
            kernels += outs + upds
        self._natives = kernels
        self._kernels = (_Kernel * max(1, len(kernels)))(
            *(_Kernel(k.address, k.job, k.kind, k.extra) for k in kernels))
        self._bounds = np.array(bounds, dtype=_LONG)
        cols = [sim.offsets[sig] for sig, _, _ in sim._limits]
        self._limit_cols = np.array([c for pair in cols for c in pair] or [0], dtype=_LONG)
        self._limit_bounds = np.array([float(b) for _, _, b in sim._limits] or [0.0])
        self._job = _Runner(arena=arena.ctypes.data, rows=arena.shape[0], width=arena.shape[1],
                            n_rec=sim._recorder.source.shape[1], n_phases=len(phases),
                            kernels=ctypes.addressof(self._kernels),
                            bounds=self._bounds.ctypes.data, n_limits=len(cols),
                            limit_cols=self._limit_cols.ctypes.data,
                            limit_bounds=self._limit_bounds.ctypes.data)
        self._ref = ctypes.byref(self._job)
        self.chunk = max(1, min(_MAX_CHUNK, _CHUNK_ROW_TICKS // arena.shape[0]))
        self._parked_for = None
        self._parked_rows = None

    def _sync_parked(self) -> None:
        parked = self.sim._parked
        if parked is self._parked_for:
            return
        self._parked_for = parked
        if parked is None:
            self._job.n_parked, self._job.parked, self._parked_rows = 0, None, None
            return
        rows, donor = parked
        self._parked_rows = np.ascontiguousarray(rows, dtype=_LONG)
        self._job.parked = self._parked_rows.ctypes.data
        self._job.n_parked, self._job.donor = len(self._parked_rows), int(donor)

    def run(self, k0: int, k1: int) -> None:
        """Ticks k0 … k1 − 1, as ``Simulator._ticks`` runs them; a tick whose outputs trip
        the finiteness or limit check runs in ``_ticks`` (which records, freezes or raises)."""
        sim, rec = self.sim, self.sim._recorder
        row_bytes = rec.source.size * 8
        k = k0
        while k < k1:
            self._sync_parked()
            m = min(k1 - k, self.chunk)
            self._job.done = 0
            try:
                self._lib.runner_ticks(self._ref, k, k + m, rec.buffer.ctypes.data + rec.n * row_bytes)
            finally:  # even if interrupted on the way back: clock and record in step
                done = self._job.done
                self._job.done = 0
                rec.n += done
                sim.k = k = k + done
            if done < m:
                sim._ticks(k, k + 1)
                k = sim.k


def _natives_of(sim) -> list[tuple[list, list]] | None:
    """The run's phases with every callable replaced by its native kernels, or None if one
    has none."""
    offered = {b for b, blk in sim.diagram.blocks.items()
               if type(blk).native_kernels is not Block.native_kernels}
    owner_of: dict[int, tuple] = {}
    for key, found in sim._calls.items():
        for i, f in enumerate(found):
            owner_of[id(f)] = (key, i)
    given: dict[str, tuple] = {}

    def native(f) -> list | None:
        found = getattr(f, "native_kernel", None)
        if isinstance(found, NativeKernel):
            return [found]
        (bname, which, _port), i = owner_of[id(f)]
        if which == "compute" or bname not in offered:
            return None
        if bname not in given:
            given[bname] = sim.diagram.blocks[bname].native_kernels(sim.contexts[bname])
        natives = given[bname][0 if which == "outputs" else 1]
        if natives is None:
            return None
        if (bname, which, "") in sim._timed:  # called through its method: natives replace it
            return list(natives)
        python = sim._calls[(bname, which, "")]
        return [natives[i]] if len(natives) == len(python) else None

    phases = []
    for outs, upds in sim._phases:
        lists = []
        for calls in (outs, upds):
            mapped = []
            for f in calls:
                found = native(f)
                if found is None:
                    return None
                mapped += found
            lists.append(mapped)
        phases.append(tuple(lists))
    return phases


def tick_runner(sim) -> TickRunner | None:
    """The native runner for a Simulator on the compiled engine, or None when a callable of
    its plan has no native form or gives a view the C cannot take (:class:`UnfitView`; the run
    keeps the Python loop), or the runner's C cannot be built (then with a one-line notice).
    Any other error of a block's native kernels is a bug and propagates. Without the compiled
    engine's own library the run is on numpy, and only the engine's notice is printed."""
    from ..jung_hsia.compiled import engine
    try:
        engine.compiled_library()
    except BuildError as exc:
        engine.notice(exc)
        return None
    try:
        phases = _natives_of(sim)
        return None if phases is None else TickRunner(sim, phases)
    except BuildError as exc:
        fallback_notice("compiled tick runner", "running the compiled kernels from the Python loop",
                        exc)
    except UnfitView:
        pass
    return None
