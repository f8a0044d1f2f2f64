"""report.md, analysis.json and the figures of `blocks analyze`, from an analyze() result:
the linearised section's part here, each registered section's from its own functions
(:mod:`.sections`)."""
from __future__ import annotations

import json
from pathlib import Path

from .analyze import numbers_only
from .figures import linearised_figures
from .sections import present


def number(x, digits: int = 4) -> str:
    """x to `digits` significant digits; "–" for None (a figure not found), a string as it is."""
    if x is None:
        return "–"
    if isinstance(x, str):
        return x
    return f"{x:.{digits}g}"


def complex_text(pair) -> str:
    """A complex number given as [re, im] (:func:`~blocks.analysis.linearize.complex_pairs`)
    as text: ``-10`` when real, ``0.95 + 0.03j`` otherwise."""
    re, im = pair
    return f"{re:.6g}" if abs(im) < 1e-12 else f"{re:.6g} {'+' if im >= 0 else '−'} {abs(im):.4g}j"


def summary(result: dict) -> list[str]:
    """A few lines for the terminal."""
    lin = result["linearised"]
    lines = [f"{result['diagram']}: {lin['n_states']} states; one-step map at t = {lin['t']:g} s: "
             f"spectral radius {lin['spectral_radius']:.6g} ({lin['verdict']}"
             + ("" if lin["differentiable"] else "; not differentiable there, try --at") + ")"]
    for section in present(result):
        lines += section.summary(result)
    return lines


def markdown(result: dict) -> str:
    """report.md's text: the linearised section, then each registered section's."""
    lin = result["linearised"]
    out = [f"# Linear analysis of `{result['diagram']}`", "",
           f"T = {result['T']:g} s, seed {result['seed']}. Every pole, ζ, ω_n, step measure and "
           "margin below comes from python-control (`damp`, `step_info`, `stability_margins`, "
           "`c2d`, `linearize`, `poles`).", ""]
    if "row" in result:  # one row of a diagram with per-row parameters (analyze_rows)
        given = ", ".join(f"`{k}` = {v}" for k, v in result["per_row"].items())
        out += [f"Batch row {result['row']} of the diagram, its configuration alone: {given}.", ""]
    out += ["## 1. The linearised one-step map", "",
            f"Operating point: the scheduler's state at t = {lin['t']:g} s ({lin['n_states']} states). "
            f"`control.linearize` of `blocks.to_control(diagram)` there has spectral radius "
            f"**{lin['spectral_radius']:.6g}**: the linearisation is **{lin['verdict']}** "
            "(|λ| within 1e-6 of 1 counts as marginal: python-control differences with a step of 1e-6). "
            f"Against central differences of the scheduler's one-step map it differs by at most "
            f"{lin['central_difference_mismatch']:.3g} (relative)"
            + ("." if lin["differentiable"] else
               f": **the map is not differentiable here** (worst column {lin['least_smooth_state']}; "
               "e.g. friction's sgn(q̇) with a joint at rest, or a 0/1 flag), so these eigenvalues "
               "describe a jump, not a linearisation; choose another time with `--at`.")
            + " Flags (`primed` states) are left out of that comparison. Figure: `eigenvalues.png`.", ""]
    for section in present(result):
        out += section.report(result)
    return "\n".join(out) + "\n"


def write(result: dict, out: Path) -> list[Path]:
    """report.md, analysis.json and the figures into ``out``; returns the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "analysis.json").write_text(json.dumps(numbers_only(result), indent=1) + "\n")
    (out / "report.md").write_text(markdown(result))
    files = [out / "report.md", out / "analysis.json"] + linearised_figures(result, out)
    for section in present(result):
        files += section.figures(result, out)
    return files


__all__ = ["write", "markdown", "summary", "number", "complex_text"]
