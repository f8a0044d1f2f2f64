"""The NNPrefilter block's tick semantics against a hand-written loop.

Contract (Section IV, eq. 18): at tick k the errors (ε, ε̇[, ε̈]) read at tick k belong to the
forward pass of tick k−1. The block back-propagates them through that pass (its inputs and
hidden activations, and the W2 it used), applies Δw(t) = −η ∂E/∂w + α Δw(t−1) to both
layers, then runs tick k's forward pass with the new weights. No update at tick 0.

The reference loop below uses only blocks.jung_hsia.nn.network / blocks.jung_hsia.nn.gradients, one batch row at
a time with scalar η, α. (The full on-line gradient against finite differences of E under the
linear plant model of eq. 15 is covered in tests/nn/test_gradients.py.)
"""
from __future__ import annotations

import numpy as np
import pytest

from blocks.core import DiagramError, Simulator, build
from finite_differences import central_diff
from blocks.library import Inport
from blocks.jung_hsia.nn.block import NNPrefilter
from blocks.jung_hsia.nn.gradients import output_error
from blocks.jung_hsia.nn.network import NetShape, backward, forward, momentum_step

T = 0.005
STEPS = 25
IN_NAMES = ("q_d", "qd_d", "qdd_d")
ERR_NAMES = ("eps", "eps_dot", "eps_ddot")
SCALES = {"q_d": 1.0, "qd_d": 1.0, "qdd_d": 3.0, "eps": 0.05, "eps_dot": 0.3, "eps_ddot": 2.0}


def make_sim(params, batch=1, seed=0):
    n = params.get("joints", 3)
    nb = 3 if params.get("phi", "pda") == "pda" else 2
    ports = IN_NAMES + ERR_NAMES[:nb]
    blocks = {p: Inport(width=n) for p in ports}
    blocks["nn"] = NNPrefilter(**params)
    d = build(T, blocks, [f"{p}.y -> nn.{p}" for p in ports])
    return Simulator(d, batch=batch, seed=seed, engine="numpy"), ports  # the numpy tick itself


def random_inputs(ports, steps, batch, n, seed):
    rng = np.random.default_rng(seed)
    return {p: rng.normal(scale=SCALES[p], size=(steps, batch, n)) for p in ports}


def run_block(sim, ports, inputs, steps=STEPS):
    """Drive the block; per tick record the outputs and the states it leaves behind."""
    nn = sim.diagram.blocks["nn"]
    out_names = list(nn.output_ports)
    rec = {name: [] for name in out_names + ["W1", "W2", "dW1", "dW2"]}
    init = (sim.signal("nn.W1"), sim.signal("nn.W2"))
    for k in range(steps):
        for p in ports:
            sim.set_input(f"{p}.y", inputs[p][k])
        sim.step()
        for name in rec:
            rec[name].append(sim.signal(f"nn.{name}"))
    return init, {name: np.array(v) for name, v in rec.items()}


def hand_loop(params, inputs, W1_0, W2_0, steps=STEPS, learn_until=None):
    """Reference per batch row; learn_until = first tick without learning (freeze_after/T)."""
    n = params.get("joints", 3)
    nb = 3 if params.get("phi", "pda") == "pda" else 2
    act = params.get("activation", "tanh")
    hidden = params.get("hidden", 6)
    form = params.get("gradient", "residual")
    kp = np.broadcast_to(np.asarray(params.get("K_P", 100.0), float), (n,))
    kd = np.broadcast_to(np.asarray(params.get("K_D", 20.0), float), (n,))
    scale = params.get("input_scale")
    scale = None if scale is None else np.broadcast_to(np.asarray(scale, float), (3 * n,))
    train = params.get("train", True)
    batch = W1_0.shape[0]
    eta = np.broadcast_to(np.asarray(params.get("eta", 0.06), float), (batch,))
    alpha = np.broadcast_to(np.asarray(params.get("alpha", 0.9), float), (batch,))
    shape = NetShape(3 * n, hidden, nb * n, act)
    W1_0 = W1_0.reshape((batch,) + shape.w1_shape)
    W2_0 = W2_0.reshape((batch,) + shape.w2_shape)

    ys, W1s, W2s = np.empty((steps, batch, nb * n)), [], []
    for b in range(batch):
        W1, W2 = W1_0[b:b + 1].copy(), W2_0[b:b + 1].copy()
        P1, P2 = np.zeros_like(W1), np.zeros_like(W2)
        x_prev = h_prev = None
        row_W1, row_W2 = [], []
        for k in range(steps):
            x = np.concatenate([inputs[p][k, b] for p in IN_NAMES])[None]
            learning = train and k > 0 and (learn_until is None or k < learn_until)
            if learning:
                errs = [inputs[p][k, b][None] for p in ERR_NAMES[:nb]]
                g = output_error(errs[0], errs[1], errs[2] if nb == 3 else None, kp, kd, form, nb * n)
                d1, d2 = backward(W2, x_prev, h_prev, g, act, scale)  # the W2 of tick k−1
                momentum_step(W1, P1, d1, float(eta[b]), float(alpha[b]), out=P1)
                momentum_step(W2, P2, d2, float(eta[b]), float(alpha[b]), out=P2)
            y, h = forward(W1, W2, x, act, scale)
            ys[k, b] = y[0]
            row_W1.append(W1[0].ravel().copy())
            row_W2.append(W2[0].ravel().copy())
            x_prev, h_prev = x, h
        W1s.append(row_W1)
        W2s.append(row_W2)
    return ys, np.swapaxes(np.array(W1s), 0, 1), np.swapaxes(np.array(W2s), 0, 1)


