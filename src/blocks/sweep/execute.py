"""Running a sweep's chunks: in this process (the default, on one or several threads) or as
tasks on a Dask cluster.

A chunk is one batched simulation, one row per configuration; its outcome is the metrics per
row and each row's divergence, nothing of the history unless asked for. :func:`run_chunk` is a
plain function of a picklable task, so any executor can run it; executors only differ in
where it runs and report every finished chunk to ``on_done`` as soon as it is there, always
from the calling thread (so the store writes its files from one thread).
"""
from __future__ import annotations

import os
import re
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass
from typing import Any, Callable, Iterable

import numpy as np

from ..core.errors import DiagramError, DivergenceError
from ..core.simulator import Simulator
from ..io.plugins import load_plugins
from ..io.spec import DiagramSpec, build_diagram
from . import metrics as _metrics


@dataclass
class ChunkTask:
    """Everything a worker needs to run one chunk (no files: workers need not share a disk)."""

    index: int
    key: str
    spec: DiagramSpec
    rows: int
    seed: Any
    duration: float
    metrics: _metrics.MetricSpec
    keep_history: bool = False
    engine: str = "auto"         # the Simulator's engine


@dataclass
class ChunkOutcome:
    """Per row: each metric, ``final_error``, ``diverged_at`` (s, NaN if it did not diverge),
    ``terminated_at`` (s, NaN unless a block ended the row: RunTerminated) and the message of
    either (metrics and ``final_error`` are NaN for such rows); plus the code version that computed it, the run's time, the engine
    that could run there (``runs_on``, :func:`~blocks.core.engines.engine_that_runs`: part of
    the chunk's key) and the one that ran (``engine``, the run's ``meta["engine"]``)."""

    index: int
    key: str
    values: dict[str, np.ndarray]
    messages: list[str]
    code: str
    seconds: float
    history: Any = None   # Results, only when the task asked for it
    runs_on: str = ""
    engine: str = ""


def run_chunk(task: ChunkTask, stop: threading.Event | None = None) -> ChunkOutcome:
    """Run one chunk as a batch; a row that diverges is reported, not raised. Once ``stop`` is
    set the run ends soon with :class:`~blocks.core.errors.RunStopped` (see Simulator.run)."""
    from .. import catalog
    from ..core.engines import engine_that_runs
    from .plan import code_version

    start = time.perf_counter()
    load_plugins(task.spec.plugins)  # before the registry is copied: their types are in it
    diagram = build_diagram(task.spec, _metrics.registry_with_metrics(catalog.registry()))
    sim = Simulator(diagram, batch=task.rows, seed=task.seed, meta={"sweep_chunk": task.key},
                    engine=task.engine)
    try:
        sim.run(task.duration, progress=False, stop=stop)
    except DivergenceError:
        pass  # every row diverged: each is in sim.divergences
    values = _metrics.read(sim, task.metrics)
    diverged_at = np.full(task.rows, np.nan)
    messages = [""] * task.rows
    for d in sim.divergences:
        diverged_at[d["row"]] = d["time"]
        # the row inside this chunk means nothing to the user: the table row says which one
        messages[d["row"]] = re.sub(r", batch row \d+\)", ")", d["message"])
    terminated_at = np.full(task.rows, np.nan)
    for d in sim.terminations:
        terminated_at[d["row"]] = d["time"]
        messages[d["row"]] = f"ended at t = {d['time']:g} s by block '{d['block']}': {d['message']}"
    # a diverged or ended row's sums stopped at its last tick: not a result
    for name in values:
        values[name][~(np.isnan(diverged_at) & np.isnan(terminated_at))] = np.nan
    values["diverged_at"], values["terminated_at"] = diverged_at, terminated_at
    history = sim.results() if task.keep_history else None
    return ChunkOutcome(task.index, task.key, values, messages, code_version(),
                        time.perf_counter() - start, history,
                        engine_that_runs(task.engine, {type(b) for b in diagram.blocks.values()}),
                        sim.meta["engine"])


_POLL_S = 0.2  # s: how late a Ctrl-C may be seen while threads run the chunks


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the platform has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


def default_threads(engine: str, chunks: int) -> int:
    """Threads for ``chunks`` unfinished chunks on ``engine`` when none are asked for.

    On the compiled engine a chunk spends nearly all its time (97 % of a 250-row Scheme B chunk)
    in ctypes calls to the tick runner, which release the GIL: one thread per usable CPU, at
    most one per chunk. The numpy engine's tick is dozens of small numpy operations on (250, 3)
    arrays, and the GIL is held between and mostly during them. Measured on this shared 2-core
    machine (Scheme B, 2 chunks of 250 rows, both engines in turn, 4 rounds): with the second
    core free the compiled engine ran 1.92x faster on 2 threads, numpy 1.07-1.31x for 35-55 %
    more CPU; with it busy, compiled 0.91-1.15x and numpy 0.97x (0.75-0.8x in other runs). So
    numpy keeps one thread: a small gain at best, a loss on a busy machine, and the GIL caps it
    however many cores there are (``threads=`` still asks for more)."""
    from ..core.engines import NUMPY, engine_that_runs
    if engine_that_runs(engine) == NUMPY:
        return 1  # the chunks run numpy's code (asked for, or no compiler)
    return max(1, min(available_cpus(), chunks))


