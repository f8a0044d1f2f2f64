"""The NN prefilter of Jung & Hsia (Section IV) as a block, trained on-line by eq. 18."""
from __future__ import annotations

import numpy as np

from blocks.core import Block, Param, positive_vector, register
from blocks.core.params import count_message, row_array, row_items
from .gradients import FORMS, output_error
from .network import ACTIVATIONS, NetShape, backward, forward, init_weights, momentum_step


@register
class NNPrefilter(Block):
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
        if np.any(np.asarray(self.eta) < 0):
            raise self.param_error("eta", "a learning rate must be >= 0")
        if np.any(np.asarray(self.alpha) < 0) or np.any(np.asarray(self.alpha) >= 1):
            raise self.param_error("alpha", "momentum must be in [0, 1)")
        for v in row_items(self.input_scale):
            if v is not None and np.size(v) not in (1, 3 * n):
                raise self.param_error("input_scale", f"needs 1 or {3 * n} values")
        self._scale = row_array(self, "input_scale")  # None, (w,) or (rows, w)
        for name, unit in (("q_d", "rad"), ("qd_d", "rad/s"), ("qdd_d", "rad/s²")):
            self.add_input(name, n, unit=unit, doc="desired trajectory (network input)")
        errors = [("eps", "rad"), ("eps_dot", "rad/s"), ("eps_ddot", "rad/s²")][: self._blocks]
        for name, unit in errors:
            self.add_input(name, n, unit=unit, doc="tracking error, for training")
        names = [("phi_p", "rad"), ("phi_d", "rad/s"), ("phi_a", "rad/s²")][: self._blocks]
        for name, unit in names:
            self.add_output(name, n, unit=unit, doc="network output")
        w1 = self.shape.n_hidden * (self.shape.n_in + 1)
        w2 = self.shape.n_out * (self.shape.n_hidden + 1)
        self.add_state("W1", w1, doc="hidden-layer weights, bias last (row-major n_hidden × (3n+1))")
        self.add_state("W2", w2, doc="output-layer weights, bias last (row-major n_out × (n_hidden+1))")
        self.add_state("dW1", w1, doc="last weight change of W1 (momentum)")
        self.add_state("dW2", w2, doc="last weight change of W2 (momentum)")
        self.add_state("x_prev", 3 * n, doc="inputs of the last forward pass")
        self.add_state("h_prev", self.hidden, doc="hidden activations of the last forward pass")
        self.add_state("primed", 1, doc="1 once a forward pass exists to train")

    def _per_row(self, ctx, name):
        v = np.asarray(getattr(self, name), dtype=float)
        if v.ndim == 1 and v.size != ctx.batch:
            raise ValueError(f"'{name}' {count_message(v.size, ctx.batch)}")
        return float(v) if v.ndim == 0 else v

    def init(self, ctx):
        b, s = ctx.batch, self.shape
        ctx._W1 = ctx.W1.reshape(b, *s.w1_shape)
        ctx._W2 = ctx.W2.reshape(b, *s.w2_shape)
        ctx._dW1 = ctx.dW1.reshape(b, *s.w1_shape)
        ctx._dW2 = ctx.dW2.reshape(b, *s.w2_shape)
        ctx._eta = self._per_row(ctx, "eta")
        ctx._alpha = self._per_row(ctx, "alpha")
        # gains: one (n,) diagonal for all rows, or (batch, n) when either is given per row
        ctx._rowwise_gains = self._kp.ndim == 2 or self._kd.ndim == 2
        gain_shape = (b, self.joints) if ctx._rowwise_gains else (self.joints,)
        ctx._kp = np.broadcast_to(self._kp, gain_shape).copy()
        ctx._kd = np.broadcast_to(self._kd, gain_shape).copy()
        # input scale: None, one (3n,) vector, or (batch, 3n) per row
        ctx._scale = None if self._scale is None else np.broadcast_to(
            self._scale, self._scale.shape[:-1] + (s.n_in,)).copy()
        ctx._x, ctx._h = np.empty((b, s.n_in)), np.empty((b, s.n_hidden))  # this pass (both engines)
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
        """The numpy tick's scratch (the C keeps its own): the weights and momentum this tick
        will leave behind, the gradients, the outputs and their error."""
        b, s = ctx.batch, self.shape
        ctx._W1n, ctx._W2n = np.empty((b,) + s.w1_shape), np.empty((b,) + s.w2_shape)
        ctx._D1, ctx._D2 = np.empty((b,) + s.w1_shape), np.empty((b,) + s.w2_shape)
        ctx._g1, ctx._g2 = np.empty((b,) + s.w1_shape), np.empty((b,) + s.w2_shape)
        ctx._y, ctx._g = np.empty((b, s.n_out)), np.empty((b, s.n_out))
        n = self.joints
        ctx._y_parts = [(getattr(ctx, name), ctx._y[:, i * n:(i + 1) * n])
                        for i, name in enumerate(("phi_p", "phi_d", "phi_a")[: self._blocks])]

    def reset(self, ctx):
        for name in ("W1", "W2", "dW1", "dW2", "x_prev", "h_prev", "primed"):
            getattr(ctx, name)[...] = 0.0
        W1, W2 = init_weights(self.shape, ctx.rngs)
        ctx._W1[...] = W1
        ctx._W2[...] = W2

    def learning(self, t: float, ctx) -> bool:
        """Whether the tick at time t (s) trains the network: training on, a pass to train
        (primed) and before ``freeze_after``."""
        return (self.train and ctx.primed[0, 0] == 1.0
                and (self.freeze_after is None or t < self.freeze_after - 1e-9 * ctx.T))

    def outputs(self, t, ctx):
        for dst, src in ctx._x_parts:
            np.copyto(dst, src)
        np.copyto(ctx._W1n, ctx._W1)
        np.copyto(ctx._W2n, ctx._W2)
        if self.learning(t, ctx):
            g = output_error(ctx.eps, ctx.eps_dot, ctx._eddot, ctx._kp, ctx._kd, self.gradient,
                             self.shape.n_out, out=ctx._g, per_row=ctx._rowwise_gains)
            backward(ctx._W2, ctx.x_prev, ctx.h_prev, g, self.activation, ctx._scale,
                     out=(ctx._g1, ctx._g2))
            momentum_step(ctx._W1n, ctx._dW1, ctx._g1, ctx._eta, ctx._alpha, out=ctx._D1)
            momentum_step(ctx._W2n, ctx._dW2, ctx._g2, ctx._eta, ctx._alpha, out=ctx._D2)
        else:
            np.copyto(ctx._D1, ctx._dW1)
            np.copyto(ctx._D2, ctx._dW2)
        forward(ctx._W1n, ctx._W2n, ctx._x, self.activation, ctx._scale, out=(ctx._y, ctx._h))
        for dst, src in ctx._y_parts:
            np.copyto(dst, src)

    def update(self, t, ctx):
        np.copyto(ctx._W1, ctx._W1n)
        np.copyto(ctx._W2, ctx._W2n)
        np.copyto(ctx._dW1, ctx._D1)
        np.copyto(ctx._dW2, ctx._D2)
        np.copyto(ctx.x_prev, ctx._x)
        np.copyto(ctx.h_prev, ctx._h)
        ctx.primed[...] = 1.0
