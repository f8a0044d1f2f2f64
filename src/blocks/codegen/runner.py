"""The native tick runner of the compiled engine: whole chunks of ticks in one C call.

On the compiled engine the robot blocks' kernels are C functions, so a tick of the Python loop
spends most of its time crossing from Python into C, a dozen times per tick. When *every* step
of a run's plan (:class:`~blocks.core.plan.ExecutionPlan`) has a native form (a C function and
its job, :class:`NativeKernel`), :func:`native_loop` gives the Simulator a loop backend
(:mod:`blocks.core.loops`) that runs ``runner_ticks`` below, which performs exactly the
Simulator's checked tick for a chunk of ticks:

    for each tick k:  the output kernels of k's phase, in order;  park the frozen rows;
                      if a value of the arena is non-finite or a limited signal is beyond its
                      bound: stop before recording tick k;
                      record the recorded columns;  the update kernels;  park again.

The checked loop then runs the tick that stopped it (outputs are pure, so running them again
gives the same values), which finds, records and freezes the diverged rows or raises exactly as
it does without the runner, and the runner goes on from the next tick with the new frozen rows.
Results are bit-identical to the Python loop's: the same C functions run in the same order on
the same arena, and the operations blocks describe their ticks with (:mod:`blocks.core.ops`,
in C in :mod:`blocks.codegen.native_kernels`) do the same IEEE operations in the same order as
numpy.

A native kernel comes from one of two places: a step whose callable was made by
:func:`job_call` (how compiled implementations bind their C) carries its own; other blocks
describe their steps with :meth:`Block.tick_ops <blocks.core.block.Block.tick_ops>`. A plan
with any other step keeps the Python loop. The runner reads the plan, the arena and the
recorder, nothing else of the Simulator.

A hybrid plan's integration step has a native form where its solver is fixed-step rk4
(:mod:`blocks.codegen.hybrid`: one more kernel of the tick, and C for the blocks evaluated
inside it); such a run agrees with the Python loop to round-off rather than bit for bit.
"""
from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.engines import own_parts
from .build import BuildError, fallback_notice, host_library
from .csource import c_file

