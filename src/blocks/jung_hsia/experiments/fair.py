"""The fair comparison: every scheme (A, B, C and the torque compensator) on both paths at
its own best η, chosen by one rule from one batched sweep per scheme and path.

The rule: over the grid :data:`FAIR_ETAS` (13 η, a quarter decade apart from 10⁻³ to 1, plus
the paper's η of that scheme and path), the η with the lowest median E_p over seeds 0–9 among
those where no seed diverged (:func:`blocks.sweep.best_value`). The torque compensator's η has
other units (its output error is D̂⁻¹s, its output N·m), so only the rule is shared, not the
number; the grid reaches 1 because its edge lies there.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from blocks.sweep import Axis, best_value, by_value
from . import paper
from .sweeps import _run

FAIR_SCHEMES = ("A", "B", "C", "torque")
FAIR_PATHS = ("circle", "composite")
FAIR_ETAS = tuple(float(v) for v in np.logspace(-3, 0, 13))
FAIR_SEEDS = tuple(range(10))
#: the paper's η per path and prefilter scheme (the torque compensator has none)
PAPER_ETA = {"circle": {s: v["eta"] for s, v in paper.TABLE1.items()},
             "composite": {s: v["eta"] for s, v in paper.TABLE2.items()}}


def diagram_of(folder: Path, path: str, scheme: str) -> Path:
    """The diagram file of ``scheme`` on ``path`` (circle or composite)."""
    name = f"scheme_{scheme.lower()}.yaml"
    return folder / (name if path == "circle" else f"composite_{name}")


def grid(path: str, scheme: str) -> tuple[float, ...]:
    """The η swept for ``scheme`` on ``path``: :data:`FAIR_ETAS` and the paper's η."""
    ours = PAPER_ETA[path].get(scheme)
    return tuple(sorted(set(FAIR_ETAS) | ({ours} if ours is not None else set())))


def _stats(table: np.ndarray, eta: float) -> dict:
    """E_p's median, min and max, E_v's and E_c's medians over the seeds at ``eta``, and how
    many seeds diverged there."""
    rows = {m: next(v for v in by_value(table, "nn.eta", m) if v["value"] == eta) for m in ("Ep", "Ev", "Ec")}
    return {"Ep_median": rows["Ep"]["median"], "Ep_min": rows["Ep"]["min"], "Ep_max": rows["Ep"]["max"],
            "Ev_median": rows["Ev"]["median"], "Ec_median": rows["Ec"]["median"],
            "seeds_diverged": rows["Ep"]["diverged"]}


def _finite(d: dict) -> dict:
    """NaN (no seed ran to the end) as None, which JSON can hold."""
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()}


def summarise(table: np.ndarray, path: str, scheme: str) -> dict:
    """The fair-comparison entry of one sweep: the best η by the rule with its statistics
    (``best_eta`` None and no statistics when every η had a diverging seed), and the same
    statistics at the paper's η (``at_paper_eta``, prefilter schemes only)."""
    best = best_value(table, "nn.eta", "Ep")
    out: dict = {"best_eta": None, "Ep_median": None, "Ep_min": None, "Ep_max": None,
                 "Ev_median": None, "Ec_median": None, "seeds_diverged": None,
                 "etas": len(grid(path, scheme)), "seeds": len(FAIR_SEEDS)}
    if best is not None:
        out.update(best_eta=best["value"], **_stats(table, best["value"]))
    ours = PAPER_ETA[path].get(scheme)
    if ours is not None:
        out["at_paper_eta"] = _finite({"eta": ours, **_stats(table, ours)})
    return _finite(out)


def fair_comparison(diagrams: Path, out: Path, progress=None, log=sys.stdout,
                    engine: str = paper.ENGINE) -> dict:
    """``{path: {scheme: entry}}`` (:func:`summarise`), one batched sweep (grid × seeds) per
    scheme and path, cached under ``out/fair_<path>_<scheme>``."""
    result: dict = {}
    for path in FAIR_PATHS:
        result[path] = {}
        for scheme in FAIR_SCHEMES:
            table, _ = _run(diagram_of(diagrams, path, scheme),
                            [Axis("nn.eta", grid(path, scheme)), Axis("seed", FAIR_SEEDS)],
                            out / f"fair_{path}_{scheme}", progress, log, engine)
            result[path][scheme] = summarise(table, path, scheme)
    return result


