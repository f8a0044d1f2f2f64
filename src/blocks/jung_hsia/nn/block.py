"""The NN prefilter of Jung & Hsia (Section IV) as a block, trained on-line by eq. 18."""
from __future__ import annotations

import numpy as np

from blocks.core import Block, Param, positive_vector, register
from .gradients import FORMS, output_error
from .network import ACTIVATIONS, NetShape
from .online import NETWORK_STATES, OnlineNetwork


@register
class NNPrefilter(OnlineNetwork, Block):
    """Two-layer network mapping the desired trajectory (q_d, q̇_d, q̈_d) to corrections
    φ_p, φ_d[, φ_a], trained on-line from the tracking errors (ε, ε̇[, ε̈]).

    Wiring makes the scheme: φ used directly as q_r, q̇_r, q̈_r is Scheme A (Fig. 1); φ added to
    the desired trajectory by Sum blocks is Scheme B (Fig. 2); ``phi: pd`` with φ_a from a
    Differencer on φ_d is Scheme C (Fig. 3).

    Within tick k the errors measured at k belong to the forward pass of tick k−1: the block
    back-propagates them through that pass (its cached inputs and hidden activations), applies
    eq. 18, Δw(t) = −η ∂E/∂w + α Δw(t−1), to both layers, then runs tick k's forward pass with
    the new weights. The outputs therefore read the error inputs at the same tick (direct
    feedthrough); the loop is closed through the plant's state, so it is not algebraic.

    ∂E/∂w uses the plant Jacobian J of eq. 17 (K_P, K_D as in the computed-torque law):
    ``gradient: literal`` is Jᵀ[ε; ε̇; ε̈] exactly as eq. 16 prints it, ``residual`` is
    J[ε; ε̇; ε̈] = [K_P⁻¹; K_D⁻¹; I](ε̈ + K_D ε̇ + K_P ε). With ``phi: pd`` both use the 2×2
    block J of eq. 17 on [ε; ε̇] (Section V).
    """

    summary = "NN inverse prefilter (Schemes A/B/C) with on-line back-propagation"
    phi = Param("pda", kind="choice", choices=("pda", "pd"),
                doc="network outputs: pda = φ_p, φ_d, φ_a (Schemes A, B); pd = φ_p, φ_d (Scheme C)")
    hidden = Param(6, kind="int", minimum=1, doc="hidden units")
    activation = Param("tanh", kind="choice", choices=ACTIVATIONS, doc="hidden-layer activation")
    eta = Param(0.06, per_row=True, doc="learning rate η (or one per batch row)")
    alpha = Param(0.9, per_row=True, doc="momentum α (or one per batch row)")
    gradient = Param("residual", kind="choice", choices=FORMS,
                     doc="output error: literal Jᵀℰ (eq. 16 as printed) or residual Jℰ")
    K_P = Param(100.0, kind="array", ndim=(0, 1), unit="1/s²", per_row=True,
                doc="position gain J assumes (eq. 17); keep it equal to the CT law's K_P")
    K_D = Param(20.0, kind="array", ndim=(0, 1), unit="1/s", per_row=True,
                doc="velocity gain J assumes (eq. 17); keep it equal to the CT law's K_D")
    joints = Param(3, kind="int", minimum=1, doc="number of joints n")
    input_scale = Param(None, kind="array", ndim=(0, 1), optional=True, per_row=True,
                        doc="multiplies the 3n inputs before the network (unset: unscaled)")
    train = Param(True, kind="bool", doc="update the weights on-line")
    freeze_after = Param(None, kind="float", optional=True, unit="s",
                         doc="stop learning from this time on (unset: never)")

    def setup(self):
        n = self.joints
        self._blocks = 3 if self.phi == "pda" else 2
        self.shape = NetShape(3 * n, self.hidden, self._blocks * n, self.activation)
        self._kp = positive_vector(self, "K_P", n)     # (n,), or (rows, n) per row
        self._kd = positive_vector(self, "K_D", n)
        self._check_learning(3 * n)
        for name, unit in (("q_d", "rad"), ("qd_d", "rad/s"), ("qdd_d", "rad/s²")):
            self.add_input(name, n, unit=unit, doc="desired trajectory (network input)")
        errors = [("eps", "rad"), ("eps_dot", "rad/s"), ("eps_ddot", "rad/s²")][: self._blocks]
        for name, unit in errors:
            self.add_input(name, n, unit=unit, doc="tracking error, for training")
        names = [("phi_p", "rad"), ("phi_d", "rad/s"), ("phi_a", "rad/s²")][: self._blocks]
        for name, unit in names:
            self.add_output(name, n, unit=unit, doc="network output")
        self._add_network_states("n_out")
        self.add_state("primed", 1, doc="1 once a forward pass exists to train")

    def init(self, ctx):
        b = ctx.batch
        self._init_network(ctx)
        # gains: one (n,) diagonal for all rows, or (batch, n) when either is given per row
        ctx._rowwise_gains = self._kp.ndim == 2 or self._kd.ndim == 2
        gain_shape = (b, self.joints) if ctx._rowwise_gains else (self.joints,)
        ctx._kp = np.broadcast_to(self._kp, gain_shape).copy()
        ctx._kd = np.broadcast_to(self._kd, gain_shape).copy()
        n = self.joints
        ctx._x_parts = [(ctx._x[:, i * n:(i + 1) * n], getattr(ctx, name))
                        for i, name in enumerate(("q_d", "qd_d", "qdd_d"))]
        ctx._eddot = ctx.eps_ddot if self._blocks == 3 else None

    def tick_parameters(self, ctx) -> dict:
        """What another implementation of the tick reads (the compiled one): ``kp``, ``kd``
        (1/s², 1/s; (n,) or (batch, n)), ``eta``, ``alpha`` (a number or (batch,)), ``scale``
        (None, (3n,) or (batch, 3n)) and the scratch the outputs leave for the update: ``x``
        (batch, 3n) the pass's inputs, ``h`` (batch, n_hidden) its hidden activations."""
        return {"kp": ctx._kp, "kd": ctx._kd, "eta": ctx._eta, "alpha": ctx._alpha,
                "scale": ctx._scale, "x": ctx._x, "h": ctx._h}

    def kernels(self, ctx):
        self._numpy_scratch(ctx)  # the numpy tick runs (another implementation keeps its own)
        return None, None

    def _numpy_scratch(self, ctx):
        """The numpy tick's scratch (the C keeps its own), and where its outputs go."""
        self._network_scratch(ctx)
        n = self.joints
        ctx._y_parts = [(getattr(ctx, name), ctx._y[:, i * n:(i + 1) * n])
                        for i, name in enumerate(("phi_p", "phi_d", "phi_a")[: self._blocks])]

    def reset(self, ctx):
        self._reset_network(ctx, NETWORK_STATES + ("primed",))

    def _output_error(self, ctx):
        output_error(ctx.eps, ctx.eps_dot, ctx._eddot, ctx._kp, ctx._kd, self.gradient,
                     self.shape.n_out, out=ctx._g, per_row=ctx._rowwise_gains)

    def outputs(self, t, ctx):
        for dst, src in ctx._x_parts:
            np.copyto(dst, src)
        self._network_outputs(t, ctx, lambda: self._output_error(ctx))
        for dst, src in ctx._y_parts:
            np.copyto(dst, src)

    def update(self, t, ctx):
        self._commit_network(ctx)
