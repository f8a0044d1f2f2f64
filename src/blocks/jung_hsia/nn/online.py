"""What the study's two on-line networks share (the NN prefilter and the torque compensator):
their learning parameters' checks, their states, their numpy tick and its bookkeeping.

Both run the tick of Section IV: within tick k the errors read at k are back-propagated
through tick k−1's forward pass (its cached inputs and hidden activations), eq. 18 steps both
layers, then tick k's forward pass runs with the new weights. They differ only in their
output error, which :meth:`OnlineNetwork._network_outputs` takes as a function.
"""
from __future__ import annotations

import numpy as np

from blocks.core.params import count_message, row_array, row_items
from .network import backward, forward, init_weights, momentum_step

#: the network's own states (both blocks add theirs after these, and 'primed' last)
NETWORK_STATES = ("W1", "W2", "dW1", "dW2", "x_prev", "h_prev")


class OnlineNetwork:
    """Mixin of a Block with ``shape`` (a NetShape), ``eta``, ``alpha``, ``input_scale``,
    ``activation``, ``train`` and ``freeze_after`` parameters."""

    def _check_learning(self, n_in: int) -> None:
        """η ≥ 0, α in [0, 1), an input scale of 1 or ``n_in`` values; keeps the scale."""
        if np.any(np.asarray(self.eta) < 0):
            raise self.param_error("eta", "a learning rate must be >= 0")
        if np.any(np.asarray(self.alpha) < 0) or np.any(np.asarray(self.alpha) >= 1):
            raise self.param_error("alpha", "momentum must be in [0, 1)")
        for v in row_items(self.input_scale):
            if v is not None and np.size(v) not in (1, n_in):
                raise self.param_error("input_scale", f"needs 1 or {n_in} values")
        self._scale = row_array(self, "input_scale")  # None, (w,) or (rows, w)

    def _add_network_states(self, output_rows: str) -> None:
        s = self.shape
        w1 = s.n_hidden * (s.n_in + 1)
        w2 = s.n_out * (s.n_hidden + 1)
        self.add_state("W1", w1, doc="hidden-layer weights, bias last (row-major n_hidden × (3n+1))")
        self.add_state("W2", w2, doc=f"output-layer weights, bias last (row-major {output_rows} × (n_hidden+1))")
        self.add_state("dW1", w1, doc="last weight change of W1 (momentum)")
        self.add_state("dW2", w2, doc="last weight change of W2 (momentum)")
        self.add_state("x_prev", s.n_in, doc="inputs of the last forward pass")
        self.add_state("h_prev", s.n_hidden, doc="hidden activations of the last forward pass")

    def _per_row(self, ctx, name):
        v = np.asarray(getattr(self, name), dtype=float)
        if v.ndim == 1 and v.size != ctx.batch:
            raise ValueError(f"'{name}' {count_message(v.size, ctx.batch)}")
        return float(v) if v.ndim == 0 else v

    def _init_network(self, ctx) -> None:
        """The weights' (batch, …) views, η and α, the input scale and this pass's scratch."""
        b, s = ctx.batch, self.shape
        ctx._W1 = ctx.W1.reshape(b, *s.w1_shape)
        ctx._W2 = ctx.W2.reshape(b, *s.w2_shape)
        ctx._dW1 = ctx.dW1.reshape(b, *s.w1_shape)
        ctx._dW2 = ctx.dW2.reshape(b, *s.w2_shape)
        ctx._eta = self._per_row(ctx, "eta")
        ctx._alpha = self._per_row(ctx, "alpha")
        # input scale: None, one (n_in,) vector, or (batch, n_in) per row
        ctx._scale = None if self._scale is None else np.broadcast_to(
            self._scale, self._scale.shape[:-1] + (s.n_in,)).copy()
        ctx._x, ctx._h = np.empty((b, s.n_in)), np.empty((b, s.n_hidden))  # this pass (both engines)

    def _network_scratch(self, ctx) -> None:
        """The numpy tick's scratch (a compiled tick keeps its own): the weights and momentum
        this tick will leave behind, the gradients, the outputs and their error."""
        b, s = ctx.batch, self.shape
        ctx._W1n, ctx._W2n = np.empty((b,) + s.w1_shape), np.empty((b,) + s.w2_shape)
        ctx._D1, ctx._D2 = np.empty((b,) + s.w1_shape), np.empty((b,) + s.w2_shape)
        ctx._g1, ctx._g2 = np.empty((b,) + s.w1_shape), np.empty((b,) + s.w2_shape)
        ctx._y, ctx._g = np.empty((b, s.n_out)), np.empty((b, s.n_out))

    def _reset_network(self, ctx, states) -> None:
        """Every state in ``states`` to 0, then the initial weights from the rows' generators."""
        for name in states:
            getattr(ctx, name)[...] = 0.0
        W1, W2 = init_weights(self.shape, ctx.rngs)
        ctx._W1[...] = W1
        ctx._W2[...] = W2

    def learning(self, t: float, ctx) -> bool:
        """Whether the tick at time t (s) trains the network: training on, a pass to train
        (primed) and before ``freeze_after``."""
        return (self.train and ctx.primed[0, 0] == 1.0
                and (self.freeze_after is None or t < self.freeze_after - 1e-9 * ctx.T))

    def _network_outputs(self, t, ctx, output_error) -> None:
        """The numpy tick's outputs into ``ctx._y``, its inputs already in ``ctx._x``: when it
        learns, ``output_error()`` fills ``ctx._g`` (g = −∂E/∂y of the previous pass), which is
        back-propagated and stepped by eq. 18; then the forward pass with the new weights."""
        np.copyto(ctx._W1n, ctx._W1)
        np.copyto(ctx._W2n, ctx._W2)
        if self.learning(t, ctx):
            output_error()
            backward(ctx._W2, ctx.x_prev, ctx.h_prev, ctx._g, self.activation, ctx._scale,
                     out=(ctx._g1, ctx._g2))
            momentum_step(ctx._W1n, ctx._dW1, ctx._g1, ctx._eta, ctx._alpha, out=ctx._D1)
            momentum_step(ctx._W2n, ctx._dW2, ctx._g2, ctx._eta, ctx._alpha, out=ctx._D2)
        else:
            np.copyto(ctx._D1, ctx._dW1)
            np.copyto(ctx._D2, ctx._dW2)
        forward(ctx._W1n, ctx._W2n, ctx._x, self.activation, ctx._scale, out=(ctx._y, ctx._h))

    def _commit_network(self, ctx) -> None:
        """The update: the stepped weights and momenta, this pass cached, primed."""
        np.copyto(ctx._W1, ctx._W1n)
        np.copyto(ctx._W2, ctx._W2n)
        np.copyto(ctx._dW1, ctx._D1)
        np.copyto(ctx._dW2, ctx._D2)
        np.copyto(ctx.x_prev, ctx._x)
        np.copyto(ctx.h_prev, ctx._h)
        ctx.primed[...] = 1.0


__all__ = ["NETWORK_STATES", "OnlineNetwork"]
