"""The learning loop of the NN prefilter and its η limit (paper eq. 15-18).

Linear model of one output-layer learning step coupled to the sampled error dynamics, per
joint. Assumptions (each a simplification of the real loop, stated in the report):

1. Only the output layer W2 learns; the hidden activations are frozen, so the output moves by
   Δφ = η ρ g + α Δφ_prev with ρ = ‖[h; 1]‖² (hidden outputs and the bias input), taken as
   the mean over one period of the trajectory with the diagram's initial hidden weights.
2. The plant is the computed-torque loop with a perfect model except for a constant
   unmodelled acceleration δ: over each sample ε̈ = a[k] = δ − K_P ε[k] − K_D ε̇[k] − Ψ[k]
   is held (the torque hold), with Ψ = φ_a + K_D φ_d + K_P φ_p (eq. 10; for Scheme C
   φ_a = Δφ_d / T, eq. 19), and the plant's q̈ output at k+1 is that held value.
3. The output error is g = d·(rᵀℰ), ℰ = (ε, ε̇, ε̈): residual g = Jℰ, d = U = (1/K_P, 1/K_D, 1),
   r = V = (K_P, K_D, 1); literal g = Jᵀℰ, d = Vᵀ, r = U (J = U·V, eq. 17). So φ moves along d
   only, φ = φ0 + c·d, and the loop sees c through Ψ = (V·d) c.

State per joint z = (ε, ε̇, ε̈_measured, c, Δc), input δ, output ε. The model's spectral
radius against η gives the predicted largest stable η. V·d = 3 for the residual form and
K_P² + K_D² + 1 for the literal one, which is the whole story of the paper's η.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from blocks.core.params import positive_vector
from .error_dynamics import double_integrator

FORMS = ("residual", "literal")


@dataclass(frozen=True)
class LearningSetup:
    """What the linear model needs from a diagram: gains (per joint), T (s), α, ρ, outputs."""

    K_P: np.ndarray
    K_D: np.ndarray
    T: float
    alpha: float
    rho: float
    phi: str = "pda"          # 'pda' (Schemes A, B) or 'pd' (Scheme C, φ_a by a Differencer)


def directions(K_P: float, K_D: float, form: str, phi: str = "pda") -> tuple[np.ndarray, np.ndarray]:
    """(d, r) with g = d·(rᵀℰ) for one joint (eq. 16-17 with J = U·V)."""
    U = np.array([1.0 / K_P, 1.0 / K_D, 1.0])
    V = np.array([K_P, K_D, 1.0])
    if phi == "pd":
        U, V = U[:2], V[:2]
    if form == "residual":
        return U, V
    if form == "literal":
        return V, U
    raise ValueError(f"form must be one of {FORMS}, got {form!r}")


def joint_model(K_P: float, K_D: float, T: float, eta: float, alpha: float, rho: float,
                form: str, phi: str = "pda"):
    """The per-joint learning-loop model as a discrete control.ss (dt = T), input δ (rad/s²),
    output ε (rad)."""
    import control

    d, r = directions(K_P, K_D, form, phi)
    plant = double_integrator(T)
    Phi, Gam = plant.A, plant.B[:, 0]
    r_full = np.zeros(3)
    r_full[: len(r)] = r                               # Scheme C does not read ε̈
    V = np.array([K_P, K_D, 1.0])[: len(d)]
    gain_c = float(V @ d)                              # Ψ per unit of c
    gain_dc = float(d[1] / T) if phi == "pd" else 0.0  # Scheme C: φ_a = Δφ_d / T
    beta = eta * rho
    # z = (ε, ε̇, ε̈m, c, Δc) -> z⁺, one tick of the block order: learn, forward, torque, plant
    n = 5
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    # Δc⁺ = β rᵀ(ε, ε̇, ε̈m) + α Δc;  c⁺ = c + Δc⁺
    dc_row = np.concatenate([beta * r_full, [0.0, alpha]])
    c_row = dc_row + np.array([0, 0, 0, 1.0, 0])
    # a = δ − K_P ε − K_D ε̇ − (gain_c c⁺ + gain_dc Δc⁺)
    a_row = -np.array([K_P, K_D, 0, 0, 0]) - gain_c * c_row - gain_dc * dc_row
    A[0] = np.array([Phi[0, 0], Phi[0, 1], 0, 0, 0]) + Gam[0] * a_row
    A[1] = np.array([Phi[1, 0], Phi[1, 1], 0, 0, 0]) + Gam[1] * a_row
    A[2] = a_row
    A[3] = c_row
    A[4] = dc_row
    B[0, 0], B[1, 0], B[2, 0] = Gam[0], Gam[1], 1.0
    C = np.array([[1.0, 0, 0, 0, 0]])
    return control.ss(A, B, C, 0.0, T, states=["eps", "eps_dot", "eps_ddot_meas", "c", "dc"],
                      inputs=["delta"], outputs=["eps"])


def spectral_radius(setup: LearningSetup, eta: float, form: str) -> float:
    """Largest ``|pole|`` over the joints of the learning-loop model at learning rate η."""
    import control

    joints = set(zip(setup.K_P.tolist(), setup.K_D.tolist()))  # equal gains: one model
    return max(float(np.max(np.abs(control.poles(joint_model(kp, kd, setup.T, eta, setup.alpha,
                                                                setup.rho, form, setup.phi)))))
               for kp, kd in joints)


def predicted_edge(setup: LearningSetup, form: str, *, lo: float = 1e-8, hi: float = 1e3,
                   grid: int = 45, steps: int = 40) -> float:
    """Smallest η at which the model's spectral radius reaches 1 (the predicted largest stable
    η): a log-spaced scan for the first crossing, then bisection on it."""
    etas = np.geomspace(lo, hi, grid)
    above = [spectral_radius(setup, e, form) >= 1.0 for e in etas]
    if not any(above):
        return float("inf")
    i = above.index(True)
    if i == 0:
        return float(lo)
    a, b = etas[i - 1], etas[i]
    for _ in range(steps):
        m = np.sqrt(a * b)
        a, b = (m, b) if spectral_radius(setup, m, form) < 1.0 else (a, m)
    return float(np.sqrt(a * b))


def hidden_magnitude(diagram, nn_name: str, traj_name: str, seed: int | None = None) -> dict:
    """ρ = ‖[h; 1]‖² over one period of the trajectory with the diagram's initial W1 (drawn
    with ``seed``, default the diagram's): mean, min and max."""
    from ..nn.network import forward
    from blocks.analysis.export import Layout, initial_state

    blk = diagram.blocks[nn_name]
    x0 = initial_state(diagram, seed=seed)
    sl = Layout.of(diagram).state_slices()[f"{nn_name}.W1"]
    W1 = x0[sl].reshape(1, *blk.shape.w1_shape)
    src = diagram.blocks[traj_name]
    from .arm_loop import trajectory_period

    period = trajectory_period(diagram, traj_name)
    t = np.arange(int(round(period / diagram.T))) * diagram.T
    traj = src.trajectory(t)
    x = np.concatenate([traj.q, traj.qd, traj.qdd], axis=1)
    scale = None if blk.input_scale is None else np.broadcast_to(
        np.asarray(blk.input_scale, float), (x.shape[1],))
    W1b = np.repeat(W1, len(x), axis=0)
    W2b = np.zeros((len(x),) + blk.shape.w2_shape)
    _, h = forward(W1b, W2b, x, blk.activation, scale)
    rho = 1.0 + np.sum(h * h, axis=1)
    return {"mean": float(rho.mean()), "min": float(rho.min()), "max": float(rho.max())}