__all__ = ["NativeKernel", "UnfitView", "c_library", "job_call", "runner_library", "native_loop",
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
    they point into, for as long as the kernel lives.

    The C exporter (:mod:`blocks.codegen.export_c`) turns a kernel into C through this
    contract: ``function`` is the C name of the function at ``address``, in a library loaded
    by :func:`blocks.codegen.build.host_library` (which knows its sources and the C names of
    the ctypes structs it mirrors); the job is the ctypes struct at ``job``, found in
    ``keep``; each pointer the job (and what it points to) holds must point into the arena or
    into a numpy array or ctypes object reachable from ``keep`` (through tuples, lists, dicts
    and a ctypes object's attributes). A numpy array the C only reads may be made read-only
    (``flags.writeable = False``): the program then holds it as constant data rather than
    as part of its state."""

    address: int
    job: int
    kind: int = JOB
    extra: int = 0
    keep: Any = field(default=None, repr=False)
    function: str = ""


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
                                      keep=job, function=fn.__name__)
    return call


class TickRunner:
    """A loop backend for ``runner_ticks``: a plan's native kernels by phase, its limits, the
    arena and the recorder, and the frozen rows as of the last call."""

    name = "native"  # the results' tick_loop

    def __init__(self, plan, arena: np.ndarray, recorder, phases: list[tuple[list, list]]):
        self._lib = runner_library()
        if not arena.flags.c_contiguous or arena.dtype != np.float64:
            raise UnfitView("the arena must be a C-contiguous float64 array")
        self._recorder = recorder
        kernels, bounds = [], []
        for outs, upds in phases:
            bounds += [len(kernels), len(kernels) + len(outs), len(kernels) + len(outs) + len(upds)]
            kernels += outs + upds
        self._natives = kernels
        self._kernels = (_Kernel * max(1, len(kernels)))(
            *(_Kernel(k.address, k.job, k.kind, k.extra) for k in kernels))
        self._bounds = np.array(bounds, dtype=_LONG)
        self._limit_cols = np.array([c for lim in plan.limits for c in (lim.start, lim.stop)] or [0],
                                    dtype=_LONG)
        self._limit_bounds = np.array([lim.bound for lim in plan.limits] or [0.0])
        self._job = _Runner(arena=arena.ctypes.data, rows=arena.shape[0], width=arena.shape[1],
                            n_rec=plan.recorded_width, n_phases=len(phases),
                            kernels=ctypes.addressof(self._kernels),
                            bounds=self._bounds.ctypes.data, n_limits=len(plan.limits),
                            limit_cols=self._limit_cols.ctypes.data,
                            limit_bounds=self._limit_bounds.ctypes.data)
        self._ref = ctypes.byref(self._job)
        self._arena = arena  # what the job points into
        self.chunk = max(1, min(_MAX_CHUNK, _CHUNK_ROW_TICKS // arena.shape[0]))
        self._parked_for = None
        self._parked_rows = None

    def _sync_parked(self, parked) -> None:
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

    def run(self, k0: int, k1: int, frozen) -> tuple[int, int]:
        """Ticks k0 … k1 − 1 as the checked loop runs them, until one whose outputs trip the
        finiteness or limit check: (that tick, the next), for the checked loop to run it."""
        rec = self._recorder
        row_bytes = rec.source.size * 8
        self._sync_parked(frozen)
        k = k0
        while k < k1:
            m = min(k1 - k, self.chunk)
            self._job.done = 0
            try:
                self._lib.runner_ticks(self._ref, k, k + m, rec.buffer.ctypes.data + rec.n * row_bytes)
            finally:  # even if interrupted on the way back: the record in step with the ticks
                done = self._job.done
                self._job.done = 0
                rec.n += done
                k += done
            if done < m:
                return k, k + 1
        return k1, k1


def _natives_of(plan, missing: list | None = None, origin: dict | None = None,
                override=None) -> list[tuple[list, list]] | None:
    """The plan's phases with every step replaced by its native kernels, or None if one has
    none. With ``missing`` (a list), every step without one is appended to it (and the
    phases are None if any was); with ``origin`` (a dict), ``origin[id(kernel)]`` is the
    step each kernel stands for. ``override(step)``, if given, gives a step's kernels first
    (a list, or None: found as without it; a hybrid plan's, :mod:`blocks.codegen.hybrid`)."""
    from .native_kernels import native_kernels_of

    described: dict[str, tuple] = {}
    counts: dict[tuple[str, str], int] = {}
    for s in plan.steps():
        counts[s.block, s.part] = counts.get((s.block, s.part), 0) + 1

    def native(step) -> list | None:
        if override is not None:
            mine = override(step)
            if mine is not None:
                return mine
        found = getattr(step.call, "native_kernel", None)
        if isinstance(found, NativeKernel):
            return [found]
        if step.part == "compute" or (step.timed and not step.method):
            return None  # a compute= callable, or an implementation's step reading the time
        if step.block not in described:
            blk = plan.blocks[step.block]
            described[step.block] = own_parts(blk, "tick_ops", plan.contexts[step.block])
        listed = described[step.block][0 if step.part == "outputs" else 1]
        if listed is None:
            return None
        if step.method:  # the loop calls the method: the operations replace that call
            return [k for op in listed for k in native_kernels_of(op, step.part)]
        if len(listed) != counts[step.block, step.part]:
            return None
        return native_kernels_of(listed[step.index], step.part)

    phases = []
    for outs, upds in plan.phases:
        lists = []
        for steps in (outs, upds):
            mapped = []
            for step in steps:
                found = native(step)
                if found is None:
                    if missing is None:
                        return None
                    missing.append(step)
                    continue
                if origin is not None:
                    origin.update((id(k), step) for k in found)
                mapped += found
            lists.append(mapped)
        phases.append(tuple(lists))
    return None if missing else phases


def native_loop(plan, arena: np.ndarray, recorder) -> TickRunner | None:
    """The compiled engine's loop backend for ``plan``, or None when a step of it has no
    native form or gives a view the C cannot take (:class:`UnfitView`): the run keeps the
    Python loop. Any other error of a block's operations is a bug and propagates."""
    try:
        if plan.continuous:  # the integration step too, in C where the plan allows it
            from .hybrid import hybrid_phases
            phases = hybrid_phases(plan, arena)
        else:
            phases = _natives_of(plan)
        return None if phases is None else TickRunner(plan, arena, recorder, phases)
    except BuildError as exc:
        fallback_notice("compiled tick runner", "running the compiled kernels from the Python loop",
                        exc)
    except UnfitView:
        pass
    return None
