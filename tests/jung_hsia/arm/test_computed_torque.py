"""ComputedTorque (eq. 2-3) and the closed loop of diagrams/ct_only.yaml.

With a perfect model (D̂ = D, Ĥ = H, F = 0) and q_r = q_d, eq. 4 becomes eq. 5,
ε̈ + K_D ε̇ + K_P ε = 0, so a loop starting on the trajectory stays on it. In the simulation
the law is sampled (τ held over T = 5 ms), so ε is not zero but O(T): the tests check that
the simulated loop equals an independent sampled-data loop written here, and that ε → 0 at
first order in T, besides the contrast with the uncertain plant of the paper.
"""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from blocks.jung_hsia.arm import ComputedTorque
from blocks.core import DiagramError, Simulator, build
from blocks.io import load_diagram
from blocks.library import Inport
from blocks.jung_hsia.robot import Circle, forward_dynamics, inverse_dynamics, puma560_nominal, puma560_true

DIAGRAMS = Path(__file__).resolve().parents[3] / "diagrams"
CT_ONLY = DIAGRAMS / "ct_only.yaml"
PERFECT = ["plant.payload_mass=0", "plant.coulomb=0", "plant.viscous=0"]
MATCHED_NO_COULOMB = ["ct.payload_mass=10", "ct.viscous=8", "plant.coulomb=0"]
INPUTS = ("q_r", "qd_r", "qdd_r", "q", "qd")


def ct_diagram(batch, **params):
    blocks = {name: Inport(width=3) for name in INPUTS}
    blocks["ct"] = ComputedTorque(**params)
    d = build(0.005, blocks, [f"{n}.y -> ct.{n}" for n in INPUTS], record=["ct.tau"])
    return Simulator(d, batch=batch)


def random_inputs(batch, seed):
    rng = np.random.default_rng(seed)
    return {"q_r": rng.uniform(-2, 2, (batch, 3)), "qd_r": rng.normal(size=(batch, 3)),
            "qdd_r": rng.normal(scale=3, size=(batch, 3)), "q": rng.uniform(-2, 2, (batch, 3)),
            "qd": rng.normal(size=(batch, 3))}


def ct_tau(sim, inputs):
    for name, value in inputs.items():
        sim.set_input(f"{name}.y", value)
    sim.step()
    return sim.signal("ct.tau")


@pytest.mark.parametrize("params,model", [
    ({}, puma560_nominal()),
    ({"K_P": [100.0, 150.0, 80.0], "K_D": [20.0, 25.0, 15.0]}, puma560_nominal()),
    ({"payload_mass": 10.0, "coulomb": 5.0, "viscous": 8.0}, puma560_true(10.0, coulomb=5.0, viscous=8.0)),
    ({"payload_mass": 2.5, "coulomb": [1.0, 2.0, 3.0], "viscous": [0.5, 1.0, 1.5]},
     puma560_true(2.5, coulomb=(1.0, 2.0, 3.0), viscous=(0.5, 1.0, 1.5))),
])
def test_tau_is_inverse_dynamics_of_the_model_at_u(params, model):
    kp = np.broadcast_to(np.asarray(params.get("K_P", 100.0)), (3,))
    kd = np.broadcast_to(np.asarray(params.get("K_D", 20.0)), (3,))
    sim = ct_diagram(4, **params)
    for seed in range(3):
        x = random_inputs(4, seed)
        u = x["qdd_r"] + kd * (x["qd_r"] - x["qd"]) + kp * (x["q_r"] - x["q"])
        expected = inverse_dynamics(model, x["q"], x["qd"], u)
        np.testing.assert_allclose(ct_tau(sim, x), expected, rtol=1e-12, atol=1e-9)


def test_tau_reads_inputs_at_the_same_tick():
    sim = ct_diagram(1)
    ct = sim.diagram.blocks["ct"]
    assert set(ct.output_ports["tau"].depends_on) == set(INPUTS)
    a, b = random_inputs(1, 10), random_inputs(1, 11)
    ct_tau(sim, a)
    tau_b = ct_tau(sim, b)   # no memory: the previous tick's inputs do not matter
    fresh = ct_diagram(1)
    np.testing.assert_array_equal(tau_b, ct_tau(fresh, b))


def test_perfect_model_gives_the_commanded_acceleration():
    """D̂ = D, Ĥ = H, F = 0: the plant's acceleration under τ is exactly u (eq. 2 into eq. 1)."""
    x = random_inputs(5, 12)
    u = x["qdd_r"] + 20.0 * (x["qd_r"] - x["qd"]) + 100.0 * (x["q_r"] - x["q"])
    tau = ct_tau(ct_diagram(5), x)
    # 5.7e-14 rad/s² measured with |u| up to 275 (was rtol 1e-10 + atol 1e-9, 3e-8 here)
    np.testing.assert_allclose(forward_dynamics(puma560_nominal(), x["q"], x["qd"], tau), u,
                               rtol=0, atol=1e-11)


@pytest.mark.parametrize("bad,param", [
    ({"K_P": -1.0}, "K_P"), ({"K_D": [1.0, 2.0]}, "K_D"), ({"K_P": [1.0, 0.0, 1.0]}, "K_P"),
    # the model's friction: a located DiagramError on that parameter, not a bare ValueError
    ({"coulomb": -1.0}, "coulomb"), ({"viscous": [1.0, 2.0]}, "viscous"),
    ({"viscous": [1.0, -2.0, 3.0]}, "viscous"),
])
def test_bad_parameters_are_rejected(bad, param):
    with pytest.raises(DiagramError) as info:
        ct_diagram(1, **bad)
    assert info.value.param == param


