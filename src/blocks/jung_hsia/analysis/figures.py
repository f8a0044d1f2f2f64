"""PNG figures of the paper's sections of `blocks analyze` (sections 2-5), drawn with the
toolkit's figure helpers (:mod:`blocks.analysis.figures`: Agg canvases, pyplot untouched)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from blocks.analysis.figures import figure, save, unit_circle


def error_step_bode(K_P: float, K_D: float, T: float, path_step: Path, path_bode: Path) -> list[Path]:
    """Section 2: step response and Bode plot of eq. 5, continuous against its ZOH discretisation."""
    import control

    from .error_dynamics import error_system

    sys_c = error_system(K_P, K_D)
    sys_d = control.c2d(sys_c, T, method="zoh")
    t = np.arange(int(round(1.2 / T))) * T
    yc = control.step_response(sys_c, t).outputs
    yd = control.step_response(sys_d, t).outputs
    fig, ax = figure()
    ax = ax[0, 0]
    ax.plot(t, yc, label="continuous (eq. 5)")
    ax.step(t, yd, where="post", ls="--", label=f"ZOH at T = {T:g} s")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("ε (rad) for a unit step of w (rad/s²)")
    ax.set_title(f"Error dynamics, K_P = {K_P:g}, K_D = {K_D:g}")
    ax.legend()
    ax.grid(alpha=0.3)
    save(fig, path_step)

    w = np.geomspace(0.1, 0.99 * np.pi / T, 400)
    fig, axes = figure(2, 1, size=(6.4, 6.0))
    ax1, ax2 = axes[:, 0]
    for sys, label, style in ((sys_c, "continuous", "-"), (sys_d, f"ZOH, T = {T:g} s", "--")):
        resp = control.frequency_response(sys, w)
        ax1.loglog(w, np.abs(resp.complex.ravel()), style, label=label)
        ax2.semilogx(w, np.degrees(np.unwrap(np.angle(resp.complex.ravel()))), style, label=label)
    ax1.set_ylabel("|ε/w| (rad per rad/s²)")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("ω (rad/s)")
    for a in (ax1, ax2):
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8)
    ax1.set_title("Bode plot of eq. 5")
    save(fig, path_bode)
    return [path_step, path_bode]


def hold_eigenvalues(rows: list[dict], path: Path) -> Path:
    """Section 3: eigenvalues of the perfect-model loop for T, T/2, T/4 against the ZOH poles."""
    fig, ax = figure(1, 2, size=(10, 4.2))
    for i, r in enumerate(rows):
        z, zi = np.asarray(r["_eig"]), np.asarray(r["_ideal"])
        ax[0, 0].plot(z.real, z.imag, "x", color=f"C{i}", label=f"loop, T = {r['T']:g} s")
        ax[0, 0].plot(zi.real, zi.imag, "o", mfc="none", color=f"C{i}", label=f"ZOH eq. 5, T = {r['T']:g} s")
    ax[0, 0].set_xlabel("Re z")
    ax[0, 0].set_ylabel("Im z")
    ax[0, 0].legend(fontsize=7)
    ax[0, 0].grid(alpha=0.3)
    ax[0, 0].set_title("Perfect-model loop (torque held) vs ZOH error dynamics")
    T = [r["T"] for r in rows]
    ax[0, 1].loglog(T, [r["matrix_gap"] for r in rows], "o-", label="max |A_loop − A_ZOH|")
    ax[0, 1].loglog(T, [r["eigenvalue_gap"] for r in rows], "s-", label="max |λ_loop − λ_ZOH|")
    ax[0, 1].set_xlabel("T (s)")
    ax[0, 1].legend(fontsize=8)
    ax[0, 1].grid(alpha=0.3, which="both")
    ax[0, 1].set_title("The gap shrinks with T")
    return save(fig, path)


def path_eigenvalues(plot: dict, ideal_z: float, path: Path) -> Path:
    """Section 4: eigenvalue magnitudes of the CT loop along the path against the ideal z-pole."""
    fig, ax = figure(1, 2, size=(10, 4.2))
    t = plot["t"]
    mags = np.array([np.sort(np.abs(e))[::-1][:6] for e in plot["eigenvalues"]])
    for j in range(mags.shape[1]):
        ax[0, 0].plot(t, mags[:, j], ".", ms=3, color="C0")
    ax[0, 0].axhline(ideal_z, color="C3", ls="--", label=f"ideal z-pole e^(−10T) = {ideal_z:.4f}")
    bad = plot["non_smooth"]
    if bad.any():
        ax[0, 0].plot(t[bad], mags[bad, 0], "x", color="k", label="friction sgn jump (left out)")
    ax[0, 0].set_xlabel("t along the path (s)")
    ax[0, 0].set_ylabel("|λ| of the one-step map")
    ax[0, 0].legend(fontsize=8)
    ax[0, 0].grid(alpha=0.3)
    unit_circle(ax[0, 1])
    for e, b in zip(plot["eigenvalues"], bad):
        if not b:
            ax[0, 1].plot(np.real(e), np.imag(e), ".", ms=2, color="C0")
    ax[0, 1].plot([ideal_z], [0], "o", mfc="none", color="C3")
    ax[0, 1].set_xlim(0.85, 1.05)
    ax[0, 1].set_ylim(-0.1, 0.1)
    ax[0, 1].set_title("eigenvalues along the path (zoom)")
    return save(fig, path)


def payload_radius(payload: dict, path: Path) -> Path:
    """Section 4: largest spectral radius along the path against payload mass."""
    fig, ax = figure()
    ax = ax[0, 0]
    ax.plot(payload["payload_mass"], payload["spectral_radius"], "o-")
    ax.axhline(1.0, color="C3", ls="--", label="stability limit")
    if payload.get("first_unstable_mass") is not None:
        ax.axvline(payload["first_unstable_mass"], color="k", ls=":", label="CT alone unstable")
    ax.set_xlabel("payload mass (kg)")
    ax.set_ylabel("max spectral radius along the path")
    ax.set_title("Computed torque alone against payload")
    ax.legend()
    ax.grid(alpha=0.3)
    return save(fig, path)


def eta_limit(eta: dict, path: Path) -> Path:
    """Section 5: predicted spectral radius against η, both forms, measured edges marked."""
    fig, ax = figure(size=(7, 4.8))
    ax = ax[0, 0]
    etas = eta["_plot"]["etas"]
    for i, form in enumerate(("residual", "literal")):
        ax.loglog(etas, eta["_plot"]["curves"][form], color=f"C{i}", label=f"{form}: model")
        m = eta[form].get("measured")
        if m is not None and np.isfinite(m):
            ax.axvline(m, color=f"C{i}", ls=":", label=f"{form}: measured edge {m:.3g}")
    ax.axhline(1.0, color="0.4", lw=0.8)
    if etas[0] <= eta["diagram_eta"] <= etas[-1]:
        ax.axvline(eta["diagram_eta"], color="k", ls="--", label=f"diagram η = {eta['diagram_eta']:g}")
    else:  # η ≤ 0 has no place on a log axis, and 1e300 would stretch it to nothing
        ax.plot([], [], color="k", ls="--", label=f"diagram η = {eta['diagram_eta']:g} (off this axis)")
    ax.set_xlabel("η")
    ax.set_ylabel("spectral radius of the learning-loop model")
    ax.set_title("Learning loop: predicted stability against η")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return save(fig, path)


def error_dynamics_figures(result: dict, out: Path) -> list[Path]:
    """Section 2's figures: error_step.png and error_bode.png in ``out``."""
    e = result["error_dynamics"]
    return error_step_bode(e["K_P"], e["K_D"], e["T"], Path(out) / "error_step.png",
                           Path(out) / "error_bode.png")


def sampled_loop_figures(result: dict, out: Path) -> list[Path]:
    """Section 3's figure: torque_hold.png in ``out``."""
    return [hold_eigenvalues(result["sampled_loop"]["_plot"]["rows"], Path(out) / "torque_hold.png")]


def arm_loop_figures(result: dict, out: Path) -> list[Path]:
    """Section 4's figures: arm_loop_path.png and payload.png in ``out``."""
    arm = result["arm_loop"]
    return [path_eigenvalues(arm["_plot"], arm["ideal_pole_z"], Path(out) / "arm_loop_path.png"),
            payload_radius(result["payload"], Path(out) / "payload.png")]


def eta_limit_figures(result: dict, out: Path) -> list[Path]:
    """Section 5's figure: eta_limit.png in ``out``."""
    return [eta_limit(result["eta_limit"], Path(out) / "eta_limit.png")]


__all__ = ["error_step_bode", "hold_eigenvalues", "path_eigenvalues", "payload_radius", "eta_limit",
           "error_dynamics_figures", "sampled_loop_figures", "arm_loop_figures", "eta_limit_figures"]
