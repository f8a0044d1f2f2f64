"""The torque-level NN compensator the paper argues against (Ishiguro et al., its ref. [4]).

The network is the prefilter's (same inputs q_d, q̇_d, q̈_d, 6 tanh hidden units, linear
output, biases, eq. 18 with momentum), but its n outputs are joint torques τ_NN (N·m) added to
the computed-torque law's output: τ = D̂(q)u + Ĥ(q, q̇) + τ_NN with u = q̈_d + K_D ε̇ + K_P ε.

Its training signal, from the same tracking error. With eq. 1-3 and q_r = q_d,

    D q̈ + H + F = D̂ u + Ĥ + τ_NN   ⇒   s ≡ ε̈ + K_D ε̇ + K_P ε = δ − D̂(q)⁻¹ τ_NN,

δ = D̂⁻¹(ΔD q̈ + ΔH + F) as in eq. 4. So τ_NN enters the error equation as D̂⁻¹τ_NN where
Scheme B's outputs enter as Ψ_B = φ_a + K_D φ_d + K_P φ_p (eq. 10), and the ideal output is
τ_NN = D̂δ = ΔD q̈ + ΔH + F, the torque the nominal model misses. The output errors
g = −∂E/∂τ_NN, in the same two forms as the prefilter's (:mod:`.gradients`):

* ``residual``: g = D̂(q)⁻ᵀ s = D̂(q)⁻¹ s (D̂ is symmetric), the exact −∂(½‖s‖²)/∂τ_NN of the
  error equation above. It is the prefilter's residual φ_a channel, g_a = s, carried through
  τ_NN = D̂ φ_a.
* ``literal``: g = D̂(q)⁻¹ (ε/K_P + ε̇/K_D + ε̈) = (U D̂⁻¹)ᵀ ℰ, eq. 16 as printed with the
  plant Jacobian of eq. 17 taken from q̈_r to (q, q̇, q̈), U = [K_P⁻¹; K_D⁻¹; I].

The D̂ is the nominal model's at the q of the forward pass the error belongs to (tick k−1's,
like the cached inputs): that is the D̂ the τ_NN of that pass went through.
"""
from __future__ import annotations

import numpy as np

from blocks.core import Block, Param, positive_vector, register
from ..arm._model import arm_model
from ..robot import inertia
from .gradients import FORMS
from .network import ACTIVATIONS, NetShape
from .online import NETWORK_STATES, OnlineNetwork

__all__ = ["torque_output_error", "NNTorqueCompensator"]

JOINTS = 3  # the PUMA 560's first three links: D̂ is 3 × 3


def torque_output_error(eps, eps_dot, eps_ddot, K_P, K_D, D_hat, form: str, *, out=None) -> np.ndarray:
    """Output error g = −∂E/∂τ_NN of the torque compensator (see the module doc).

    Parameters
    ----------
    eps, eps_dot, eps_ddot : (batch, n) tracking errors ε (rad), ε̇ (rad/s), ε̈ (rad/s²).
    K_P, K_D : (n,) or (batch, n) diagonal gains (1/s², 1/s).
    D_hat : (batch, n, n) the nominal inertia D̂(q) (kg·m²), symmetric positive definite.
    form : 'residual' (g = D̂⁻¹(ε̈ + K_D ε̇ + K_P ε)) or 'literal' (g = D̂⁻¹(ε/K_P + ε̇/K_D + ε̈)).
    out : (batch, n), optional preallocated result.

    Returns
    -------
    g : (batch, n): rad/(s²·kg·m²) for the residual form; the literal form sums ε/K_P (rad·s²),
        ε̇/K_D (rad·s) and ε̈ (rad/s²) as eq. 16 does, times 1/(kg·m²).
    """
    if form not in FORMS:
        raise ValueError(f"form must be one of {FORMS}, got {form!r}")
    eps, eps_dot, eps_ddot = (np.asarray(v, dtype=float) for v in (eps, eps_dot, eps_ddot))
    if eps_dot.shape != eps.shape or eps_ddot.shape != eps.shape:
        raise ValueError(f"eps, eps_dot and eps_ddot must have one shape, got {eps.shape}, "
                         f"{eps_dot.shape} and {eps_ddot.shape}")
    D_hat = np.asarray(D_hat, dtype=float)
    if D_hat.shape != eps.shape + eps.shape[-1:]:
        raise ValueError(f"D_hat must be {eps.shape + eps.shape[-1:]}, got {D_hat.shape}")
    if form == "residual":
        m = eps * K_P
        m += eps_dot * K_D
    else:
        m = eps / K_P
        m += eps_dot / K_D
    m += eps_ddot
    g = np.linalg.solve(D_hat, m[..., None])[..., 0]
    if out is None:
        return g
    np.copyto(out, g)
    return out