def _num(v, fmt=".3g") -> str:
    return "–" if v is None else format(v, fmt)


def _better(a: dict, b: dict) -> bool | None:
    """Whether entry ``a``'s median E_p is below ``b``'s (None when either has none)."""
    if a.get("Ep_median") is None or b.get("Ep_median") is None:
        return None
    return a["Ep_median"] < b["Ep_median"]


def claims(fair: dict) -> list[str]:
    """One sentence per claim of the paper and path, with the numbers, whatever they say."""
    lines = []
    for path in FAIR_PATHS:
        f = fair[path]
        torque = f["torque"]
        for s in ("A", "B"):
            best = _better(f[s], torque)
            paper_side = f[s].get("at_paper_eta", {})
            at_paper = _better(paper_side, torque)
            lines.append(
                f"- {path}, prefilter Scheme {s} better than torque compensation (Section III): "
                f"at each one's best η {_verdict(best)} (E_p {_num(f[s]['Ep_median'])} at η = "
                f"{_num(f[s]['best_eta'])} against {_num(torque['Ep_median'])} at η = "
                f"{_num(torque['best_eta'])}); at the paper's η = {paper_side.get('eta')} "
                f"{_verdict(at_paper)} (E_p {_num(paper_side.get('Ep_median'))}"
                f"{_diverged(paper_side)} against the torque compensator's best).")
        b_over_a = _better(f["B"], f["A"])
        paper_b, paper_a = f["B"].get("at_paper_eta", {}), f["A"].get("at_paper_eta", {})
        lines.append(
            f"- {path}, Scheme B better than Scheme A (Section VI): at each one's best η "
            f"{_verdict(b_over_a)} (B {_num(f['B']['Ep_median'])} at η = {_num(f['B']['best_eta'])}, "
            f"A {_num(f['A']['Ep_median'])} at η = {_num(f['A']['best_eta'])}); at the paper's η "
            f"{_verdict(_better(paper_b, paper_a))} (B {_num(paper_b.get('Ep_median'))}{_diverged(paper_b)}, "
            f"A {_num(paper_a.get('Ep_median'))}{_diverged(paper_a)}).")
    return lines


def _verdict(holds: bool | None) -> str:
    return {True: "it holds", False: "it does not hold", None: "it cannot be judged"}[holds]


def _diverged(entry: dict) -> str:
    n = entry.get("seeds_diverged")
    return f", {n} of {len(FAIR_SEEDS)} seeds diverged" if n else ""


def markdown(fair: dict) -> str:
    """The diagnostics.md section: the table and a sentence on each claim."""
    lines = ["", "## Fair comparison: every scheme at its own best η", "",
             f"One rule for every scheme and path: over {len(FAIR_ETAS)} η a quarter decade apart "
             f"from 1e-3 to 1 (plus the paper's η), the η with the lowest median E_p over seeds "
             f"{FAIR_SEEDS[0]}–{FAIR_SEEDS[-1]} among those where no seed diverged; each scheme "
             "and path one batched sweep. E_p over the second period; min–max is the spread over "
             "the seeds. The torque compensator's η is in its own units (only the rule is shared).", "",
             "| path | scheme | best η | E_p median | E_p min–max | E_v median | E_c median | "
             "E_p median at the paper's η |", "|---|---|---|---|---|---|---|---|"]
    for path in FAIR_PATHS:
        for s in FAIR_SCHEMES:
            e = fair[path][s]
            p = e.get("at_paper_eta")
            at_paper = "–" if p is None else f"{_num(p['Ep_median'], '.4g')} (η = {p['eta']}{_diverged(p)})"
            spread = "–" if e["Ep_min"] is None else f"{_num(e['Ep_min'], '.4g')}–{_num(e['Ep_max'], '.4g')}"
            lines.append(f"| {path} | {s} | {_num(e['best_eta'], '.4g')} | {_num(e['Ep_median'], '.4g')} | "
                         f"{spread} | {_num(e['Ev_median'], '.4g')} | "
                         f"{_num(e['Ec_median'], '.4g')} | {at_paper} |")
    lines += ["", "The paper's claims, tested:", ""] + claims(fair)
    return "\n".join(lines) + "\n"


__all__ = ["FAIR_SCHEMES", "FAIR_PATHS", "FAIR_ETAS", "FAIR_SEEDS", "grid", "fair_comparison",
           "summarise", "claims", "markdown", "diagram_of"]
