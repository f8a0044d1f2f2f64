"""The reproduction's batched parts, run as sweeps (one batch row per configuration):

- Scheme C over seeds 0–9 and over four η (the diagnostics of ``diagnostics.md``);
- an η sweep per scheme on the circle (5 seeds × 20 η from 10⁻³ to 10^−0.5, plus the paper's
  η), which checks the paper's "η is optimized for each case" instead of assuming it.

Each sweep keeps its chunks under ``OUT/sweeps/<name>``, so an interrupted reproduction
resumes there as well.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from blocks.sweep import Axis, best_value, by_value, make_plan, plot_against, run_plan
from . import paper

SEEDS_C = tuple(range(10))
ETAS_C = (0.05, 0.02, 0.01, 0.005)  # the paper "optimised" η per scheme; how sensitive is C?
ETA_GRID = tuple(float(v) for v in np.logspace(-3, -0.5, 20))
ETA_SEEDS = tuple(range(5))
NEAR = 2.0  # the paper's η is "near" the best if within this factor of it


def _run(diagram: Path, axes: list[Axis], out: Path, progress, log, engine=None) -> tuple:
    plan = make_plan(diagram, grid=axes, chunk_size=10_000, engine=engine)  # one batch per sweep
    start = time.perf_counter()
    result = run_plan(plan, out, progress=progress)
    state = "cached" if not result.ran else f"{time.perf_counter() - start:5.1f} s"
    n_div = int(np.sum(~np.isnan(result.table["diverged_at"])))
    print(f"[sweep] {out.name:11s} {state:>8s}  {len(plan.configs)} configurations as one batch, "
          f"{n_div} diverged", file=log, flush=True)
    return result.table, result.messages


def _summary(row, message: str) -> dict:
    if not math.isnan(row["diverged_at"]):
        return {"diverged_at": float(row["diverged_at"]), "message": message}
    return {k: float(row[k]) for k in ("Ep", "Ev", "Ec")}


def scheme_c_diagnostics(diagrams: Path, out: Path, progress=None, log=sys.stdout) -> tuple[dict, dict]:
    """({seed: metrics}, {η: metrics}) of Scheme C on the circle, each a batched run. (Scheme C
    at η = 0.05 is chaotic: a converging seed's E_p moves by a few % between a batched row and a
    run alone, from round-off in the batched kernels.) On the numpy engine, which gives these
    chaotic numbers on every machine (see :data:`paper.ENGINE`)."""
    table, messages = _run(diagrams / "scheme_c.yaml", [Axis("seed", SEEDS_C)], out / "C_seeds", progress,
                           log, engine="numpy")
    seeds = {str(int(r["seed"])): _summary(r, m) for r, m in zip(table, messages)}
    table, messages = _run(diagrams / "scheme_c.yaml", [Axis("nn.eta", ETAS_C)], out / "C_eta", progress,
                           log, engine="numpy")
    etas = {f"{r['nn.eta']:g}": _summary(r, m) for r, m in zip(table, messages)}
    return seeds, etas


def eta_sweeps(diagrams: Path, out: Path, progress=None, log=sys.stdout,
               engine: str = paper.ENGINE) -> tuple[dict, dict]:
    """η sweep of each scheme on the circle. Returns (metrics per scheme, tables per scheme):
    the best η (lowest median E_p over the seeds, none of them diverging), the paper's η, the
    median E_p at each, their ratios, and whether the paper's η is near the best: within a
    factor NEAR in η and in E_p, with no seed diverging."""
    from blocks.core.engines import engine_that_runs

    metrics, tables = {}, {}
    ran = engine_that_runs(engine)  # what the tables were computed with, not what was asked for
    for s in ("A", "B", "C"):
        ours = paper.TABLE1[s]["eta"]
        grid = tuple(sorted(set(ETA_GRID) | {ours}))
        table, _ = _run(diagrams / f"scheme_{s.lower()}.yaml",
                        [Axis("nn.eta", grid), Axis("seed", ETA_SEEDS)], out / f"eta_{s}", progress, log,
                        engine)
        tables[s] = table
        best = best_value(table, "nn.eta", "Ep")
        at_paper = next(v for v in by_value(table, "nn.eta", "Ep") if v["value"] == ours)
        m = {"paper_eta": ours, "etas": len(grid), "seeds": len(ETA_SEEDS), "engine": ran,
             "paper_median_Ep": at_paper["median"], "paper_diverged": at_paper["diverged"],
             "best_eta": None, "best_median_Ep": None, "eta_ratio": None, "Ep_ratio": None,
             "paper_near_best": False}
        if best is not None:
            m.update(best_eta=best["value"], best_median_Ep=best["median"], eta_ratio=ours / best["value"])
            if not at_paper["diverged"]:
                m["Ep_ratio"] = at_paper["median"] / best["median"]
                m["paper_near_best"] = 1 / NEAR <= m["eta_ratio"] <= NEAR and m["Ep_ratio"] <= NEAR
        metrics[s] = m
    return metrics, tables


def eta_sweep_markdown(metrics: dict) -> str:
    def num(v, fmt=".4g"):
        return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)

    lines = ["# η sweep per scheme, circle", "",
             f"{len(ETA_GRID)} η from 1e-3 to 10^-0.5 (log-spaced) plus the paper's, × seeds "
             f"{ETA_SEEDS[0]}–{ETA_SEEDS[-1]}, each configuration a row of one batched run "
             f"({next(iter(metrics.values()))['engine']} engine); E_p over "
             f"the second period, median over the seeds. The best η has the lowest median E_p "
             f"among the η where no seed diverged. The paper's η is *near* it if it is within "
             f"×{NEAR:g} in η and in E_p, with no seed diverging.", "",
             "| scheme | paper η | E_p at paper η | best η | E_p at best η | η paper / best | "
             "E_p paper / best | near? |", "|---|---|---|---|---|---|---|---|"]
    for s, m in metrics.items():
        at_paper = num(m["paper_median_Ep"]) + (
            f" ({m['paper_diverged']} of {m['seeds']} seeds diverged)" if m["paper_diverged"] else "")
        lines.append(f"| {s} | {m['paper_eta']} | {at_paper} | {num(m['best_eta'])} | "
                     f"{num(m['best_median_Ep'])} | {num(m['eta_ratio'], '.3g')} | {num(m['Ep_ratio'], '.3g')} | "
                     f"{'yes' if m['paper_near_best'] else 'no'} |")
    return "\n".join(lines) + "\n"


def eta_sweep_figure(tables: dict, path: Path) -> Path:
    return plot_against({f"Scheme {s}": t for s, t in tables.items()}, "nn.eta", path, metric="Ep",
                        title="E_p against η on the circle (5 seeds; dotted: the paper's η)",
                        mark={f"paper {s}: {paper.TABLE1[s]['eta']}": paper.TABLE1[s]["eta"] for s in tables})
