"""report.md, analysis.json and the figures of `blocks analyze`, from an analyze() result:
the linearised section's part here, each registered section's from its own functions
(:mod:`.sections`)."""
from __future__ import annotations

import json
from pathlib import Path

from .analyze import numbers_only
from .figures import linearised_figures, points_figures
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


def _margin(value, unit: str, at) -> str:
    if value is None or value == float("inf"):
        return "∞ (no crossover)"
    return f"{value:.4g}{unit} at {number(at)} rad/s"


def poles_table(poles: list[dict]) -> list[str]:
    """A markdown table of poles (:func:`~blocks.analysis.points.damping`)."""
    out = ["| pole z | ω_n (rad/s) | ζ | time constant (s) |", "|---|---|---|---|"]
    for p in poles:
        if p["wn"] is None or p["wn"] == float("inf"):
            out.append(f"| {complex_text(p['z'])} | – (z = 0: a delay) | – | – |")
        else:
            out.append(f"| {complex_text(p['z'])} | {p['wn']:.4g} | {number(p['zeta'])} | "
                       f"{number(p['time_constant'])} |")
    return out


def _nonlinear_lines(loop: dict) -> list[str]:
    out = []
    for b in loop["nonlinear"]:
        if b["type"] == "Saturation":
            values = ", ".join(f"{u:.4g}" for u in b["input"])
            if b["state"] == "linear":
                out.append(f"- `{b['block']}` (Saturation) is in its linear range here (input "
                           f"{values}, within its bounds): gain 1.")
            else:
                out.append(f"- `{b['block']}` (Saturation) is **saturated** here (input {values}: "
                           f"{', '.join(b['elements'])}): its gain is zero, nothing passes it.")
        else:
            out.append(f"- `{b['block']}` ({b['type']}) is nonlinear: linearised about the "
                       "operating point.")
    return out


def loop_report(result: dict) -> list[str]:
    """report.md's part on the loop at --loop: margins, crossovers, closed-loop poles."""
    loop = result["loop"]
    s = loop["signal"]
    out = [f"## The loop at `{s}`", "",
           f"Loop transfer L(z) at `{s}` with the loop opened there, about the operating point "
           f"at t = {loop['t']:g} s ({loop['n_states']} states), signed so that the closed loop "
           f"is `control.feedback(L, 1)` (negative feedback). Frequencies in rad/s, up to the "
           f"Nyquist frequency π/T = {loop['nyquist_frequency']:.4g} rad/s.", ""]
    nonlinear = _nonlinear_lines(loop)
    if nonlinear:
        out += ["Nonlinear blocks at the operating point:", ""] + nonlinear + [""]
    if loop["zero_gain"]:
        out += [f"**The loop gain at `{s}` is zero at this operating point**: no signal goes "
                "round the loop (a saturated block cuts it), so there is no crossover and no "
                "margin, and the poles below are those of the open loop. Choose another time "
                "with `--at` to analyse the loop where it is closed.", ""]
    else:
        out += ["| | value |", "|---|---|",
                f"| gain margin | {_margin(loop['gain_margin'], '', loop['wc_gain'])}"
                + (f" ({loop['gain_margin_db']:.4g} dB)" if loop["wc_gain"] is not None else "") + " |",
                f"| phase margin | {_margin(loop['phase_margin'], '°', loop['wc_phase'])} |",
                "| stability margin min abs(1 + L) | " + (
                    f"{loop['stability_margin']:.4g} at {number(loop['w_stability_margin'])} rad/s"
                    if loop["w_stability_margin"] is not None else "– (python-control finds none)") + " |",
                "", "The gain margin is read where the phase crosses −180° (phase crossover), "
                "the phase margin where |L| = 1 (gain crossover)"
                + (f"; a vector signal's are the smallest over its {loop['width']} elements, each "
                   "with the others' loops closed (analysis.json: `channels`)" if loop["width"] > 1 else "")
                + ". Figures: `bode.png`, `nyquist.png`.", ""]
        n = loop["open_loop_unstable_poles"]
        if n:
            out += [f"L itself has {n} pole{'s' if n > 1 else ''} outside the unit circle (the "
                    "open loop is unstable): the closed loop is stable only where the Nyquist "
                    f"plot encircles −1 {n} time{'s' if n > 1 else ''} counter-clockwise, and a "
                    "gain margin below 1 is how far the gain may fall before it is not.", ""]
    out += [f"Closed loop: **{loop['verdict']}**. Its poles (`control.damp`; s = ln z / T):", ""]
    out += poles_table(loop["closed_loop_poles"]) + [""]
    return out