# ---------------------------------------------------------------------- the closed loop
def run_ct(overrides, duration=2.0):
    return _run_ct(tuple(overrides), duration)


@functools.lru_cache(maxsize=None)
def _run_ct(overrides, duration):
    d = load_diagram(CT_ONLY, list(overrides))
    return Simulator(d, seed=d.spec.seed).run(duration)


def max_eps(res):
    return float(np.max(np.abs(res["e_p.y"])))


def hand_loop(steps, T=0.005, substeps=5, kp=100.0, kd=20.0, model=None, plant=None):
    """Sampled-data computed torque on the circle, written from blocks.jung_hsia.robot only."""
    model = puma560_nominal() if model is None else model
    plant = puma560_nominal() if plant is None else plant
    traj = Circle(0.15, 4.0)(np.arange(steps) * T)
    q, qd = traj.q[0].copy(), traj.qd[0].copy()
    eps = []
    h = T / substeps
    for k in range(steps):
        eps.append(traj.q[k] - q)
        u = traj.qdd[k] + kd * (traj.qd[k] - qd) + kp * (traj.q[k] - q)
        tau = inverse_dynamics(model, q, qd, u)
        for _ in range(substeps):  # RK4, τ held
            a1 = forward_dynamics(plant, q, qd, tau)
            a2 = forward_dynamics(plant, q + h / 2 * qd, qd + h / 2 * a1, tau)
            a3 = forward_dynamics(plant, q + h / 2 * (qd + h / 2 * a1), qd + h / 2 * a2, tau)
            a4 = forward_dynamics(plant, q + h * (qd + h / 2 * a2), qd + h * a3, tau)
            q, qd = (q + h / 6 * (qd + 2 * (qd + h / 2 * a1) + 2 * (qd + h / 2 * a2) + (qd + h * a3)),
                     qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4))
    return np.array(eps)


def test_ct_only_diagram_equals_an_independent_sampled_loop():
    res = run_ct(PERFECT, duration=1.0)
    eps = hand_loop(len(res))
    np.testing.assert_allclose(res["e_p.y"][:, 0], eps, rtol=0, atol=1e-11)
    true = run_ct([], duration=1.0)
    eps_true = hand_loop(len(true), plant=puma560_true())
    np.testing.assert_allclose(true["e_p.y"][:, 0], eps_true, rtol=0, atol=1e-10)


def test_eq5_perfect_model_tracks_up_to_the_sampling_error():
    """ε = 0 solves eq. 5; what remains is the zero-order hold's O(T) error, which halves with
    T (and does not depend on the RK4 substeps, i.e. it is not integration error)."""
    errs = [max_eps(run_ct(PERFECT + [f"T={T}"])) for T in (0.005, 0.0025, 0.00125)]
    for coarse, fine in zip(errs, errs[1:]):
        assert 1.8 < coarse / fine < 2.2  # first order in T
    # ε -> 0: the Richardson extrapolation 2·e(T/2) − e(T) to T = 0 is far below e(T)
    assert abs(2 * errs[2] - errs[1]) < 0.05 * errs[1]
    assert errs[0] < 1e-3  # rad
    sub1 = max_eps(run_ct(PERFECT + ["plant.substeps=1"]))
    sub20 = max_eps(run_ct(PERFECT + ["plant.substeps=20"]))
    assert abs(sub1 - sub20) < 1e-4 * errs[0]


def test_uncertain_plant_tracks_badly():
    """The paper's plant: 10 kg payload and friction the nominal law does not know (eq. 4)."""
    assert max_eps(run_ct([])) > 1e-2
    assert max_eps(run_ct([])) > 100 * max_eps(run_ct(PERFECT))


def test_model_matching_the_true_plant_tracks_like_the_perfect_model():
    """The CT law told the plant's payload and viscous friction cancels them (only the
    sampling error remains, and it also halves with T)."""
    e1 = max_eps(run_ct(MATCHED_NO_COULOMB))
    e2 = max_eps(run_ct(MATCHED_NO_COULOMB + ["T=0.0025"]))
    assert 1.8 < e1 / e2 < 2.2
    assert e1 < 1e-3
    assert max_eps(run_ct(["plant.coulomb=0"])) > 100 * e1   # without the matched model


def test_matched_coulomb_compensation_with_sampled_sign():
    """Compensating 5 sgn(q̇) with the *sampled* q̇ over-compensates after a velocity reversal
    inside a sample, so the joint sticks at q̇ ≈ 0 until feedback builds up: an error that does
    not vanish with T, but is still far below the uncompensated one."""
    matched = ["ct.payload_mass=10", "ct.coulomb=5", "ct.viscous=8"]
    e_matched = max_eps(run_ct(matched))
    # the README's 6.7e-3 to 8.6e-3 rad: how long a joint sticks depends on which sample its
    # reversal falls in, so 1e-11 m of radius (or another CPU's last bits of sin) picks one of a
    # few values; over nine radii 1e-11 m apart both ends appear (on any machine, since which
    # radius gives which is what changes with the last bits)
    nudged = [max_eps(run_ct(matched + [f"traj.radius={0.15 + k * 1e-11!r}"]))
              for k in range(-4, 5)]
    assert all(6.7e-3 * 0.97 < e < 8.6e-3 * 1.03 for e in (e_matched, *nudged))
    assert min(nudged) < 7e-3 and max(nudged) > 8e-3
    assert e_matched < 0.1 * max_eps(run_ct([]))
    assert e_matched > 10 * max_eps(run_ct(MATCHED_NO_COULOMB))
