"""Figures of Jung & Hsia: 1-3 (the block diagrams of Schemes A-C, SVG, drawn from the diagram
files that run) and 4-6 (from recorded results, matplotlib PNG)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from blocks.core.results import Results, new_figure


#: Figures 1-3: the scheme each draws
BLOCK_DIAGRAMS = {"fig1": "scheme_a", "fig2": "scheme_b", "fig3": "scheme_c"}


def block_diagrams(diagrams: Path, out: Path) -> list[Path]:
    """fig1.svg, fig2.svg, fig3.svg in ``out``: ``blocks draw`` of scheme_a/b/c.yaml."""
    from blocks.draw import draw
    from blocks.io import load_diagram

    return [draw(load_diagram(Path(diagrams) / f"{scheme}.yaml"), Path(out) / f"{fig}.svg")
            for fig, scheme in BLOCK_DIAGRAMS.items()]


def fig4_circle(results: dict[str, Results], path: Path) -> Path:
    """End-point tracking of the circle in the y-z plane, Schemes A and B (two cycles)."""
    fig = new_figure(figsize=(10, 5))
    axes = fig.subplots(1, 2)
    for ax, (label, res) in zip(axes, results.items()):
        xd, x = res.row("traj.x_d"), res.row("wrist.x")
        ax.plot(xd[:, 1], xd[:, 2], "k--", lw=1.2, label="desired")
        ax.plot(x[:, 1], x[:, 2], lw=1.0, label="actual (2 cycles)")
        ax.plot(x[0, 1], x[0, 2], "o", ms=4, color="C1", label="start")
        ax.set_title(f"({'ab'[list(results).index(label)]}) Scheme {label}")
        ax.set_xlabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("z (m)")
    axes[0].legend(loc="lower left", fontsize="small")
    fig.suptitle("Fig. 4: end-point tracking of the circular trajectory")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def fig5_joint_errors(results: dict[str, Results], path: Path) -> Path:
    """Joint position and velocity errors e_p = q_d − q, e_v = q̇_d − q̇ over two cycles, A vs B."""
    fig = new_figure(figsize=(11, 6))
    axes = fig.subplots(2, len(results), sharex=True, sharey="row", squeeze=False)
    for col, (label, res) in enumerate(results.items()):
        for row, (sig, name, unit) in enumerate((("e_p.y", "e_p", "rad"), ("e_v.y", "e_v", "rad/s"))):
            ax = axes[row, col]
            e = res.row(sig)
            for j in range(e.shape[1]):
                ax.plot(res.t, e[:, j], lw=0.9, label=f"joint {j + 1}")
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(f"{name} ({unit})")
            if row == 0:
                ax.set_title(f"Scheme {label}")
            if row == 1:
                ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize="small")
    for ax in axes[0]:  # the first samples of Scheme A are large; show the converged scale
        ax.set_ylim(*_robust_limits([r.row("e_p.y") for r in results.values()]))
    for ax in axes[1]:
        ax.set_ylim(*_robust_limits([r.row("e_v.y") for r in results.values()]))
    fig.suptitle("Fig. 5: joint tracking errors on the circle (2 cycles)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def _robust_limits(arrays, skip: int = 40) -> tuple[float, float]:
    """y-limits that show the behaviour after the first ``skip`` samples (0.2 s)."""
    vals = np.concatenate([a[skip:].ravel() for a in arrays])
    lim = 1.2 * float(np.max(np.abs(vals))) if vals.size else 1.0
    return -lim, lim


def fig6_composite(res: Results, path: Path, label: str = "B") -> Path:
    """Composite trajectory: end-point tracking (y-z) and joint errors, Scheme B."""
    fig = new_figure(figsize=(11, 5))
    ax = fig.add_subplot(1, 2, 1)
    xd, x = res.row("traj.x_d"), res.row("wrist.x")
    ax.plot(xd[:, 1], xd[:, 2], "k--", lw=1.2, label="desired")
    ax.plot(x[:, 1], x[:, 2], lw=1.0, label="actual (2 cycles)")
    ax.set_xlabel("y (m)")
    ax.set_ylabel("z (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title(f"(a) end-point tracking, Scheme {label}")
    ax2 = fig.add_subplot(1, 2, 2)
    e = res.row("e_p.y")
    for j in range(e.shape[1]):
        ax2.plot(res.t, e[:, j], lw=0.9, label=f"joint {j + 1}")
    ax2.set_ylim(*_robust_limits([e]))
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("e_p = q_d − q (rad)")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize="small")
    ax2.set_title("(b) joint position errors")
    fig.suptitle("Fig. 6: composite trajectory, Scheme B")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
