"""The ideal error dynamics of computed torque (eq. 5 / eq. 15), per joint, with python-control.

Continuous: ε̈ + K_D ε̇ + K_P ε = w (w: the unmodelled acceleration, rad/s²), states (ε, ε̇),
output ε (rad). Discrete: its ZOH discretisation at T (``control.c2d``), i.e. w held over the
sample. The sampled loop is different: there the double integrator q̈ = u is held at the
sample and u = −K_P ε − K_D ε̇ is computed from the sampled state, so its loop gain is
L(z) = [K_P K_D](zI − Φ)⁻¹Γ with (Φ, Γ) the ZOH double integrator. Every number below is a
python-control function of these systems.
"""
from __future__ import annotations

import functools

import numpy as np

from blocks.analysis.linearize import complex_pairs


def error_system(K_P: float, K_D: float):
    """Continuous ε̈ + K_D ε̇ + K_P ε = w as control.ss; K_P in 1/s², K_D in 1/s."""
    import control

    return control.ss([[0.0, 1.0], [-K_P, -K_D]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]],
                      states=["eps", "eps_dot"], inputs=["w"], outputs=["eps"])


@functools.lru_cache(maxsize=16)
def double_integrator(T: float):
    """q̈ = u held over the sample (ZOH at T s) with the full state (q, q̇) as output
    (cached: the learning-rate scans ask for it hundreds of times)."""
    import control

    return control.c2d(control.ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], np.eye(2),
                                  np.zeros((2, 1))), T, method="zoh")


def sampled_loop_gain(K_P: float, K_D: float, T: float):
    """Loop gain of PD on the sampled double integrator, L(z) = [K_P K_D](zI − Φ)⁻¹Γ."""
    return np.array([[K_P, K_D]]) * double_integrator(T)


def joint_error_dynamics(K_P: float, K_D: float, T: float) -> dict:
    """Numbers for one joint: poles (s and z), ω_n, ζ, step information, bandwidth, DC gain
    and stability margins; times in s, frequencies in rad/s, overshoot in %."""
    import control

    sys_c = error_system(K_P, K_D)
    sys_d = control.c2d(sys_c, T, method="zoh")
    wn, zeta, poles_s = control.damp(sys_c, doprint=False)
    _, _, poles_z = control.damp(sys_d, doprint=False)
    info_c = control.step_info(sys_c)
    info_d = control.step_info(sys_d)
    loop_c = control.tf([K_D, K_P], [1.0, 0.0, 0.0])     # PD on the double integrator
    gm_c, pm_c, _, _, wc_c, _ = control.stability_margins(loop_c)
    gm_d, pm_d, _, _, wc_d, _ = control.stability_margins(sampled_loop_gain(K_P, K_D, T))
    closed_sampled = control.feedback(sampled_loop_gain(K_P, K_D, T), 1)
    return {
        "K_P": float(K_P), "K_D": float(K_D), "T": float(T),
        "wn": float(wn[0]), "zeta": float(zeta[0]),
        "poles_s": complex_pairs(poles_s), "poles_z": complex_pairs(poles_z),
        "settling_time": float(info_c["SettlingTime"]),
        "overshoot": float(info_c["Overshoot"]),
        "rise_time": float(info_c["RiseTime"]),
        "settling_time_discrete": float(info_d["SettlingTime"]),
        "overshoot_discrete": float(info_d["Overshoot"]),
        "bandwidth": float(control.bandwidth(sys_c)),
        "dc_gain": float(control.dcgain(sys_c)),
        "dc_gain_discrete": float(control.dcgain(sys_d)),
        "phase_margin_deg": float(pm_c), "crossover": float(wc_c),
        "gain_margin": None if not np.isfinite(gm_c) else float(gm_c),
        "sampled_loop": {"phase_margin_deg": float(pm_d), "crossover": float(wc_d),
                         "poles_z": complex_pairs(control.poles(closed_sampled))},
    }


def error_dynamics(K_P, K_D, T: float) -> dict:
    """Per-joint :func:`joint_error_dynamics` for diagonal gains (vectors, 1/s² and 1/s).

    Returns {"joints": [...], plus the first joint's numbers at top level when all joints have
    the same gains (the paper's case)}.
    """
    K_P, K_D = np.atleast_1d(K_P).astype(float), np.atleast_1d(K_D).astype(float)
    joints = [joint_error_dynamics(kp, kd, T) for kp, kd in zip(K_P, K_D)]
    out = dict(joints[0])
    out["joints"] = joints
    out["same_gains"] = bool(np.all(K_P == K_P[0]) and np.all(K_D == K_D[0]))
    return out


def law_linearisation(diagram, ct: str, *, at=0.0, seed=None) -> dict:
    """Eq. 5 from the toolkit's analysis points: the ComputedTorque block ``ct`` linearised
    at the operating point ``at`` (s) of the diagram's run, from its references (q_r, q̇_r,
    q̈_r) to its torque τ = D̂(q)(q̈_r + K_D(q̇_r − q̇) + K_P(q_r − q)) + Ĥ. So ∂τ/∂q̈_r = D̂(q),
    ∂τ/∂q_r = D̂K_P and ∂τ/∂q̇_r = D̂K_D, and the law's gains are D̂⁻¹ of the last two: with a
    perfect model (q̈ = D̂⁻¹(τ − Ĥ)) they make the error dynamics ε̈ + K_D ε̇ + K_P ε = w.
    Returns the gains' diagonals (1/s², 1/s), the largest off-diagonal element relative to the
    diagonal (``coupling``: the law decouples the joints when it is round-off) and
    :func:`joint_error_dynamics` of each joint's gains."""
    from blocks.analysis.points import feedthrough

    refs = [f"{ct}.q_r", f"{ct}.qd_r", f"{ct}.qdd_r"]
    # τ is affine in the references: unit moves are exact and keep round-off to ~1e-16 of τ
    D = feedthrough(diagram, refs, [f"{ct}.tau"], at=at, seed=seed, step=1.0)
    mass = D[:, 6:9]
    K_P, K_D = np.linalg.solve(mass, D[:, 0:3]), np.linalg.solve(mass, D[:, 3:6])
    off = max(np.abs(K - np.diag(np.diag(K))).max() / np.abs(np.diag(K)).min() for K in (K_P, K_D))
    joints = [joint_error_dynamics(kp, kd, diagram.T) for kp, kd in zip(np.diag(K_P), np.diag(K_D))]
    return {"t": float(at), "points": refs + [f"{ct}.tau"], "K_P": np.diag(K_P).tolist(),
            "K_D": np.diag(K_D).tolist(), "coupling": float(off),
            "wn": [j["wn"] for j in joints], "zeta": [j["zeta"] for j in joints],
            "settling_time": [j["settling_time"] for j in joints]}


def gains_for(wn: float, zeta: float) -> tuple[float, float]:
    """K_P = ω_n² (1/s²), K_D = 2ζω_n (1/s): the gains whose error dynamics have this ω_n
    (rad/s) and ζ."""
    return wn * wn, 2.0 * zeta * wn


__all__ = ["error_system", "double_integrator", "sampled_loop_gain", "joint_error_dynamics",
           "error_dynamics", "gains_for", "law_linearisation"]
