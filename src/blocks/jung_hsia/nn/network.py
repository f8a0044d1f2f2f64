"""Batched two-layer feedforward network of the NN prefilter (paper Section IV, eq. 18).

Layout (batch-first; row ``b`` is an independent network, one per configuration):

* input ``x``: ``(batch, n_in)``, optionally multiplied element-wise by ``scale`` first;
* hidden layer: ``n_hidden`` units, ``tanh`` (default) or logistic ``sigmoid``;
* linear output layer: ``y`` of shape ``(batch, n_out)``.

Weights are plain float64 arrays with the bias as the *last column*:

* ``W1``: ``(batch, n_hidden, n_in + 1)``   (hidden = act(W1[:, :, :n_in] @ x + W1[:, :, n_in]))
* ``W2``: ``(batch, n_out, n_hidden + 1)``  (y = W2[:, :, :n_hidden] @ hidden + W2[:, :, n_hidden])

No object holds state: the caller (a simulator block) owns the weights, the previous
momentum terms and the forward-pass cache ``(x, hidden)``, so every function optionally
writes into caller-supplied ``out=`` arrays to avoid per-tick allocation.

Typical tick (errors measured at tick t+1 belong to the output computed at tick t)::

    g = output_error(...)                          # from blocks.jung_hsia.nn.gradients
    dW1, dW2 = backward(W2, x_prev, hidden_prev, g)  # W2 must still be the forward-pass W2
    momentum_step(W1, dW1_prev, dW1, eta, alpha, out=dW1_prev)
    momentum_step(W2, dW2_prev, dW2, eta, alpha, out=dW2_prev)
    y, hidden = forward(W1, W2, x, out=(y, hidden_prev))
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = [
    "ACTIVATIONS",
    "NetShape",
    "init_weights",
    "forward",
    "backward",
    "momentum_step",
]

ACTIVATIONS = ("tanh", "sigmoid")


@dataclass(frozen=True)
class NetShape:
    """Sizes of one network: inputs, hidden units, outputs, hidden activation."""

    n_in: int
    n_hidden: int
    n_out: int
    activation: str = "tanh"

    def __post_init__(self) -> None:
        for name in ("n_in", "n_hidden", "n_out"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
                raise ValueError(f"NetShape.{name} must be a positive integer, got {v!r}")
        _check_activation(self.activation)

    @property
    def w1_shape(self) -> tuple[int, int]:
        """Per-row shape of W1: (n_hidden, n_in + 1)."""
        return (self.n_hidden, self.n_in + 1)

    @property
    def w2_shape(self) -> tuple[int, int]:
        """Per-row shape of W2: (n_out, n_hidden + 1)."""
        return (self.n_out, self.n_hidden + 1)

    @property
    def n_weights(self) -> int:
        """(n_in + 1) n_hidden + (n_hidden + 1) n_out, as counted in Section V."""
        return (self.n_in + 1) * self.n_hidden + (self.n_hidden + 1) * self.n_out


def _check_activation(activation: str) -> None:
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {ACTIVATIONS}, got {activation!r}")


def init_weights(shape: NetShape, rngs: Sequence[np.random.Generator]) -> tuple[np.ndarray, np.ndarray]:
    """Initial weights: W1 ~ U(-0.1, 0.1) (biases included), W2 = 0.

    ``rngs`` holds one Generator per batch row and row ``b`` draws only from ``rngs[b]``, so a
    row of a batched run is bit-identical to an unbatched run seeded the same way.

    Returns ``W1`` of shape ``(batch, n_hidden, n_in + 1)`` and ``W2`` of shape
    ``(batch, n_out, n_hidden + 1)``, ``batch = len(rngs)``.

    With W2 = 0 the first update changes only W2 (the back-propagated hidden error is zero);
    the network starts as the identity prefilter (zero correction) either way.
    """
    if isinstance(rngs, np.random.Generator):
        raise TypeError("rngs must be a sequence of Generators, one per batch row (use [rng] for batch 1)")
    rngs = list(rngs)
    if not rngs:
        raise ValueError("rngs must hold at least one Generator")
    W1 = np.empty((len(rngs),) + shape.w1_shape)
    for b, rng in enumerate(rngs):
        W1[b] = rng.uniform(-0.1, 0.1, size=shape.w1_shape)
    W2 = np.zeros((len(rngs),) + shape.w2_shape)
    return W1, W2


def _activate(z: np.ndarray, activation: str) -> None:
    """Apply the hidden activation in place."""
    if activation == "tanh":
        np.tanh(z, out=z)
    elif activation == "sigmoid":
        # 1/(1+exp(-z)) overflows (with a warning) for z << 0; the tanh identity never does.
        z *= 0.5
        np.tanh(z, out=z)
        z += 1.0
        z *= 0.5
    else:
        _check_activation(activation)


def _activation_slope(hidden: np.ndarray, activation: str) -> np.ndarray:
    """d act / dz expressed through the activation output (so no pre-activation is cached)."""
    if activation == "tanh":
        return 1.0 - hidden * hidden
    if activation == "sigmoid":
        return hidden * (1.0 - hidden)
    _check_activation(activation)
    raise AssertionError("unreachable")


def forward(
    W1: np.ndarray,
    W2: np.ndarray,
    x: np.ndarray,
    activation: str = "tanh",
    scale: np.ndarray | None = None,
    *,
    out: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Network outputs for a batch of inputs.

    Parameters
    ----------
    W1 : (batch, n_hidden, n_in + 1)   hidden weights, bias last column.
    W2 : (batch, n_out, n_hidden + 1)  output weights, bias last column.
    x : (batch, n_in)                  raw (unscaled) inputs, in whatever physical units the
                                       caller feeds (rad, rad/s, rad/s² for q_d, q̇_d, q̈_d).
    activation : 'tanh' or 'sigmoid'.
    scale : (n_in,) or (batch, n_in), optional
        Multiplies ``x`` before the first layer (default: ones), e.g. to bring rad/s² inputs
        to the same order as rad. Pass the same ``scale`` to :func:`backward`.
    out : (y, hidden), optional
        Preallocated ``(batch, n_out)`` and ``(batch, n_hidden)`` arrays to fill.

    Returns
    -------
    y : (batch, n_out)        network outputs (φ_p, φ_d[, φ_a] in rad, rad/s, rad/s²).
    hidden : (batch, n_hidden) activation outputs; keep them (with ``x``) as the cache for
                               the next tick's :func:`backward`.
    """
    n_in = W1.shape[-1] - 1
    n_hidden = W2.shape[-1] - 1
    if scale is not None:
        x = x * scale
    if out is None:
        z = np.matmul(W1[..., :n_in], x[..., None])[..., 0]
        z += W1[..., n_in]
        _activate(z, activation)
        y = np.matmul(W2[..., :n_hidden], z[..., None])[..., 0]
        y += W2[..., n_hidden]
        return y, z
    y, hidden = out
    np.matmul(W1[..., :n_in], x[..., None], out=hidden[..., None])
    hidden += W1[..., n_in]
    _activate(hidden, activation)
    np.matmul(W2[..., :n_hidden], hidden[..., None], out=y[..., None])
    y += W2[..., n_hidden]
    return y, hidden