def io_report(result: dict) -> list[str]:
    """report.md's part on the --io pairs: each closed-loop transfer's step measures."""
    out = ["## Closed-loop transfers", "",
           "From an additive perturbation at the input signal to the output signal, the loop "
           "closed, at the same operating point. Step measures from `control.step_info` (rise "
           "10–90 %, settling to 2 %, times in s, overshoot in % of the final value).", "",
           "| input → output | stable | DC gain | rise time | settling time | overshoot | peak |",
           "|---|---|---|---|---|---|---|"]
    for e in result["io"]:
        info = e["step_info"]
        if isinstance(info, dict):
            out.append(f"| `{e['input']}` → `{e['output']}` | yes | {number(e['dc_gain'])} | "
                       f"{number(info['RiseTime'])} | {number(info['SettlingTime'])} | "
                       f"{number(info['Overshoot'])} | {number(info['Peak'])} |")
        else:
            out.append(f"| `{e['input']}` → `{e['output']}` | {e['verdict']} | "
                       + ("– | – | – | – | – |" if info is None else "see analysis.json | | | | |"))
    out += ["", "Settling to 2 % of a final value of zero is not defined (– there). "
            "Each pair's poles are in analysis.json; they are the closed loop's above. "
            "Figure: `step.png`.", ""] if result["io"] else []
    return out


def summary(result: dict) -> list[str]:
    """A few lines for the terminal."""
    lin = result["linearised"]
    lines = [f"{result['diagram']}: one-step map left out: {lin['left_out']}" if "left_out" in lin else
             f"{result['diagram']}: {lin['n_states']} states; one-step map at t = {lin['t']:g} s: "
             f"spectral radius {lin['spectral_radius']:.6g} ({lin['verdict']}"
             + ("" if lin["differentiable"] else "; not differentiable there, try --at") + ")"]
    if "loop" in result:
        loop = result["loop"]
        lines.append(f"loop at {loop['signal']}: " + (
            "zero loop gain at this operating point (a saturated block)" if loop["zero_gain"] else
            f"gain margin {_margin(loop['gain_margin'], '', loop['wc_gain'])}, phase margin "
            f"{_margin(loop['phase_margin'], '°', loop['wc_phase'])}") + f"; closed loop {loop['verdict']}")
    for e in result.get("io", []):
        info = e["step_info"]
        lines.append(f"{e['input']} -> {e['output']}: " + (
            f"rise {number(info['RiseTime'])} s, settling {number(info['SettlingTime'])} s, "
            f"overshoot {number(info['Overshoot'])} %" if isinstance(info, dict) else e["verdict"]))
    for section in present(result):
        lines += section.summary(result)
    return lines


def _linearised_text(lin: dict) -> str:
    """Section 1's paragraph: the one-step map's spectrum, or why it is left out."""
    if "left_out" in lin:
        return f"Left out: {lin['left_out']}."
    return (f"Operating point: the scheduler's state at t = {lin['t']:g} s ({lin['n_states']} states). "
            f"`control.linearize` of `blocks.to_control(diagram)` there has spectral radius "
            f"**{lin['spectral_radius']:.6g}**: the linearisation is **{lin['verdict']}** "
            "(|λ| within 1e-6 of 1 counts as marginal: python-control differences with a step of 1e-6). "
            f"Against central differences of the scheduler's one-step map it differs by at most "
            f"{lin['central_difference_mismatch']:.3g} (relative)"
            + ("." if lin["differentiable"] else
               f": **the map is not differentiable here** (worst column {lin['least_smooth_state']}; "
               "e.g. friction's sgn(q̇) with a joint at rest, or a 0/1 flag), so these eigenvalues "
               "describe a jump, not a linearisation; choose another time with `--at`.")
            + " Flags (`primed` states) are left out of that comparison. Figure: `eigenvalues.png`.")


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
    out += ["## 1. The linearised one-step map", "", _linearised_text(lin), ""]
    if "loop" in result:
        out += loop_report(result)
    if "io" in result:
        out += io_report(result)
    for section in present(result):
        out += section.report(result)
    return "\n".join(out) + "\n"


def write(result: dict, out: Path) -> list[Path]:
    """report.md, analysis.json and the figures into ``out``; returns the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "analysis.json").write_text(json.dumps(numbers_only(result), indent=1) + "\n")
    (out / "report.md").write_text(markdown(result))
    files = [out / "report.md", out / "analysis.json"] + linearised_figures(result, out) \
        + points_figures(result, out)
    for section in present(result):
        files += section.figures(result, out)
    return files


__all__ = ["write", "markdown", "summary", "number", "complex_text", "poles_table", "loop_report",
           "io_report"]