def assert_matches_hand_loop(params, batch=1, seed=0, steps=STEPS, learn_until=None, input_seed=1):
    sim, ports = make_sim(params, batch=batch, seed=seed)
    n = params.get("joints", 3)
    inputs = random_inputs(ports, steps, batch, n, input_seed)
    (W1_0, W2_0), rec = run_block(sim, ports, inputs, steps)
    ys, W1s, W2s = hand_loop(params, inputs, W1_0, W2_0, steps, learn_until)
    outs = np.concatenate([rec[name] for name in ("phi_p", "phi_d", "phi_a")[: ys.shape[-1] // n]],
                          axis=-1)
    tol = dict(rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(outs, ys, **tol)
    np.testing.assert_allclose(rec["W1"], W1s, **tol)
    np.testing.assert_allclose(rec["W2"], W2s, **tol)
    return rec, (W1_0, W2_0)


CASES = {
    "pda_residual_tanh": {"phi": "pda", "gradient": "residual", "activation": "tanh", "eta": 0.06},
    "pda_literal_tanh": {"phi": "pda", "gradient": "literal", "activation": "tanh", "eta": 0.002},
    "pda_residual_sigmoid": {"phi": "pda", "gradient": "residual", "activation": "sigmoid", "eta": 0.1},
    "pda_literal_sigmoid": {"phi": "pda", "gradient": "literal", "activation": "sigmoid", "eta": 0.001},
    "pd_residual_tanh": {"phi": "pd", "gradient": "residual", "activation": "tanh", "eta": 0.05},
    "pd_literal_tanh": {"phi": "pd", "gradient": "literal", "activation": "tanh", "eta": 0.002},
    "pd_residual_sigmoid": {"phi": "pd", "gradient": "residual", "activation": "sigmoid", "eta": 0.05},
    "pd_literal_sigmoid": {"phi": "pd", "gradient": "literal", "activation": "sigmoid", "eta": 0.002},
    "gains_scale_hidden": {"K_P": [100.0, 80.0, 120.0], "K_D": [20.0, 15.0, 25.0], "hidden": 4,
                           "alpha": 0.5, "input_scale": [1, 1, 1, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1]},
    "two_joints": {"joints": 2, "hidden": 3, "K_P": [50.0, 60.0], "K_D": 10.0},
}


@pytest.mark.parametrize("case", list(CASES))
def test_tick_semantics_equal_hand_loop(case):
    rec, (W1_0, W2_0) = assert_matches_hand_loop(CASES[case])
    # the run learnt something: both layers moved (W1 only once W2 != 0, from tick 2)
    assert np.max(np.abs(rec["W2"][-1] - W2_0)) > 1e-3
    assert np.max(np.abs(rec["W1"][-1] - W1_0)) > 1e-6
    # no update at tick 0
    np.testing.assert_array_equal(rec["W1"][0], W1_0)
    np.testing.assert_array_equal(rec["W2"][0], W2_0)


@pytest.mark.parametrize("phi", ["pda", "pd"])
def test_per_row_eta_and_alpha_with_batch(phi):
    params = {"phi": phi, "eta": [0.01, 0.06, 0.2], "alpha": [0.9, 0.5, 0.0]}
    rec, _ = assert_matches_hand_loop(params, batch=3, seed=[3, 4, 5])
    # the rows differ (different seeds and rates)
    assert np.max(np.abs(rec["phi_p"][-1, 0] - rec["phi_p"][-1, 1])) > 1e-6


def test_per_row_eta_of_the_wrong_length_is_an_error():
    with pytest.raises(DiagramError, match="eta"):
        make_sim({"eta": [0.1, 0.2]}, batch=3)


@pytest.mark.parametrize("freeze_after,learn_until", [(0.05, 10), (0.0523, 11), (0.0, 0)])
def test_freeze_after(freeze_after, learn_until):
    params = {"freeze_after": freeze_after}
    rec, _ = assert_matches_hand_loop(params, learn_until=learn_until)
    frozen = max(learn_until, 1) - 1
    # from the freeze on the weights (and so the input-output map) stay as they were
    for name in ("W1", "W2"):
        assert np.all(rec[name][frozen:] == rec[name][frozen])
    if learn_until > 1:
        assert np.any(rec["phi_p"][frozen + 1] != rec["phi_p"][frozen])  # the inputs still move
    else:
        assert np.all(rec["phi_p"] == 0)  # never learnt: W2 = 0, the identity prefilter


def test_train_false_keeps_the_initial_weights():
    rec, (W1_0, W2_0) = assert_matches_hand_loop({"train": False})
    assert np.all(rec["W1"] == W1_0) and np.all(rec["W2"] == W2_0)
    assert np.all(rec["dW1"] == 0) and np.all(rec["dW2"] == 0)
    assert np.all(rec["phi_p"] == 0)  # W2 starts at 0: the identity prefilter


def test_initial_weights_and_seeds():
    params = CASES["pda_residual_tanh"]
    sim_a = make_sim(params, seed=7)[0]
    W1a, W2a = sim_a.signal("nn.W1"), sim_a.signal("nn.W2")
    np.testing.assert_array_equal(W1a, make_sim(params, seed=7)[0].signal("nn.W1"))
    W1b = make_sim(params, seed=8)[0].signal("nn.W1")
    assert np.all(W2a == 0)
    assert np.all(np.abs(W1a) <= 0.1) and np.std(W1a) > 0.03   # U(-0.1, 0.1)
    assert not np.array_equal(W1a, W1b)


def test_same_seed_gives_bit_identical_reruns_and_reset():
    params = {"phi": "pda", "eta": [0.02, 0.08], "activation": "sigmoid"}
    sim, ports = make_sim(params, batch=2, seed=[11, 12])
    inputs = random_inputs(ports, STEPS, 2, 3, 9)
    first = run_block(sim, ports, inputs)
    sim.reset()
    again = run_block(sim, ports, inputs)
    other = run_block(*make_sim(params, batch=2, seed=[11, 12]), inputs)
    for a, b in ((first, again), (first, other)):
        for x, y in zip(a[0], b[0]):
            np.testing.assert_array_equal(x, y)
        for name in a[1]:
            np.testing.assert_array_equal(a[1][name], b[1][name])


@pytest.mark.parametrize("phi", ["pda", "pd"])
def test_batched_row_equals_unbatched_run_with_its_seed(phi):
    seeds, etas = [21, 22, 23], [0.03, 0.06, 0.09]
    sim, ports = make_sim({"phi": phi, "eta": etas}, batch=3, seed=seeds)
    inputs = random_inputs(ports, STEPS, 3, 3, 4)
    init, rec = run_block(sim, ports, inputs)
    for b in range(3):
        one, _ = make_sim({"phi": phi, "eta": etas[b]}, batch=1, seed=seeds[b])
        init1, rec1 = run_block(one, ports, {p: v[:, b:b + 1] for p, v in inputs.items()})
        np.testing.assert_array_equal(init[0][b], init1[0][0])
        for name in rec:
            np.testing.assert_array_equal(rec[name][:, b], rec1[name][:, 0], err_msg=name)


def test_errors_are_read_at_the_same_tick():
    """Feedthrough from the error inputs: changing ε at tick k changes φ at tick k (k > 0),
    and nothing before."""
    sim, ports = make_sim({})
    inputs = random_inputs(ports, 6, 1, 3, 2)
    _, a = run_block(sim, ports, inputs, steps=6)
    inputs["eps"][3] += 0.1
    _, b = run_block(make_sim({})[0], ports, inputs, steps=6)
    np.testing.assert_array_equal(a["phi_p"][:3], b["phi_p"][:3])
    assert np.max(np.abs(a["phi_p"][3] - b["phi_p"][3])) > 1e-6
    nn = sim.diagram.blocks["nn"]
    assert "eps" in nn.output_ports["phi_p"].depends_on


# ---------------------------------------------------------------------- the block's step
@pytest.mark.parametrize("phi", ["pda", "pd"])
@pytest.mark.parametrize("form", ["literal", "residual"])
def test_block_step_descends_E_of_its_linear_plant_model(phi, form):
    """One block update (α = 0) is η·(−∂E/∂W) of the *previous* forward pass, by finite
    differences of E = ½‖ℰ‖² with ℰ = d − (M r + c), r = φ (Scheme A), M = J (literal,
    eq. 16 as printed, i.e. the eq. 15 model) or Jᵀ (residual). Complements the function-level
    check in tests/nn/test_gradients.py with the block's bookkeeping (cache, timing, sign)."""
    from blocks.jung_hsia.nn.gradients import plant_jacobian

    eta, n = 0.01, 3
    nb = 3 if phi == "pda" else 2
    sim, ports = make_sim({"phi": phi, "gradient": form, "eta": eta, "alpha": 0.0}, seed=5)
    inputs = random_inputs(ports, 6, 1, n, 8)
    run_block(sim, ports, inputs, steps=5)           # warm up, so that W2 != 0
    W1 = sim.signal("nn.W1").reshape(1, 6, 3 * n + 1)
    W2 = sim.signal("nn.W2").reshape(1, nb * n, 7)
    x = np.concatenate([inputs[p][4] for p in IN_NAMES], axis=-1)   # tick 4's forward pass
    J = plant_jacobian(np.full(n, 100.0), np.full(n, 20.0), nb * n)
    M = J if form == "literal" else J.T
    rng = np.random.default_rng(3)
    d, c = rng.normal(scale=0.1, size=(1, nb * n)), rng.normal(scale=0.1, size=(1, nb * n))

    def errors():
        return d - (forward(W1, W2, x)[0] @ M.T + c)

    def E():
        return 0.5 * float(np.sum(errors() ** 2))

    err = errors()
    for i, p in enumerate(ERR_NAMES[:nb]):
        sim.set_input(f"{p}.y", err[:, i * n:(i + 1) * n])
    sim.step()                                        # tick 5: learns from tick 4's pass
    dW1 = (sim.signal("nn.W1").reshape(W1.shape) - W1) / eta
    dW2 = (sim.signal("nn.W2").reshape(W2.shape) - W2) / eta

    for got, W in ((dW1, W1), (dW2, W2)):
        expected = -central_diff(E, W)
        assert np.max(np.abs(expected)) > 1e-3
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6 * np.max(np.abs(expected)))


@pytest.mark.parametrize("param, value, fragment", [("eta", -0.1, "learning rate must be >= 0"),
                                                    ("alpha", 1.0, "momentum must be in [0, 1)"),
                                                    ("K_P", [100.0, 0.0, 100.0], "must be positive")])
def test_prefilter_rejects_meaningless_learning_settings(param, value, fragment):
    from blocks import DiagramBuilder, DiagramError
    from blocks.jung_hsia.nn.block import NNPrefilter

    with pytest.raises(DiagramError) as info:
        DiagramBuilder(0.005).add("nn", NNPrefilter(**{param: value}))
    assert info.value.param == param and fragment in str(info.value)


@pytest.mark.parametrize("engine, numpy_scratch", [("numpy", True), ("compiled", False)])
def test_the_numpy_scratch_only_on_the_numpy_path(engine, numpy_scratch):
    """The compiled tick keeps its own scratch: the numpy one's weight-sized arrays are not
    allocated beside it."""
    ports = IN_NAMES + ERR_NAMES
    blocks = {p: Inport(width=3) for p in ports}
    blocks["nn"] = NNPrefilter()
    sim = Simulator(build(T, blocks, [f"{p}.y -> nn.{p}" for p in ports]), engine=engine)
    ctx = sim.contexts["nn"]
    assert (sim.plan.engines["nn"] == "numpy") == numpy_scratch
    for name in ("_W1n", "_W2n", "_D1", "_D2", "_g1", "_g2", "_y", "_g"):
        assert hasattr(ctx, name) == numpy_scratch, name
    sim.step(3)
