"""`blocks reproduce`: Tables 1-2 and Figures 1-6 of Jung & Hsia, plus diagnostics.

Every run is a diagram file from ``diagrams/`` with ``--set``-style overrides; nothing of the
loop is wired here. Finished runs are cached under OUT/runs, so an interrupted reproduction
resumes where it stopped.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from blocks.core.errors import DiagramError
from . import analysis_runs, fair, figures, paper, sweeps
from .metrics import tracking_metrics
from .runs import Outcome, Run, execute

SCHEMES = ("A", "B", "C")
#: the ablations that say how much of the gain is a learned map of the desired trajectory: the
#: network's inputs multiplied by 0, so that its outputs come from its biases alone (circle)
BIAS_ONLY = ("A", "B", "torque")


def find_diagrams(folder: str | Path | None = None) -> Path:
    """The folder of shipped diagrams: ``folder``, ./diagrams, or the one beside the package."""
    candidates = [Path(folder)] if folder else [Path.cwd() / "diagrams",
                                                Path(__file__).resolve().parents[4] / "diagrams"]
    for c in candidates:
        if (c / "scheme_a.yaml").is_file():
            return c
    raise DiagramError("cannot find the diagrams folder (with scheme_a.yaml); run from the "
                       "repository or pass --diagrams")


def plan(diagrams: Path, engine: str = paper.ENGINE) -> list[Run]:
    runs = [Run("circle/CT", diagrams / "ct_only.yaml"),
            Run("composite/CT", diagrams / "composite_ct_only.yaml")]
    for s in SCHEMES:
        low = s.lower()
        runs.append(Run(f"circle/{s}", diagrams / f"scheme_{low}.yaml"))
        runs.append(Run(f"composite/{s}", diagrams / f"composite_scheme_{low}.yaml"))
        runs.append(Run(f"literal/{s}", diagrams / f"scheme_{low}.yaml", ["nn.gradient=literal"]))
        runs.append(Run(f"frozen/{s}", diagrams / f"scheme_{low}.yaml",
                        [f"nn.freeze_after={paper.CIRCLE_PERIOD}"]))
    # the torque-level compensator the paper argues against (ref. [4]), with the same ablations
    runs.append(Run("circle/torque", diagrams / "scheme_torque.yaml"))
    runs.append(Run("composite/torque", diagrams / "composite_scheme_torque.yaml"))
    runs.append(Run("frozen/torque", diagrams / "scheme_torque.yaml", [f"nn.freeze_after={paper.CIRCLE_PERIOD}"]))
    for s in BIAS_ONLY:
        runs.append(Run(f"bias_only/{s}", diagrams / f"scheme_{s.lower()}.yaml", ["nn.input_scale=0"]))
    # Scheme C over seeds and η, the η sweeps and the fair comparison: batched (sweeps.py, fair.py)
    runs.append(Run("eps_ddot/B", diagrams / "scheme_b_eps_ddot_differenced.yaml"))
    # does the literal form fail because of eq. 16 itself or the one-step q̈ loop? (see README)
    runs.append(Run("eps_ddot/B_literal", diagrams / "scheme_b_eps_ddot_differenced.yaml",
                    ["nn.gradient=literal"]))
    for run in runs:
        run.engine = engine
    return runs


def summarise(outcome: Outcome, period: float) -> dict:
    first, last = paper.second_period(period, outcome.results.meta.get("T", paper.T))
    if outcome.diverged_at is not None:
        return {"diverged_at": outcome.diverged_at, "message": outcome.message}
    return tracking_metrics(outcome.results, first, last, batch=0)


def reproduce(out: Path, *, progress: bool | None = None, diagrams: str | Path | None = None,
              log=sys.stdout, engine: str = paper.ENGINE) -> dict:
    """Run everything, write tables, metrics.json and figures into ``out``; return the metrics.
    ``engine`` runs the 16 runs and the η sweeps (see :data:`paper.ENGINE`)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    folder = find_diagrams(diagrams)
    start = time.perf_counter()
    analysis_job = analysis_runs.start(folder, out)  # `blocks analyze` of B and A, beside the runs
    outcomes: dict[str, Outcome] = {}
    runs = plan(folder, engine)
    for i, run in enumerate(runs, 1):
        o = execute(run, out / "runs", progress=progress)
        outcomes[run.name] = o
        state = "cached" if o.cached else f"{o.seconds:5.1f} s"
        status = f"diverged at t = {o.diverged_at:g} s" if o.diverged_at is not None else "ok"
        print(f"[{i:2d}/{len(runs)}] {run.name:14s} {state:>8s}  {status}", file=log, flush=True)

    metrics: dict = {"circle": {}, "composite": {}, "literal": {}, "frozen_after_cycle_1": {},
                     "scheme_C_seeds": {}, "scheme_C_eta": {}, "eps_ddot_differenced": {},
                     "bias_only": {}}
    for name, o in outcomes.items():
        group, _, label = name.partition("/")
        period = paper.COMPOSITE_PERIOD if group == "composite" else paper.CIRCLE_PERIOD
        key = {"frozen": "frozen_after_cycle_1", "seeds": "scheme_C_seeds",
               "eta": "scheme_C_eta", "eps_ddot": "eps_ddot_differenced"}.get(group, group)
        metrics[key][label.split("/")[-1]] = summarise(o, period)
    batched_start = time.perf_counter()
    seeds_c, etas_c = sweeps.scheme_c_diagnostics(folder, out / "sweeps", progress, log)
    metrics["scheme_C_seeds"], metrics["scheme_C_eta"] = seeds_c, etas_c
    metrics["eta_sweep"], eta_tables = sweeps.eta_sweeps(folder, out / "sweeps", progress, log, engine)
    for s, m in metrics["eta_sweep"].items():
        best = "none without divergence" if m["best_eta"] is None else f"{m['best_eta']:.3g}"
        print(f"eta sweep {s}: best eta {best}, paper {m['paper_eta']} "
              f"({'near' if m['paper_near_best'] else 'not near'} it)", file=log, flush=True)
    metrics["fair_comparison"] = fair.fair_comparison(folder, out / "sweeps", progress, log, engine)
    metrics["batched_seconds"] = round(time.perf_counter() - batched_start, 2)
    metrics["seconds"] = round(time.perf_counter() - start, 2)
    metrics["computed_seconds"] = round(sum(o.seconds for o in outcomes.values() if not o.cached), 2)

    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    (out / "table1.md").write_text(table(metrics["circle"], paper.TABLE1, ("Ep", "Ev", "Ec"),
                                         "Table 1: circular tracking errors, second cycle"))
    (out / "table2.md").write_text(table(metrics["composite"], paper.TABLE2, ("Ep", "Ev", "Ec"),
                                         "Table 2: composite tracking errors, second cycle"))
    (out / "diagnostics.md").write_text(diagnostics(metrics) + ablations(metrics)
                                        + fair.markdown(metrics["fair_comparison"])
                                        + analysis_runs.finish(analysis_job, log))
    (out / "eta_sweep.md").write_text(sweeps.eta_sweep_markdown(metrics["eta_sweep"]))
    sweeps.eta_sweep_figure(eta_tables, out / "fig_eta_sweep.png")
    figures.block_diagrams(folder, out)
    figures.fig4_circle({s: outcomes[f"circle/{s}"].results for s in ("A", "B")}, out / "fig4.png")
    figures.fig5_joint_errors({s: outcomes[f"circle/{s}"].results for s in ("A", "B")}, out / "fig5.png")
    figures.fig6_composite(outcomes["composite/B"].results, out / "fig6.png")
    print(f"wrote {out}/table1.md, table2.md, diagnostics.md, eta_sweep.md, metrics.json, fig1-3.svg, "
          f"fig4-6.png, fig_eta_sweep.png ({metrics['seconds']:.1f} s)", file=log)
    return metrics


