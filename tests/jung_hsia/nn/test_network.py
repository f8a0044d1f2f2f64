"""Tests of the batched two-layer network: forward pass, backprop, momentum update (eq. 18)."""
import numpy as np
import pytest

from blocks.jung_hsia.nn.network import NetShape, backward, forward, init_weights, momentum_step
from finite_differences import central_diff

ACTS = ["tanh", "sigmoid"]


def _random_net(shape, batch, seed, w2_scale=0.7):
    """Weights with W2 != 0 so that the hidden-layer gradient is exercised too."""
    rng = np.random.default_rng(seed)
    W1 = rng.normal(scale=0.6, size=(batch,) + shape.w1_shape)
    W2 = rng.normal(scale=w2_scale, size=(batch,) + shape.w2_shape)
    x = rng.normal(size=(batch, shape.n_in))
    return W1, W2, x, rng


def _reference_forward(W1, W2, x, activation, scale=None):
    """Row-by-row textbook evaluation, independent of the vectorised code."""
    if scale is not None:
        x = x * scale
    ys, hs = [], []
    for b in range(x.shape[0]):
        z = W1[b, :, :-1] @ x[b] + W1[b, :, -1]
        h = np.tanh(z) if activation == "tanh" else 1.0 / (1.0 + np.exp(-z))
        ys.append(W2[b, :, :-1] @ h + W2[b, :, -1])
        hs.append(h)
    return np.array(ys), np.array(hs)


def _assert_close_rel(actual, expected, rel=1e-7):
    scale = np.max(np.abs(expected))
    assert scale > 1e-3, "degenerate test: gradient is (nearly) zero"
    np.testing.assert_allclose(actual, expected, rtol=rel, atol=rel * scale)


# --- shape & initialisation -------------------------------------------------------------

def test_netshape_validates_and_counts_weights():
    s = NetShape(9, 6, 9)
    assert s.activation == "tanh"
    assert s.w1_shape == (6, 10) and s.w2_shape == (9, 7)
    assert s.n_weights == 10 * 6 + 7 * 9
    with pytest.raises(ValueError):
        NetShape(9, 0, 9)
    with pytest.raises(ValueError):
        NetShape(9, 6, 9, activation="relu")


def test_init_weights_ranges_and_per_row_rngs():
    s = NetShape(9, 6, 9)
    W1, W2 = init_weights(s, [np.random.default_rng(k) for k in (3, 4, 3)])
    assert W1.shape == (3, 6, 10) and W2.shape == (3, 9, 7)
    assert np.all(np.abs(W1) <= 0.1) and np.ptp(W1) > 0.1  # really spread over U(-0.1, 0.1)
    assert not np.any(W2)
    np.testing.assert_array_equal(W1[0], W1[2])  # same seed, same row
    assert not np.array_equal(W1[0], W1[1])
    np.testing.assert_array_equal(W1[1], np.random.default_rng(4).uniform(-0.1, 0.1, (6, 10)))
    with pytest.raises(TypeError):
        init_weights(s, np.random.default_rng(0))


# --- forward ------------------------------------------------------------------------------

