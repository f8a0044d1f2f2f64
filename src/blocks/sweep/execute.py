"""Running a sweep's chunks: in this process (the default) or as tasks on a Dask cluster.

A chunk is one batched simulation, one row per configuration; its outcome is the metrics per
row and each row's divergence, nothing of the history unless asked for. :func:`run_chunk` is a
plain function of a picklable task, so any executor can run it; executors only differ in
where it runs and report every finished chunk to ``on_done`` as soon as it is there.
"""
from __future__ import annotations

import re
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable

import numpy as np

from ..core.errors import DiagramError, DivergenceError
from ..core.simulator import Simulator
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
    engine: str = "numpy"        # the Simulator's engine


@dataclass
class ChunkOutcome:
    """Per row: each metric, ``final_error``, ``diverged_at`` (s, NaN if it ran to the end) and
    the divergence message; plus the code version that computed it and the run's time."""

    index: int
    key: str
    values: dict[str, np.ndarray]
    messages: list[str]
    code: str
    seconds: float
    history: Any = None   # Results, only when the task asked for it


def run_chunk(task: ChunkTask) -> ChunkOutcome:
    """Run one chunk as a batch; a row that diverges is reported, not raised."""
    from .. import catalog
    from .plan import code_version

    start = time.perf_counter()
    diagram = build_diagram(task.spec, _metrics.registry_with_metrics(catalog.registry()))
    sim = Simulator(diagram, batch=task.rows, seed=task.seed, meta={"sweep_chunk": task.key},
                    engine=task.engine)
    try:
        sim.run(task.duration, progress=False)
    except DivergenceError:
        pass  # every row diverged: each is in sim.divergences
    values = _metrics.read(sim, task.metrics)
    diverged_at = np.full(task.rows, np.nan)
    messages = [""] * task.rows
    for d in sim.divergences:
        diverged_at[d["row"]] = d["time"]
        # the row inside this chunk means nothing to the user: the table row says which one
        messages[d["row"]] = re.sub(r", batch row \d+\)", ")", d["message"])
    for name in values:  # a diverged row's sums stopped at its divergence: not a result
        values[name][~np.isnan(diverged_at)] = np.nan
    values["diverged_at"] = diverged_at
    history = sim.results() if task.keep_history else None
    return ChunkOutcome(task.index, task.key, values, messages, code_version(),
                        time.perf_counter() - start, history)


def run_in_process(tasks: Iterable[ChunkTask], on_done: Callable[[ChunkOutcome], None]) -> None:
    """Run the chunks one after the other here (needs no server)."""
    for task in tasks:
        on_done(run_chunk(task))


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