def _cell(m: dict, key: str) -> str:
    if "diverged_at" in m:
        return f"diverged at t = {m['diverged_at']:g} s"
    return f"{m[key]:.4g}" if key in m else "–"


def table(ours: dict, theirs: dict, keys, title: str) -> str:
    """Markdown table: our value beside the paper's for every scheme and measure."""
    head = "| | CT only | " + " | ".join(f"Scheme {s} (ours) | Scheme {s} (paper)" for s in SCHEMES) + " |"
    lines = [f"# {title}", "", head, "|" + "---|" * (2 + 2 * len(SCHEMES))]
    lines.append("| η | – | " + " | ".join(f"{theirs[s]['eta']} | {theirs[s]['eta']}" for s in SCHEMES) + " |")
    lines.append("| α | – | " + " | ".join(f"{theirs[s]['alpha']} | {theirs[s]['alpha']}" for s in SCHEMES) + " |")
    for key in keys:
        row = f"| {key[0]}_{key[1:]} | {_cell(ours['CT'], key)} | "
        row += " | ".join(f"{_cell(ours[s], key)} | {theirs[s].get(key, '–')}" for s in SCHEMES)
        lines.append(row + " |")
    lines += ["", "E_p in rad², E_v in rad²/s², E_c in m², summed over the second period "
              "(T = 5 ms). Our gradient form: residual (see README)."]
    return "\n".join(lines) + "\n"