def learning_parts(diagram) -> tuple[str, str] | None:
    """(NNPrefilter block, trajectory source) of the diagram by name, None without either."""
    nn = next((b for b, blk in diagram.blocks.items() if blk.type_label() == "NNPrefilter"), None)
    traj = next((b for b, blk in diagram.blocks.items()
                 if hasattr(blk, "trajectory") and "q_d" in blk.output_ports), None)
    return None if nn is None or traj is None else (nn, traj)


def setup_from(diagram, seed: int | None = None) -> tuple[LearningSetup, str, str] | None:
    """The model's inputs from a diagram with an NNPrefilter (and a trajectory source); the
    initial weights drawn with ``seed`` (default: the diagram's)."""
    found = learning_parts(diagram)
    if found is None:
        return None
    nn, traj = found
    blk = diagram.blocks[nn]
    alpha = float(np.max(np.atleast_1d(blk.alpha)))
    rho = hidden_magnitude(diagram, nn, traj, seed)["mean"]
    setup = LearningSetup(positive_vector(blk, "K_P", blk.joints), positive_vector(blk, "K_D", blk.joints),
                          diagram.T, alpha, rho, blk.phi)
    return setup, nn, traj


__all__ = ["FORMS", "LearningSetup", "directions", "joint_model", "spectral_radius",
           "predicted_edge", "hidden_magnitude", "learning_parts", "setup_from"]
