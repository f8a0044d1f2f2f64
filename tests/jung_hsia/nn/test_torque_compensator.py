"""The torque-level NN compensator (ref. [4] of the paper): its output error against finite
differences of the error equation it is derived from, its block step against finite differences
of E over the weights of the previous forward pass, and its loop against computed torque alone."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blocks.core import DiagramError, Simulator, build
from blocks.io import load_diagram
from blocks.library import Inport
from blocks.jung_hsia.nn.torque import NNTorqueCompensator, torque_output_error
from blocks.jung_hsia.nn.network import forward
from blocks.jung_hsia.robot import inertia, puma560_nominal
from finite_differences import central_diff

T = 0.005
N = 3
KP, KD = np.full(N, 100.0), np.full(N, 20.0)
DIAGRAMS = Path(__file__).resolve().parents[3] / "diagrams"
PORTS = ("q_d", "qd_d", "qdd_d", "q", "eps", "eps_dot", "eps_ddot")
SCALES = {"q_d": 1.0, "qd_d": 1.0, "qdd_d": 3.0, "q": 1.0, "eps": 0.05, "eps_dot": 0.3, "eps_ddot": 2.0}
U = np.vstack([np.diag(1 / KP), np.diag(1 / KD), np.eye(N)])   # ∂(q, q̇, q̈)/∂q̈_r of eq. 17
V = np.hstack([np.diag(KP), np.diag(KD), np.eye(N)])           # s = V ℰ


def _errors_of_torque(form, D_hat, d, c):
    """The error each form is the exact descent of, as a function of τ: residual, the error
    equation's s = δ − D̂⁻¹τ (E = ½‖s‖², δ = d[:n]); literal, ℰ = d − (U D̂⁻¹τ + c), the
    response (q, q̇, q̈) of eq. 17's J from q̈_r, which τ shifts by D̂⁻¹τ (E = ½‖ℰ‖²)."""
    if form == "residual":
        return lambda tau: d[:N] - np.linalg.solve(D_hat, tau)      # s = δ − D̂⁻¹ τ (δ = d[:N])
    return lambda tau: d - (U @ np.linalg.solve(D_hat, tau) + c)


@pytest.mark.parametrize("form", ["residual", "literal"])
def test_output_error_is_minus_the_gradient_of_its_error_model(form):
    rng = np.random.default_rng(1)
    D_hat = inertia(puma560_nominal(), rng.uniform(-2, 2, N))
    d, c, tau = rng.normal(size=3 * N), rng.normal(size=3 * N), rng.normal(size=N)
    errors = _errors_of_torque(form, D_hat, d, c)

    def E():
        return 0.5 * float(np.sum(errors(tau) ** 2))

    err = errors(tau)
    if form == "residual":  # the residual s = ε̈ + K_D ε̇ + K_P ε of some (ε, ε̇, ε̈)
        eps, eps_dot = rng.normal(size=N), rng.normal(size=N)
        eps_ddot = err - KD * eps_dot - KP * eps
    else:
        eps, eps_dot, eps_ddot = err[:N], err[N:2 * N], err[2 * N:]
    g = torque_output_error(eps[None], eps_dot[None], eps_ddot[None], KP, KD, D_hat[None], form)[0]
    np.testing.assert_allclose(g, -central_diff(E, tau), rtol=1e-7)


def test_output_error_residual_by_hand():
    D_hat = np.diag([2.0, 4.0, 0.5])[None]
    g = torque_output_error(np.array([[0.01, 0.0, 0.0]]), np.array([[0.0, 0.1, 0.0]]),
                            np.array([[0.0, 0.0, 1.0]]), KP, KD, D_hat, "residual")
    np.testing.assert_allclose(g, [[1.0 / 2.0, 2.0 / 4.0, 1.0 / 0.5]], rtol=1e-15)


def _sim(params, seed=0):
    blocks = {p: Inport(width=N) for p in PORTS}
    blocks["nn"] = NNTorqueCompensator(**params)
    return Simulator(build(T, blocks, [f"{p}.y -> nn.{p}" for p in PORTS]), seed=seed, engine="numpy")


def _drive(sim, inputs, steps):
    for k in range(steps):
        for p in PORTS:
            sim.set_input(f"{p}.y", inputs[p][k])
        sim.step()