def diagnostics(metrics: dict) -> str:
    lines = ["# Diagnostics", "", "## Literal gradient form (eq. 16 exactly as printed), circle", ""]
    for s in SCHEMES:
        lines.append(f"- Scheme {s}: {_cell(metrics['literal'][s], 'Ep')}"
                     + ("" if "diverged_at" in metrics["literal"][s] else " (E_p)"))
    lines += ["", "## NN frozen after cycle 1 (no learning in the measured cycle), circle", "",
              "| | E_p | E_v | E_c | E_p, learning on |", "|---|---|---|---|---|"]
    for s in SCHEMES:
        m, on = metrics["frozen_after_cycle_1"][s], metrics["circle"][s]
        lines.append(f"| Scheme {s} | {_cell(m, 'Ep')} | {_cell(m, 'Ev')} | {_cell(m, 'Ec')} | {_cell(on, 'Ep')} |")
    lines += ["", "## Scheme C over seeds 0–9 (η = 0.05), circle", "", "| seed | E_p | E_v | E_c |",
              "|---|---|---|---|"]
    seeds = metrics["scheme_C_seeds"]
    for seed, m in seeds.items():
        lines.append(f"| {seed} | {_cell(m, 'Ep')} | {_cell(m, 'Ev')} | {_cell(m, 'Ec')} |")
    n_div = sum("diverged_at" in m for m in seeds.values())
    lines += ["", f"{n_div} of {len(seeds)} seeds diverged (|ε| > the diagram's limit).", "",
              "## Scheme C against η (seed 0), circle", "", "| η | E_p | E_v | E_c |", "|---|---|---|---|"]
    for eta, m in metrics["scheme_C_eta"].items():
        lines.append(f"| {eta} | {_cell(m, 'Ep')} | {_cell(m, 'Ev')} | {_cell(m, 'Ec')} |")
    m, base = metrics["eps_ddot_differenced"]["B"], metrics["circle"]["B"]
    lines += ["", "## Source of ε̈, Scheme B, circle", "", "| ε̈ from | E_p | E_v | E_c |",
              "|---|---|---|---|",
              f"| plant q̈ output (default) | {_cell(base, 'Ep')} | {_cell(base, 'Ev')} | {_cell(base, 'Ec')} |",
              f"| Differencer on q̇ | {_cell(m, 'Ep')} | {_cell(m, 'Ev')} | {_cell(m, 'Ec')} |"]
    lit = metrics["eps_ddot_differenced"]["B_literal"]
    lines += [f"| Differencer on q̇, literal form | {_cell(lit, 'Ep')} | {_cell(lit, 'Ev')} | "
              f"{_cell(lit, 'Ec')} |"]
    return "\n".join(lines) + "\n"


def ablations(metrics: dict) -> str:
    """diagnostics.md's section on the bias-only and frozen networks (circle, E_p)."""
    lines = ["", "## Learned map or adaptation? Ablations, circle", "",
              "Bias only: the network's inputs multiplied by 0 (`nn.input_scale=0`), so that its "
              "outputs come from its biases alone and can follow the error only by learning on-line. "
              "Frozen: learning off after cycle 1. Each at the diagram's η (the paper's for A and B).", "",
              "| | full network | bias only | frozen after cycle 1 |", "|---|---|---|---|"]
    for s in BIAS_ONLY:
        lines.append(f"| {'Scheme ' + s if s != 'torque' else 'torque compensator'} | "
                     f"{_cell(metrics['circle'][s], 'Ep')} | {_cell(metrics['bias_only'][s], 'Ep')} | "
                     f"{_cell(metrics['frozen_after_cycle_1'][s], 'Ep')} |")
    lines += ["", "E_p over the second cycle (rad²)."]
    return "\n".join(lines) + "\n"