@pytest.mark.parametrize("activation", ACTS)
def test_forward_matches_rowwise_reference(activation):
    s = NetShape(5, 4, 3, activation)
    W1, W2, x, rng = _random_net(s, 4, 1)
    scale = rng.uniform(0.1, 2.0, size=s.n_in)
    for sc in (None, scale):
        y, h = forward(W1, W2, x, activation, sc)
        y_ref, h_ref = _reference_forward(W1, W2, x, activation, sc)
        np.testing.assert_allclose(y, y_ref, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(h, h_ref, rtol=1e-13, atol=1e-14)
    # out= writes the same numbers into the caller's arrays and returns them
    y_out, h_out = np.full((4, 3), np.nan), np.full((4, 4), np.nan)
    y2, h2 = forward(W1, W2, x, activation, scale, out=(y_out, h_out))
    assert y2 is y_out and h2 is h_out
    np.testing.assert_allclose(y_out, _reference_forward(W1, W2, x, activation, scale)[0], rtol=1e-13)


def test_sigmoid_saturates_without_overflow():
    W1 = np.array([[[1e4, 0.0], [-1e4, 0.0]]])
    W2 = np.ones((1, 1, 3))
    with np.errstate(all="raise"):
        y, h = forward(W1, W2, np.array([[1.0]]), "sigmoid")
    np.testing.assert_allclose(h, [[1.0, 0.0]])
    np.testing.assert_allclose(y, [[2.0]])


# --- backward against finite differences ------------------------------------------------

@pytest.mark.parametrize("activation", ACTS)
@pytest.mark.parametrize("use_scale", [False, True])
def test_backward_matches_finite_differences(activation, use_scale):
    s = NetShape(5, 4, 3, activation)
    batch = 3
    W1, W2, x, rng = _random_net(s, batch, 7)
    target = rng.normal(size=(batch, s.n_out))
    scale = rng.uniform(0.2, 3.0, size=s.n_in) if use_scale else None

    def E():
        y, _ = forward(W1, W2, x, activation, scale)
        return 0.5 * np.sum((target - y) ** 2)

    y, h = forward(W1, W2, x, activation, scale)
    dW1, dW2 = backward(W2, x, h, target - y, activation, scale)
    _assert_close_rel(dW1, -central_diff(E, W1))
    _assert_close_rel(dW2, -central_diff(E, W2))


def test_backward_out_arrays_are_filled_and_returned():
    s = NetShape(4, 3, 2)
    W1, W2, x, rng = _random_net(s, 2, 11)
    y, h = forward(W1, W2, x)
    g = rng.normal(size=(2, 2))
    ref = backward(W2, x, h, g)
    o1, o2 = np.full_like(W1, np.nan), np.full_like(W2, np.nan)
    r1, r2 = backward(W2, x, h, g, out=(o1, o2))
    assert r1 is o1 and r2 is o2
    np.testing.assert_array_equal(o1, ref[0])
    np.testing.assert_array_equal(o2, ref[1])


def test_backward_rows_are_independent():
    """The error of one configuration must not leak into another's gradient."""
    s = NetShape(4, 3, 2)
    W1, W2, x, rng = _random_net(s, 3, 5)
    y, h = forward(W1, W2, x)
    g = rng.normal(size=(3, 2))
    g[1] = 0.0
    dW1, dW2 = backward(W2, x, h, g)
    assert not np.any(dW1[1]) and not np.any(dW2[1])
    assert np.any(dW1[0]) and np.any(dW2[2])


# --- momentum (eq. 18) --------------------------------------------------------------------

def test_momentum_step_matches_hand_loop_over_three_steps():
    rng = np.random.default_rng(2)
    W = rng.normal(size=(2, 3, 4))
    grads = [rng.normal(size=W.shape) for _ in range(3)]
    eta, alpha = 0.05, 0.9

    W_ref = W.copy()
    prev_ref = np.zeros_like(W)
    for gdir in grads:
        new = np.zeros_like(W)
        for idx in np.ndindex(W.shape):
            new[idx] = eta * gdir[idx] + alpha * prev_ref[idx]
            W_ref[idx] += new[idx]
        prev_ref = new

    prev = np.zeros_like(W)
    for gdir in grads:
        ret = momentum_step(W, prev, gdir, eta, alpha, out=prev)  # in-place state update
        assert ret is prev
    np.testing.assert_allclose(W, W_ref, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(prev, prev_ref, rtol=1e-14, atol=1e-15)


def test_momentum_step_without_out_leaves_previous_step_untouched():
    W = np.zeros((1, 2, 2))
    prev = np.ones_like(W)
    gdir = np.full_like(W, 2.0)
    new = momentum_step(W, prev, gdir, 0.5, 0.25)
    np.testing.assert_array_equal(new, np.full_like(W, 0.5 * 2.0 + 0.25))
    np.testing.assert_array_equal(W, new)
    np.testing.assert_array_equal(prev, 1.0)


def test_momentum_step_alias_out_to_grad_dir():
    W = np.zeros((1, 1, 3))
    prev = np.full_like(W, 1.0)
    gdir = np.full_like(W, 4.0)
    momentum_step(W, prev, gdir, 0.5, 0.5, out=gdir)
    np.testing.assert_array_equal(gdir, 2.5)
    np.testing.assert_array_equal(W, 2.5)


def test_momentum_step_per_configuration_eta_and_alpha():
    rng = np.random.default_rng(3)
    W = rng.normal(size=(3, 2, 5))
    prev = rng.normal(size=W.shape)
    gdir = rng.normal(size=W.shape)
    eta = np.array([0.1, 0.01, 0.0])
    alpha = np.array([0.9, 0.0, 0.5])
    W_b = W.copy()
    new = momentum_step(W_b, prev, gdir, eta, alpha)
    for b in range(3):
        Wr = W[b:b + 1].copy()
        nr = momentum_step(Wr, prev[b:b + 1], gdir[b:b + 1], eta[b], alpha[b])
        np.testing.assert_array_equal(new[b:b + 1], nr)
        np.testing.assert_array_equal(W_b[b:b + 1], Wr)
    np.testing.assert_array_equal(new[2], 0.5 * prev[2])  # eta = 0: only momentum moves row 2
    with pytest.raises(ValueError):
        momentum_step(W, prev, gdir, np.array([0.1, 0.2]), 0.9)