def _prepare(tasks: list[ChunkTask]) -> None:
    """Build (or load) what the chunks' engines need in this thread, before the threads
    start (:func:`blocks.core.engines.prepare_engines`)."""
    from .. import catalog
    from ..core.engines import prepare_engines
    registry = catalog.registry()
    for engine in {task.engine for task in tasks}:
        types = {registry.get(b.type) for task in tasks if task.engine == engine
                 for b in task.spec.blocks.values() if b.type in registry}
        prepare_engines(types, engine)


def run_in_process(tasks: Iterable[ChunkTask], on_done: Callable[[ChunkOutcome], None], *,
                   threads: int = 1) -> None:
    """Run the chunks here (needs no server): one after the other with ``threads`` 1, else on
    that many threads, ``on_done`` called from this thread as each chunk finishes.

    Ctrl-C (or an error of a chunk or of ``on_done``) stops the chunks still running at their
    next check (see Simulator.run's ``stop``), drops them and those not begun, and raises here
    once the running ones have ended. After Ctrl-C every chunk that did finish goes to
    ``on_done`` first, again if Ctrl-C cut its call short."""
    tasks = list(tasks)
    if threads <= 1 or len(tasks) <= 1:
        for task in tasks:
            on_done(run_chunk(task))
        return
    _prepare(tasks)
    stop = threading.Event()
    pool, futures, reported = None, [], set()
    try:
        pool = ThreadPoolExecutor(max_workers=min(threads, len(tasks)), thread_name_prefix="blocks-sweep")
        futures = [pool.submit(run_chunk, task, stop) for task in tasks]
        pending = set(futures)
        while pending:
            # with a timeout: a Ctrl-C the kernel hands to a worker thread reaches this (main)
            # thread only when it next runs Python, which a wait without one could put off
            # until the next chunk finishes
            done, pending = wait(pending, timeout=_POLL_S, return_when=FIRST_COMPLETED)
            for future in done:
                try:
                    on_done(future.result())
                except KeyboardInterrupt:
                    raise  # not reported: it is saved (again) below
                except BaseException:
                    reported.add(future)  # its error goes up, and is not tried again
                    raise
                reported.add(future)
    finally:  # Ctrl-C, or an error of a chunk or of on_done
        if pool is not None:
            _stop(futures, stop, pool)
            # chunks that ended meanwhile (or whose saving Ctrl-C cut short) are kept too; a
            # failing save does not keep the others from being saved, nor hide the first error
            failed = None
            for future in futures:
                if future.done() and future not in reported and not future.cancelled() \
                        and future.exception() is None:
                    reported.add(future)
                    try:
                        on_done(future.result())
                    except Exception as exc:  # noqa: BLE001 - raised below, after the others
                        failed = failed or exc
            if failed is not None:
                if sys.exc_info()[1] is None:
                    raise failed
                sys.exc_info()[1].add_note(f"saving a finished chunk then failed too: {failed!r}")


#: Ctrl-C while the running chunks stop: the first is waited out (finished chunks can then
#: still be saved), one more abandons the chunks that do not stop
_ABANDON_AFTER = 2


def _stop(futures, stop: threading.Event, pool: ThreadPoolExecutor) -> None:
    """Drop the chunks not begun, stop the running ones and wait until they have ended (within
    tens of ms on the compiled engine, see Simulator.run's ``stop``). A Ctrl-C meanwhile says
    what it waits for; the next one stops waiting (a chunk busy outside the tick loop, say in
    set-up, does not see ``stop``): its thread is left to end on its own, its result unused."""
    for future in futures:  # first, so that no thread takes up a chunk once stopped
        future.cancel()
    stop.set()
    interrupts = 0
    while True:
        try:
            pool.shutdown(wait=True)
            return
        except KeyboardInterrupt:
            interrupts += 1
            running = sum(not f.done() for f in futures)
            if interrupts >= _ABANDON_AFTER or not running:
                pool.shutdown(wait=False, cancel_futures=True)
                return
            print(f"blocks: waiting for {running} running chunk(s) to stop; Ctrl-C again to "
                  "abandon them", file=sys.stderr, flush=True)


def run_on_dask(tasks: Iterable[ChunkTask], on_done: Callable[[ChunkOutcome], None], *,
                scheduler: str | None = None, workers: int | None = None) -> None:
    """Run the chunks as tasks on a Dask distributed cluster: the scheduler at ``scheduler``
    (``tcp://host:8786``), or a LocalCluster of ``workers`` processes started here."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise DiagramError("--scheduler/--workers need Dask: pip install 'dask[distributed]'") from None
    tasks = list(tasks)
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=int(workers or 1), threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise DiagramError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    try:
        futures = [client.submit(run_chunk, t, key=f"blocks-sweep-{t.key}-{t.index}", pure=False)
                   for t in tasks]
        for future in as_completed(futures):
            on_done(future.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
