"""Named runs of diagram files with on-disk caching, so an interrupted sweep resumes.

A run is (diagram file, overrides, seed). Its results and a small JSON summary are written
under ``OUT/runs/`` with a key derived from everything that determines the numbers (the
diagram texts after ``extends``, the overrides, the files its blocks read (an FMU's bytes), the
seed, the source code of the package and the versions of Python, numpy, scipy and
python-control); a finished run with the same key is loaded instead of recomputed.
"""
from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from blocks.core.errors import DivergenceError
from blocks.core.results import Results, code_fingerprint, numerical_versions
from blocks.core.simulator import Simulator
from blocks.io import load_diagram


@dataclass
class Run:
    name: str
    diagram: Path
    overrides: list[str] = field(default_factory=list)
    seed: int | None = None
    engine: str = "numpy"  # see blocks.core.engines


@dataclass
class Outcome:
    run: Run
    results: Results
    diverged_at: float | None
    message: str
    seconds: float
    cached: bool


def run_key(run: Run, diagram, *, code: str | None = None) -> str:
    """The cache key of ``run`` with its loaded ``diagram``: a hash of the diagram's texts
    (every file of its ``extends`` chain), the overrides, the files its blocks read (an FMU:
    its resolved path and sha256, :meth:`~blocks.core.diagram.Diagram.key_material`), the
    seed, the engine that runs (the one asked for, but numpy where the compiled engine cannot
    be had:
    :func:`~blocks.core.engines.engine_that_runs`), the package source (``code``: default
    :func:`code_fingerprint`) and the numerical packages' versions."""
    from blocks.core.engines import engine_that_runs

    versions = numerical_versions()
    payload = json.dumps({**diagram.key_material(run.overrides), "seed": run.seed,
                          "engine": engine_that_runs(run.engine, {type(b) for b in diagram.blocks.values()}),
                          "code": code if code is not None else code_fingerprint(),
                          "versions": versions}, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def execute(run: Run, cache_dir: Path | None, *, progress: bool | None = None) -> Outcome:
    """Run (or reload) one configuration. Divergence is an outcome, not an exception."""
    diagram = load_diagram(run.diagram, run.overrides)
    key = run_key(run, diagram)
    stem = f"{run.name.replace('/', '_')}-{key}"
    if cache_dir is not None:
        summary_path, results_path = cache_dir / f"{stem}.json", cache_dir / f"{stem}.npz"
        if summary_path.is_file() and results_path.is_file():
            summary = json.loads(summary_path.read_text())
            return Outcome(run, Results.load(results_path), summary["diverged_at"],
                           summary["message"], summary["seconds"], True)
    start = time.perf_counter()
    sim = Simulator(diagram, seed=run.seed, meta={"run": run.name}, engine=run.engine)
    diverged_at, message = None, ""
    try:
        results = sim.run(progress=progress, label=run.name)
    except DivergenceError as exc:
        results, diverged_at, message = exc.results, exc.time, str(exc)
    seconds = time.perf_counter() - start
    if cache_dir is not None:
        cache_dir.mkdir(parents=True, exist_ok=True)
        results.save(results_path)
        # the summary is written last: its presence marks the run as finished
        summary_path.write_text(json.dumps({"run": run.name, "diverged_at": diverged_at,
                                            "message": message, "seconds": seconds}))
    return Outcome(run, results, diverged_at, message, seconds, False)