@pytest.mark.parametrize("form", ["residual", "literal"])
def test_block_step_descends_E_of_the_previous_pass(form):
    """One block update (α = 0) is η·(−∂E/∂W) of the previous forward pass, by central
    differences, with D̂ at the q that pass saw (q changes every tick here, so the q of the
    error's own tick would give another step)."""
    eta = 0.01
    sim = _sim({"gradient": form, "eta": eta, "alpha": 0.0}, seed=5)
    rng = np.random.default_rng(8)
    inputs = {p: rng.normal(scale=SCALES[p], size=(6, 1, N)) for p in PORTS}
    _drive(sim, inputs, 5)                      # warm up, so that W2 != 0
    W1 = sim.signal("nn.W1").reshape(1, 6, 3 * N + 1)
    W2 = sim.signal("nn.W2").reshape(1, N, 7)
    x = np.concatenate([inputs[p][4] for p in ("q_d", "qd_d", "qdd_d")], axis=-1)  # tick 4's pass
    D_hat = inertia(puma560_nominal(), inputs["q"][4, 0])                           # and its q
    d, c = rng.normal(scale=0.1, size=3 * N), rng.normal(scale=0.1, size=3 * N)
    errors = _errors_of_torque(form, D_hat, d, c)

    def E():
        return 0.5 * float(np.sum(errors(forward(W1, W2, x)[0][0]) ** 2))

    err = errors(forward(W1, W2, x)[0][0])
    if form == "residual":
        eps, eps_dot = rng.normal(scale=0.01, size=N), rng.normal(scale=0.1, size=N)
        errs = (eps, eps_dot, err - KD * eps_dot - KP * eps)
    else:
        errs = (err[:N], err[N:2 * N], err[2 * N:])
    for p, value in zip(("eps", "eps_dot", "eps_ddot"), errs):
        sim.set_input(f"{p}.y", value[None])
    sim.set_input("q.y", inputs["q"][5])        # another q at the error's tick
    sim.step()                                  # tick 5: learns from tick 4's pass
    dW1 = (sim.signal("nn.W1").reshape(W1.shape) - W1) / eta
    dW2 = (sim.signal("nn.W2").reshape(W2.shape) - W2) / eta
    for got, W in ((dW1, W1), (dW2, W2)):
        expected = -central_diff(E, W)
        assert np.max(np.abs(expected)) > 1e-3
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6 * np.max(np.abs(expected)))


def test_batched_rows_equal_their_runs_alone_and_per_row_eta():
    rng = np.random.default_rng(2)
    inputs = {p: rng.normal(scale=SCALES[p], size=(8, 2, N)) for p in PORTS}
    blocks = {p: Inport(width=N) for p in PORTS}
    from blocks.core.params import PerRow
    blocks["nn"] = NNTorqueCompensator(eta=PerRow([0.01, 0.05]))
    both = Simulator(build(T, blocks, [f"{p}.y -> nn.{p}" for p in PORTS]), batch=2, seed=[3, 4],
                     engine="numpy")
    _drive(both, inputs, 8)
    for row, (eta, seed) in enumerate(((0.01, 3), (0.05, 4))):
        alone = _sim({"eta": eta}, seed=seed)
        _drive(alone, {p: v[:, row:row + 1] for p, v in inputs.items()}, 8)
        np.testing.assert_allclose(both.signal("nn.tau")[row], alone.signal("nn.tau")[0], rtol=1e-12,
                                   atol=1e-14)


@pytest.mark.parametrize("param, value, fragment", [("eta", -0.1, "learning rate must be >= 0"),
                                                    ("alpha", 1.0, "momentum must be in [0, 1)"),
                                                    ("input_scale", [1.0, 2.0], "needs 1 or 9 values")])
def test_bad_learning_settings_name_the_parameter(param, value, fragment):
    from blocks import DiagramBuilder

    with pytest.raises(DiagramError) as info:
        DiagramBuilder(T).add("nn", NNTorqueCompensator(**{param: value}))
    assert info.value.param == param and fragment in str(info.value)


def _second_cycle_Ep(path, overrides=()):
    results = Simulator(load_diagram(path, list(overrides)), engine="compiled").run()
    e = results["traj.q_d"][800:1600] - results["plant.q"][800:1600]
    return float(np.sum(e ** 2))


def test_the_loop_learns_the_torque_the_model_misses():
    """On the circle the compensator takes E_p from computed torque's 61.9 to below 0.01."""
    assert _second_cycle_Ep(DIAGRAMS / "scheme_torque.yaml") < 0.01


@pytest.mark.parametrize("overrides", [[], ["nn.gradient=literal", "nn.eta=1e-4"], ["nn.freeze_after=4.0"],
                                       ["nn.input_scale=0"]])
def test_compiled_tick_agrees_with_numpy_over_a_run(overrides):
    """The C tick (the prefilter's network with one output through D̂(q_prev)⁻¹, the engine's
    own inertia and 3×3 solve) computes what the numpy block does, to round-off, over 2 s."""
    runs = [Simulator(load_diagram(DIAGRAMS / "scheme_torque.yaml", overrides + ["duration=2.0"]),
                      engine=engine) for engine in ("numpy", "compiled")]
    assert [r.plan.engines["nn"] for r in runs] == ["numpy", "compiled"]
    a, b = (r.run() for r in runs)
    for name in ("plant.q", "nn.tau"):
        np.testing.assert_allclose(b[name], a[name], rtol=1e-9, atol=1e-9 * np.max(np.abs(a[name])))