def backward(
    W2: np.ndarray,
    x: np.ndarray,
    hidden: np.ndarray,
    g: np.ndarray,
    activation: str = "tanh",
    scale: np.ndarray | None = None,
    *,
    out: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Descent directions −∂E/∂W1, −∂E/∂W2 given the output error g = −∂E/∂y.

    Parameters
    ----------
    W2 : (batch, n_out, n_hidden + 1)
        Output weights *as used in the forward pass that produced y* (call this before
        updating W2).
    x : (batch, n_in)
        Raw inputs of that forward pass (``scale`` is re-applied here, as in :func:`forward`).
    hidden : (batch, n_hidden)
        Hidden activation outputs returned by that forward pass.
    g : (batch, n_out)
        Output error −∂E/∂y, e.g. from :func:`blocks.jung_hsia.nn.gradients.output_error`.
    activation, scale
        Must match the forward pass.
    out : (dW1, dW2), optional
        Preallocated arrays shaped like W1 and W2 to fill.

    Returns
    -------
    dW1 : (batch, n_hidden, n_in + 1), dW2 : (batch, n_out, n_hidden + 1)
        ``(∂y/∂W)ᵀ g`` = −∂E/∂W, i.e. the direction the weights should move in.
    """
    n_in = x.shape[-1]
    n_hidden = hidden.shape[-1]
    if scale is not None:
        x = x * scale
    if out is None:
        dW1 = np.empty(x.shape[:-1] + (n_hidden, n_in + 1))
        dW2 = np.empty(g.shape[:-1] + (g.shape[-1], n_hidden + 1))
    else:
        dW1, dW2 = out
    np.multiply(g[:, :, None], hidden[:, None, :], out=dW2[..., :n_hidden])
    dW2[..., n_hidden] = g
    # Hidden error uses the pre-update W2: it is the sensitivity of *this* y to the hidden units.
    delta = np.matmul(g[:, None, :], W2[..., :n_hidden])[:, 0, :]
    delta *= _activation_slope(hidden, activation)
    np.multiply(delta[:, :, None], x[:, None, :], out=dW1[..., :n_in])
    dW1[..., n_in] = delta
    return dW1, dW2


def _per_row(c, ndim: int, batch: int):
    """A scalar stays a float; a (batch,) coefficient is shaped to broadcast over one row."""
    c = np.asarray(c, dtype=float)
    if c.ndim == 0:
        return float(c)
    if c.shape != (batch,):
        raise ValueError(f"per-configuration coefficient must be scalar or shape ({batch},), got {c.shape}")
    return c.reshape((batch,) + (1,) * (ndim - 1))


def momentum_step(
    W: np.ndarray,
    dW_prev: np.ndarray,
    grad_dir: np.ndarray,
    eta,
    alpha,
    *,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Momentum update of eq. 18: Δw(t) = η·grad_dir + α·Δw(t−1); W += Δw(t).

    Parameters
    ----------
    W : (batch, ...)       weights, **updated in place**.
    dW_prev : like W       previous step Δw(t−1) (zeros at start).
    grad_dir : like W      descent direction −∂E/∂w, as returned by :func:`backward`.
    eta, alpha : float or (batch,)
        Learning rate η and momentum α, scalars or one per configuration (batch row).
    out : like W, optional
        Where to write Δw(t); may alias ``dW_prev`` (the usual in-place state update) or
        ``grad_dir``.

    Returns
    -------
    Δw(t), shaped like W (``out`` if given).
    """
    batch = W.shape[0]
    eta = _per_row(eta, W.ndim, batch)
    alpha = _per_row(alpha, W.ndim, batch)
    # Scaled gradient is formed first so that out may alias dW_prev or grad_dir.
    step = grad_dir * eta
    if out is None:
        out = dW_prev * alpha
    else:
        np.multiply(dW_prev, alpha, out=out)
    out += step
    W += out
    return out
