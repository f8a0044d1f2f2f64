"""`blocks reproduce`'s analysis/ folder: `blocks analyze --at 1` of Schemes B and A, cached
like runs.

The analyses run in one worker process beside the reproduction's runs (the machine has two
cores), and their numbers are cached under OUT/runs keyed like a run (diagram texts, package
source, versions), so a rerun with unchanged code reads them back.
"""
from __future__ import annotations

import io
import json
import multiprocessing
import time
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

from blocks.analysis.report import number
from .runs import Run, run_key

ANALYSED = ("scheme_b", "scheme_a")
AT = 1.0  # s: the operating point of section 1 (at t = 0 joint 1 is at rest, where friction's
          # sgn makes the one-step map jump)


def analysis_key(path: Path, diagram) -> str:
    """The cache key of the analysis of ``diagram`` (loaded from ``path``): a run's key
    (:func:`~blocks.jung_hsia.experiments.runs.run_key`) on the engine the analysis runs on, so that
    numbers a numpy fallback computed are not served where the compiled engine runs, nor the
    reverse."""
    from blocks.analysis.export import ANALYSIS_ENGINE

    return run_key(Run(f"analysis/{path.stem}", path, [f"--at={AT}"], engine=ANALYSIS_ENGINE),
                   diagram)


def _analyse_one(diagram_path: str, out_dir: str, cache_dir: str) -> dict:
    from blocks.analysis.analyze import analyze, numbers_only
    from blocks.analysis.report import write
    from blocks.io import load_diagram

    path, out, cache = Path(diagram_path), Path(out_dir), Path(cache_dir)
    diagram = load_diagram(path)
    key = analysis_key(path, diagram)
    cached = cache / f"analysis_{path.stem}-{key}.json"
    if cached.is_file() and (out / "report.md").is_file():
        return dict(json.loads(cached.read_text()), cached=True)
    start = time.perf_counter()
    result = analyze(diagram, at=AT, log=io.StringIO())
    write(result, out)
    numbers = numbers_only(result)
    numbers["seconds"] = round(time.perf_counter() - start, 2)
    cache.mkdir(parents=True, exist_ok=True)
    cached.write_text(json.dumps(numbers))
    return dict(numbers, cached=False)


def _analyse_all(folder: str, out: str) -> dict:
    return {name: _analyse_one(str(Path(folder) / f"{name}.yaml"), str(Path(out) / "analysis" / name),
                               str(Path(out) / "runs")) for name in ANALYSED}


def start(folder: Path, out: Path) -> tuple[ProcessPoolExecutor, Future]:
    """Begin the analyses in a worker process; :func:`finish` collects them."""
    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
    return pool, pool.submit(_analyse_all, str(folder), str(out))


def finish(job, log=None) -> str:
    """Wait for the analyses; return the diagnostics.md section citing the η edges."""
    pool, future = job
    try:
        results = future.result()
    finally:
        pool.shutdown()
    lines = ["", "## η edges of the learning loop (`blocks analyze`, analysis/)", "",
             "Predicted by the linear learning-loop model (section 5 of each report) and measured by "
             "bisection over real runs through the second cycle (stable: within the diagram's limits).",
             "", "| diagram | η used | residual: predicted | residual: measured | literal: predicted "
             "| literal: measured |", "|---|---|---|---|---|---|"]
    for name, r in results.items():
        e = r["eta_limit"]
        lines.append(f"| {name} | {e['diagram_eta']:g} | {number(e['residual']['predicted'])} | "
                     f"{number(e['residual']['measured'])} | {number(e['literal']['predicted'])} | "
                     f"{number(e['literal']['measured'])} |")
        if log is not None:
            state = "cached" if r["cached"] else f"{r['seconds']:5.1f} s"
            print(f"[analysis] {name:14s} {state:>8s}", file=log, flush=True)
    lines += ["", "At the paper's η the literal form's model radius is "
              + ", ".join(f"{r['eta_limit']['literal']['spectral_radius_at_diagram_eta']:.4g} ({n})"
                          for n, r in results.items())
              + " per sample: it leaves the limit within a few samples, while the residual form's "
              "radius stays below 1."]
    unbracketed = [f"{n} ({form})" for n, r in results.items() for form in ("residual", "literal")
                   if r["eta_limit"][form].get("measured") is None]
    if unbracketed:  # e.g. a form that leaves the limits at every η: no edge to bisect
        lines += ["", "No measured edge (–) for " + ", ".join(unbracketed) + ": no η tried kept "
                  "the run within the diagram's limits to its end, or none diverged (the report's "
                  "section 5 lists every candidate and when it diverged)."]
    lines += ["", "From the whole loop (every state of the diagram perturbed along the orbit of the second "
              "period, the period map's spectrum; report section 5):", "",
              "| diagram | form | whole loop | bracket | decided by | measured | dominant states | time |",
              "|---|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        for form in ("residual", "literal"):
            e = r["eta_limit"][form]
            w = e.get("whole_loop")
            if w is None:
                continue
            slow = w.get("slowest_stable") or {}
            top = (", ".join(d["state"] for d in w["dominant"][:3])
                   or ("slowest stable mode: " + ", ".join(d["state"] for d in slow.get("dominant", [])[:3])
                       if slow.get("dominant") else "–"))
            lines.append(f"| {name} | {form} | {number(e['predicted_whole_loop'])} | "
                         f"{number(w['bracket'][0])}, {number(w['bracket'][1])} | {w['decided_by'] or '–'} | "
                         f"{number(e.get('measured'))} | {top} | {w['seconds']:.1f} s |")
    lines += ["", "Reports: analysis/<diagram>/report.md."]
    return "\n".join(lines) + "\n"


__all__ = ["ANALYSED", "start", "finish"]