@register
class NNTorqueCompensator(OnlineNetwork, Block):
    """Two-layer network mapping the desired trajectory (q_d, q̇_d, q̈_d) to joint torques
    τ_NN (N·m) added to the computed-torque output (Ishiguro et al.'s compensator, the paper's
    ref. [4]), trained on-line from the tracking errors (ε, ε̇, ε̈) through the nominal inertia:
    g = D̂(q)⁻¹(ε̈ + K_D ε̇ + K_P ε) (``residual``) or D̂(q)⁻¹(ε/K_P + ε̇/K_D + ε̈) (``literal``).

    The tick is the NNPrefilter's: within tick k the errors read at k are back-propagated
    through tick k−1's forward pass (its inputs, hidden activations and the q it saw, whose
    D̂ the error goes through), eq. 18 steps both layers, then tick k's pass runs with the new
    weights. Inputs are the prefilter's, so that the two differ only in where the output
    enters the loop and in its dimension (n here, 3n for Schemes A and B).
    """

    summary = "NN torque compensator (ref. [4]) with on-line back-propagation"
    joints = JOINTS  # n, for the compiled tick (which the prefilter's takes as a parameter)
    hidden = Param(6, kind="int", minimum=1, doc="hidden units")
    activation = Param("tanh", kind="choice", choices=ACTIVATIONS, doc="hidden-layer activation")
    eta = Param(0.01, per_row=True, doc="learning rate η (or one per batch row)")
    alpha = Param(0.9, per_row=True, doc="momentum α (or one per batch row)")
    gradient = Param("residual", kind="choice", choices=FORMS,
                     doc="output error: residual D̂⁻¹(ε̈ + K_D ε̇ + K_P ε) or literal D̂⁻¹Uᵀℰ")
    K_P = Param(100.0, kind="array", ndim=(0, 1), unit="1/s²",
                doc="position gain of the error equation; keep it equal to the CT law's K_P")
    K_D = Param(20.0, kind="array", ndim=(0, 1), unit="1/s",
                doc="velocity gain of the error equation; keep it equal to the CT law's K_D")
    payload_mass = Param(0.0, unit="kg", minimum=0.0,
                         doc="payload of the nominal model D̂ (keep it the CT law's)")
    input_scale = Param(None, kind="array", ndim=(0, 1), optional=True, per_row=True,
                        doc="multiplies the 3n inputs before the network (0: outputs from the biases alone)")
    train = Param(True, kind="bool", doc="update the weights on-line")
    freeze_after = Param(None, kind="float", optional=True, unit="s",
                         doc="stop learning from this time on (unset: never)")

    def setup(self):
        n = JOINTS
        self.shape = NetShape(3 * n, self.hidden, n, self.activation)
        self._kp = positive_vector(self, "K_P", n)
        self._kd = positive_vector(self, "K_D", n)
        self._check_learning(3 * n)
        self.model = arm_model(self, self.payload_mass)
        for name, unit in (("q_d", "rad"), ("qd_d", "rad/s"), ("qdd_d", "rad/s²")):
            self.add_input(name, n, unit=unit, doc="desired trajectory (network input)")
        self.add_input("q", n, unit="rad", doc="measured joint angles (for D̂(q))")
        for name, unit in (("eps", "rad"), ("eps_dot", "rad/s"), ("eps_ddot", "rad/s²")):
            self.add_input(name, n, unit=unit, doc="tracking error, for training")
        self.add_output("tau", n, unit="N·m", doc="compensating torque, added to the CT output")
        self._add_network_states("n")
        self.add_state("q_prev", n, doc="joint angles the last forward pass saw (rad)")
        self.add_state("primed", 1, doc="1 once a forward pass exists to train")

    def init(self, ctx):
        self._init_network(ctx)
        self._network_scratch(ctx)  # the numpy tick's, allocated on either engine (it is small)

    def tick_parameters(self, ctx) -> dict:
        """What the compiled tick reads, as :meth:`NNPrefilter.tick_parameters` gives it:
        ``kp``, ``kd`` (1/s², 1/s; (n,)), ``eta``, ``alpha`` (a number or (batch,)),
        ``scale`` (None, (3n,) or (batch, 3n)) and the pass's inputs ``x`` and hidden
        activations ``h``."""
        return {"kp": self._kp, "kd": self._kd, "eta": ctx._eta, "alpha": ctx._alpha,
                "scale": ctx._scale, "x": ctx._x, "h": ctx._h}

    def reset(self, ctx):
        self._reset_network(ctx, NETWORK_STATES + ("q_prev", "primed"))

    def _output_error(self, ctx):
        D_hat = inertia(self.model, ctx.q_prev)
        torque_output_error(ctx.eps, ctx.eps_dot, ctx.eps_ddot, self._kp, self._kd, D_hat,
                            self.gradient, out=ctx._g)

    def outputs(self, t, ctx):
        n = JOINTS
        ctx._x[:, :n], ctx._x[:, n:2 * n], ctx._x[:, 2 * n:] = ctx.q_d, ctx.qd_d, ctx.qdd_d
        self._network_outputs(t, ctx, lambda: self._output_error(ctx))
        np.copyto(ctx.tau, ctx._y)

    def update(self, t, ctx):
        self._commit_network(ctx)
        np.copyto(ctx.q_prev, ctx.q)
