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
    return [z_plane(lin["_plot"]["eigenvalues"], f"{result['diagram']}: one-step map at t = {lin['t']:g} s",
                    Path(out) / "eigenvalues.png")]


__all__ = ["figure", "unit_circle", "save", "z_plane", "linearised_figures"]
