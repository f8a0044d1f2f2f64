"""Sweeps: one diagram over many configurations, batched, resumable, in-process or on Dask.

>>> from blocks.sweep import sweep                                     # doctest: +SKIP
>>> table = sweep("diagrams/scheme_b.yaml", grid=["nn.eta=logspace(-3,-0.5,30)", "seed=0:10"],
...               out="results/sweep_b")                                # doctest: +SKIP

The parts have one job each: :mod:`.axes` (what varies), :mod:`.plan` (configurations,
batches, keys), :mod:`.metrics` (what is measured during the run), :mod:`.execute` (where
chunks run), :mod:`.store` (the folder that makes a sweep resumable) and :mod:`.summary` (the
table, summary.csv/.md and plots).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..core.errors import DiagramError, SimulationError
from ..core.progress import Progress
from .axes import Axis, parse_grid_option
from .execute import ChunkOutcome, ChunkTask, default_threads, run_in_process, run_on_dask
from .plan import Plan, make_plan
from .store import Store
from .summary import as_frame, best_value, build_table, by_value, plot_against, write_all

__all__ = ["sweep", "run_plan", "check_threads", "make_plan", "SweepResult", "Axis", "best_value",
           "by_value", "plot_against", "as_frame"]


@dataclass
class SweepResult:
    """A finished sweep: its plan, table (structured array), the divergence message per
    configuration (empty if it converged), how many chunks ran now or were reused, and on how
    many threads of this process they ran (0: none had to; None: on Dask)."""

    plan: Plan
    table: np.ndarray
    messages: list[str]
    ran: int
    reused: int
    files: list[Path]
    threads: int | None = 1


def tasks_of(plan: Plan, chunks, keep_history: bool = False) -> list[ChunkTask]:
    out = []
    for chunk in chunks:
        spec, rows, seed = plan.chunk_spec(chunk, keep_history=keep_history)
        out.append(ChunkTask(chunk.index, chunk.key, spec, rows, seed, plan.duration, plan.metrics,
                             keep_history, plan.engine))
    return out


def check_threads(threads, *, dask: bool,
                  names: tuple[str, str] = ("threads", "scheduler/workers")) -> None:
    """DiagramError unless ``threads`` (a thread count) is None, or a positive integer given
    without Dask (``dask``: a scheduler or workers given). ``names`` spell the thread count
    and the Dask settings in the message as the caller takes them (the CLI: its options)."""
    if threads is None:
        return
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise DiagramError(f"{names[0]} must be a positive integer, got {threads!r}")
    if dask:
        raise DiagramError(f"{names[0]} runs the chunks on threads of this process, {names[1]} on "
                           "Dask workers: give one of them, not both")


def run_plan(plan: Plan, out: str | Path | None = None, *, scheduler: str | None = None,
             workers: int | None = None, threads: int | None = None, keep_history: bool = False,
             restart: bool = False, progress: bool | None = None) -> SweepResult:
    """Run every chunk of ``plan`` not already in the folder ``out`` (None: keep nothing on
    disk), on Dask if ``scheduler`` or ``workers`` is given, else in this process on ``threads``
    threads (default: :func:`~blocks.sweep.execute.default_threads`; 1 runs the chunks one
    after the other on this thread); write the summary into ``out``. The table and files do
    not depend on where or in which order the chunks ran."""
    from .plan import code_version

    check_threads(threads, dask=scheduler is not None or workers is not None)
    store = Store(out, plan, restart=restart) if out is not None else None
    outcomes: dict[int, ChunkOutcome] = {}
    if store is not None:
        for chunk in plan.chunks:
            if store.has(chunk):
                outcomes[chunk.index] = store.load(chunk)
    reused = len(outcomes)
    missing = [c for c in plan.chunks if c.index not in outcomes]
    bar = Progress(len(plan.configs), f"sweep {Path(plan.diagram).stem}", enabled=progress,
                   unit="configs", after=0.0)
    done = sum(len(plan.chunks[i].configs) for i in outcomes)
    bar.update(done)

    def finished(outcome: ChunkOutcome) -> None:
        nonlocal done
        if outcome.code != code_version():
            raise SimulationError(f"a worker runs another version of blocks than this process "
                                  f"(chunk {outcome.index}); install the same code on the workers")
        if outcome.runs_on != plan.runs_on:  # its key would file numpy numbers as compiled ones
            raise SimulationError(f"a worker runs the {outcome.runs_on} engine where this process "
                                  f"runs {plan.runs_on} (chunk {outcome.index}: a C compiler on "
                                  f"one side only); give the workers the same compiler, or ask "
                                  f"for the numpy engine")
        if store is not None:
            store.save(outcome)
        if outcome.index not in outcomes:  # saved again after a Ctrl-C cut its first call short
            done += len(plan.chunks[outcome.index].configs)
        outcomes[outcome.index] = outcome
        bar.update(done)

    tasks = tasks_of(plan, missing, keep_history)
    used = None
    if scheduler is None and workers is None:
        # the ticks of a plan that stays in Python hold the GIL: threads would not pay
        engine = plan.engine if plan.native_ticks else "numpy"
        used = min(threads or default_threads(engine, len(tasks)), len(tasks)) if tasks else 0
        run_in_process(tasks, finished, threads=used)
    else:
        run_on_dask(tasks, finished, scheduler=scheduler, workers=workers)
    bar.close()
    table = build_table(plan, outcomes)
    messages = [""] * len(plan.configs)
    for chunk in plan.chunks:
        for pos, msg in zip(chunk.positions, outcomes[chunk.index].messages):
            messages[pos] = msg
    files = write_all(plan, table, Path(out)) if out is not None else []
    return SweepResult(plan, table, messages, len(missing), reused, files, used)


def sweep(diagram: str | Path, *, grid: Sequence[str | Axis] | dict | None = None,
          configs: str | Path | None = None, overrides: Sequence[str] | None = None,
          out: str | Path | None = None, chunk: int | None = None, scheduler: str | None = None,
          workers: int | None = None, threads: int | None = None, keep_history: bool = False,
          restart: bool = False, progress: bool | None = None, engine: str | None = None,
          metrics=None):
    """Sweep ``diagram`` over ``grid`` (``["nn.eta=logspace(-3,-0.5,30)", "seed=0:10"]``, Axis
    objects, or a dict name -> values), or the configurations of a CSV file ``configs``; the
    same as ``blocks sweep``. ``metrics``: what to measure instead of the diagram's ``sweep:
    metrics`` (``{"E": "ref.y - plant.y"}`` or ``["E=ref.y - plant.y"]``, as ``--metric``).
    Returns the table: a pandas DataFrame when pandas is installed, else a numpy structured
    array (fields: the swept names, the metrics in their order, diverged_at (s, NaN when it
    converged), terminated_at, final_error). ``engine``: the Simulator's (auto by default, numpy
    or compiled); ``threads``: as for :func:`run_plan`."""
    axes = None
    if isinstance(grid, dict):
        axes = [Axis(str(k), tuple(v)) for k, v in grid.items()]
    elif grid is not None:
        axes = [g if isinstance(g, Axis) else parse_grid_option(g) for g in grid]
    plan = make_plan(diagram, grid=axes, configs_csv=configs, overrides=list(overrides or []),
                     chunk_size=chunk, engine=engine, metrics=metrics)
    result = run_plan(plan, out, scheduler=scheduler, workers=workers, threads=threads,
                      keep_history=keep_history, restart=restart, progress=progress)
    return as_frame(result.table)
