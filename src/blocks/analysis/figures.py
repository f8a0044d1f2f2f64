"""PNG figures of `blocks analyze`: the linearised section's z-plane, and the helpers that
sections' figures share, drawn on matplotlib Figures with an Agg canvas (the process's pyplot
backend is never touched)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def figure(rows: int = 1, cols: int = 1, size=(6.4, 4.8)):
    """(Figure, axes as a rows × cols array); size in inches."""
    from ..core.results import new_figure

    fig = new_figure(figsize=size, layout="tight")  # constrained layout costs half the report time
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def unit_circle(ax) -> None:
    """The unit circle on a z-plane axis, with equal scales and labelled axes."""
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), color="0.6", lw=0.8, label="unit circle")
    ax.set_aspect("equal")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")
    ax.grid(alpha=0.3)


def save(fig, path: Path) -> Path:
    """Write ``fig`` as a PNG (110 dpi) to ``path``; returns the path."""
    fig.savefig(path, dpi=110)
    return path


def z_plane(eigenvalues, title: str, path: Path) -> Path:
    """Section 1: eigenvalues of the linearised one-step map with the unit circle."""
    fig, ax = figure()
    ax = ax[0, 0]
    unit_circle(ax)
    z = np.asarray(eigenvalues)
    ax.plot(z.real, z.imag, "x", color="C3", label=f"eigenvalues ({z.size})")
    ax.set_title(title)
    ax.legend(loc="lower left", fontsize=8)
    return save(fig, path)


def linearised_figures(result: dict, out: Path) -> list[Path]:
    """The linearised section's figure, ``eigenvalues.png`` in ``out``."""
    lin = result["linearised"]
    if "left_out" in lin:
        return []
    return [z_plane(lin["_plot"]["eigenvalues"], f"{result['diagram']}: one-step map at t = {lin['t']:g} s",
                    Path(out) / "eigenvalues.png")]


def bode(loop: dict, title: str, path: Path, *, size=(6.4, 5.2), dpi: int = 110) -> Path:
    """The loop transfer's Bode plot (``|L|`` in dB and its phase in degrees against ω in rad/s,
    up to the Nyquist frequency; one curve per element of a vector loop, the others closed),
    with the (smallest) gain and phase margins marked where they exist."""
    channels = loop["_plot"]["channels"]
    fig, ax = figure(2, 1, size)
    for i, ch in enumerate(channels):
        H = ch["response"]
        mag, phase = 20 * np.log10(np.abs(H)), np.degrees(np.unwrap(np.angle(H)))
        label = f"element {i}" if len(channels) > 1 else None
        ax[0, 0].semilogx(ch["omega"], mag, color=f"C{i}" if i else "C0", label=label)
        ax[1, 0].semilogx(ch["omega"], phase, color=f"C{i}" if i else "C0")
    phase = np.degrees(np.unwrap(np.angle(channels[0]["response"])))
    ax[0, 0].axhline(0.0, color="0.6", lw=0.8)
    ax[0, 0].set_ylabel("|L| (dB)")
    # the −180° line nearest the phase curve (a discrete loop's phase may wrap past it)
    ax[1, 0].axhline(-180.0 + 360.0 * np.round((np.median(phase) + 180.0) / 360.0), color="0.6", lw=0.8)
    ax[1, 0].set_ylabel("phase of L (°)")
    ax[1, 0].set_xlabel("ω (rad/s)")
    if loop["wc_phase"] is not None:
        ax[0, 0].axvline(loop["wc_phase"], color="C2", ls="--", lw=0.8,
                         label=f"PM {loop['phase_margin']:.3g}° at {loop['wc_phase']:.3g} rad/s")
        ax[1, 0].axvline(loop["wc_phase"], color="C2", ls="--", lw=0.8)
    if loop["wc_gain"] is not None:
        ax[0, 0].axvline(loop["wc_gain"], color="C3", ls=":", lw=0.8,
                         label=f"GM {loop['gain_margin_db']:.3g} dB at {loop['wc_gain']:.3g} rad/s")
        ax[1, 0].axvline(loop["wc_gain"], color="C3", ls=":", lw=0.8)
    for a in ax[:, 0]:
        a.grid(alpha=0.3, which="both")
    if loop["wc_phase"] is not None or loop["wc_gain"] is not None or len(channels) > 1:
        ax[0, 0].legend(loc="lower left", fontsize=8)
    ax[0, 0].set_title(title)
    fig.savefig(path, dpi=dpi)
    return path


def nyquist(loop: dict, title: str, path: Path) -> Path:
    """L(e^{jωT}) for 0 < ω ≤ π/T and its mirror image, with the critical point −1 and the
    unit circle (its crossing is the gain crossover); a vector loop's first element."""
    H = loop["_plot"]["response"]
    fig, ax = figure()
    ax = ax[0, 0]
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), color="0.7", lw=0.8, label="|L| = 1")
    ax.plot(H.real, H.imag, color="C0", label="L(e^{jωT}), ω > 0")
    ax.plot(H.real, -H.imag, color="C0", ls="--", lw=0.8, label="ω < 0")
    ax.plot([-1.0], [0.0], "+", color="C3", ms=12, mew=2, label="−1")
    # the region around −1 is what the margins are about: keep it in view when L is large
    span = max(2.0, min(np.abs(H).max(), 5.0) * 1.1)
    ax.set_xlim(-span, span)
    ax.set_ylim(-span, span)
    ax.set_aspect("equal")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title)
    return save(fig, path)


def step_responses(io: list[dict], title: str, path: Path) -> Path:
    """The step response of every stable --io pair against time (s)."""
    fig, ax = figure()
    ax = ax[0, 0]
    for entry in io:
        if "_plot" in entry:
            y = np.asarray(entry["_plot"]["y"]).reshape(-1, len(entry["_plot"]["t"]))
            for i, row in enumerate(y):
                ax.step(entry["_plot"]["t"], row, where="post",
                        label=f"{entry['input']} → {entry['output']}" + (f"[{i}]" if len(y) > 1 else ""))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("step response")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title)
    return save(fig, path)


def points_figures(result: dict, out: Path) -> list[Path]:
    """bode.png and nyquist.png of the loop (where its gain is not zero), step.png of the io
    pairs (where one is stable)."""
    files = []
    loop = result.get("loop")
    if loop is not None and not loop["zero_gain"]:
        where = f"{result['diagram']}: L at {loop['signal']}, t = {loop['t']:g} s"
        files += [bode(loop, where, Path(out) / "bode.png"),
                  nyquist(loop, where, Path(out) / "nyquist.png")]
    io = result.get("io") or []
    if any("_plot" in e for e in io):
        files.append(step_responses(io, f"{result['diagram']}: closed-loop steps", Path(out) / "step.png"))
    return files


__all__ = ["figure", "unit_circle", "save", "z_plane", "linearised_figures", "bode", "nyquist",
           "step_responses", "points_figures"]
