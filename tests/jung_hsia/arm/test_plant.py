"""PumaPlant against independent integrations of blocks.jung_hsia.robot.forward_dynamics.

The plant holds τ[k] over [kT, (k+1)T] (zero-order hold) and integrates eq. 1 by classic RK4
with ``substeps`` steps; its outputs at tick k are the state x[k] (no feedthrough), and q̈ at
tick k is the acceleration at the end of the previous interval, under τ[k−1].
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from blocks.jung_hsia.arm import ComputedTorque, PumaPlant
from blocks.core import Block, DiagramError, Param, Simulator, build
from blocks.library import Constant, Inport
from blocks.jung_hsia.robot import forward_dynamics, gravity, puma560_nominal, puma560_true
from blocks.jung_hsia.robot.puma560 import PUMA560_WRIST_OFFSET

T = 0.005
Q0 = np.array([0.1, 0.6, -2.8])      # rad
QD0 = np.array([0.5, -0.4, 0.7])     # rad/s: no component near 0, so sgn(q̇) is constant


# ---------------------------------------------------------------------- references
def rk4_sample(model, q, qd, tau, dt, substeps):
    """One sample of y' = f(y), y = (q, q̇), f = (q̇, forward_dynamics(q, q̇, τ)), τ held,
    by textbook RK4 on the stacked 6-vector."""
    def f(y):
        return np.concatenate([y[..., 3:], forward_dynamics(model, y[..., :3], y[..., 3:], tau)],
                              axis=-1)

    y = np.concatenate([q, qd], axis=-1)
    h = dt / substeps
    for _ in range(substeps):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y[..., :3], y[..., 3:]


def rk4_run(model, q0, qd0, taus, dt=T, substeps=5):
    """States x[0..n] and the q̈ outputs (0 at k = 0, then f at the end of each interval)."""
    qs, qds, qdds = [np.array(q0, float)], [np.array(qd0, float)], [np.zeros_like(q0, dtype=float)]
    for tau in taus:
        q, qd = rk4_sample(model, qs[-1], qds[-1], tau, dt, substeps)
        qs.append(q)
        qds.append(qd)
        qdds.append(forward_dynamics(model, q, qd, tau))
    return np.array(qs), np.array(qds), np.array(qdds)


def torque_sequence(model, n, seed, batch=None):
    """Roughly gravity-compensating torques plus noise (N·m), so the arm moves moderately."""
    rng = np.random.default_rng(seed)
    shape = (n, 3) if batch is None else (n, batch, 3)
    return gravity(model, Q0) + rng.normal(scale=5.0, size=shape)


# ---------------------------------------------------------------------- diagrams
def open_loop(batch=1, **plant_params):
    plant_params.setdefault("q0", Q0)
    plant_params.setdefault("qd0", QD0)
    d = build(T, {"tau": Inport(width=3), "plant": PumaPlant(**plant_params)},
              ["tau.y -> plant.tau"], record=["plant.q", "plant.qd", "plant.qdd"])
    return Simulator(d, batch=batch)


def drive(sim, taus):
    """Tick k uses taus[k]; returns the recorded (q, q̇, q̈) for ticks 0 … len(taus)."""
    for tau in taus:
        sim.set_input("tau.y", tau)
        sim.step()
    sim.step()  # one more tick to output x[n]
    res = sim.results()
    return res["plant.q"], res["plant.qd"], res["plant.qdd"]


# ---------------------------------------------------------------------- tests
@pytest.mark.parametrize("substeps", [1, 5, 12])
def test_one_tick_equals_independent_rk4(substeps):
    model = puma560_true()
    tau = torque_sequence(model, 1, seed=0)
    q, qd, _ = drive(open_loop(substeps=substeps), tau)
    q_ref, qd_ref = rk4_sample(model, Q0, QD0, tau[0], T, substeps)
    np.testing.assert_allclose(q[1, 0], q_ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(qd[1, 0], qd_ref, rtol=0, atol=1e-12)
    # and the state really moved (the test is not comparing two copies of q0)
    assert np.max(np.abs(q[1, 0] - Q0)) > 1e-4


def test_one_tick_equals_solve_ivp():
    model = puma560_true()
    tau = torque_sequence(model, 1, seed=1)[0]

    def rhs(t, y):
        return np.concatenate([y[3:], forward_dynamics(model, y[:3], y[3:], tau)])

    sol = solve_ivp(rhs, (0.0, T), np.concatenate([Q0, QD0]), method="DOP853",
                    rtol=1e-13, atol=1e-14, dense_output=True)
    assert sol.success
    # precondition: no joint velocity crosses zero, so Coulomb friction is smooth here
    qd_path = sol.sol(np.linspace(0, T, 51))[3:]
    assert np.all(np.sign(qd_path) == np.sign(QD0)[:, None])
    q, qd, qdd = drive(open_loop(), [tau])
    # the difference is RK4's truncation over 5 substeps of 1 ms: 1.0e-14 rad, 1.1e-13 rad/s
    # and 5.5e-13 rad/s² measured, as from RK4 with 200 substeps (the reference's own error is
    # below that); 100x margin
    np.testing.assert_allclose(q[1, 0], sol.y[:3, -1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd[1, 0], sol.y[3:, -1], rtol=0, atol=1e-11)
    np.testing.assert_allclose(qdd[1, 0], rhs(T, sol.y[:, -1])[3:], rtol=0, atol=1e-10)


def test_many_ticks_with_changing_torque_and_qdd_is_end_of_previous_interval():
    model = puma560_true()
    taus = torque_sequence(model, 30, seed=2)
    q, qd, qdd = drive(open_loop(), taus)
    q_ref, qd_ref, qdd_ref = rk4_run(model, Q0, QD0, taus)
    np.testing.assert_allclose(q[:, 0], q_ref, rtol=0, atol=1e-11)
    np.testing.assert_allclose(qd[:, 0], qd_ref, rtol=0, atol=1e-10)
    np.testing.assert_allclose(qdd[:, 0], qdd_ref, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(qdd[0, 0], 0.0)  # nothing has been integrated at k = 0
    # q̈[k] belongs to τ[k−1] at x[k]: it is not the acceleration under τ[k]
    k = 10
    under_tau_k = forward_dynamics(model, q[k, 0], qd[k, 0], taus[k])
    np.testing.assert_allclose(qdd[k, 0], forward_dynamics(model, q[k, 0], qd[k, 0], taus[k - 1]),
                               rtol=0, atol=1e-10)
    assert np.max(np.abs(qdd[k, 0] - under_tau_k)) > 1e-3


def test_outputs_do_not_depend_on_this_ticks_torque():
    plant = open_loop().diagram.blocks["plant"]
    assert all(p.depends_on == () for p in plant.output_ports.values())
    # changing τ at tick k changes nothing at tick k, only from k + 1 on
    model = puma560_true()
    taus = torque_sequence(model, 6, seed=3)
    other = taus.copy()
    other[3] += 50.0
    a, b = drive(open_loop(), taus), drive(open_loop(), other)
    for sa, sb in zip(a, b):
        np.testing.assert_array_equal(sa[:4], sb[:4])
        assert np.max(np.abs(sa[4:] - sb[4:])) > 0


def regulation_error(payload_mass: float, seconds: float = 3.0) -> float:
    """max |q − q_r| (rad) after ``seconds`` of computed torque (the nominal model, no payload)
    regulating a frictionless plant carrying ``payload_mass`` (kg) to a constant q_r."""
    q_r = np.array([0.2, 0.7, -2.9])
    d = build(T, {"qr": Constant(value=q_r), "zero": Constant(value=[0.0, 0.0, 0.0]),
                  "ct": ComputedTorque(), "plant": PumaPlant(q0=Q0, qd0=QD0, payload_mass=payload_mass,
                                                             coulomb=0.0, viscous=0.0)},
              ["qr.y -> ct.q_r", "zero.y -> ct.qd_r, ct.qdd_r", "plant.q -> ct.q",
               "plant.qd -> ct.qd", "ct.tau -> plant.tau"], record=["plant.q"])
    res = Simulator(d).run(seconds)
    return float(np.max(np.abs(res["plant.q"][-1, 0] - q_r)))


# With a perfect model eq. 5 is e'' + K_D e' + K_P e = 0, critically damped at 10 rad/s: after
# 3 s the error is (1 + 10 t) e^(−10 t) of the initial one, 2.5e-12 rad measured. A payload the
# model lacks leaves a steady offset instead: 9.0e-6 rad for 0.2 g, 4.5e-5 for 1 g.
REGULATED_WITHIN = 1e-9  # rad: 400x what a perfect model gives, 9000x below a 0.2 g mismatch


def test_plant_computed_torque_loop_builds_and_runs():
    """plant -> ComputedTorque -> plant is no algebraic loop: the plant has no feedthrough."""
    # a regulation task with a perfect model settles on q_r (eq. 5 with a step reference)
    assert regulation_error(0.0) < REGULATED_WITHIN


def test_a_payload_of_0_2_g_the_model_lacks_is_detected():
    """The tolerance above is tight enough to see a model off by 0.2 g of payload."""
    assert regulation_error(2e-4) > 1000 * REGULATED_WITHIN


class RowValues(Block):
    """Test-only source: batch row b outputs values[b] (per-row initial conditions)."""

    values = Param(kind="object")

    def setup(self):
        self.add_output("y", 3, depends_on=())

    def reset(self, ctx):
        ctx.y[...] = np.asarray(self.values)[: ctx.batch]


def test_initial_state_from_inputs():
    q_inits = np.array([[0.0, 0.785, -3.14], [0.3, 0.5, -2.5]])
    qd_inits = np.array([[0.1, 0.2, -0.3], [-0.4, 0.6, 0.9]])
    d = build(T, {"qi": RowValues(values=q_inits), "qdi": RowValues(values=qd_inits),
                  "tau": Constant(value=[0.0, 0.0, 0.0]), "plant": PumaPlant()},
              ["qi.y -> plant.q_init", "qdi.y -> plant.qd_init", "tau.y -> plant.tau"],
              record=["plant.q", "plant.qd"])
    sim = Simulator(d, batch=2)
    res = sim.run(steps=2)
    np.testing.assert_array_equal(res["plant.q"][0], q_inits)
    np.testing.assert_array_equal(res["plant.qd"][0], qd_inits)
    model = puma560_true()
    for b in range(2):
        q1, qd1 = rk4_sample(model, q_inits[b], qd_inits[b], np.zeros(3), T, 5)
        np.testing.assert_allclose(res["plant.q"][1, b], q1, atol=1e-12)
        np.testing.assert_allclose(res["plant.qd"][1, b], qd1, atol=1e-11)
    # a reset starts there again
    sim.reset()
    sim.step()
    np.testing.assert_array_equal(sim.signal("plant.q"), q_inits)


def test_initial_state_from_params_and_ports():
    plant = open_loop().diagram.blocks["plant"]
    assert "q_init" not in plant.inputs and "qd_init" not in plant.inputs
    q, qd, qdd = drive(open_loop(), [])
    np.testing.assert_array_equal(q[0, 0], Q0)
    np.testing.assert_array_equal(qd[0, 0], QD0)
    np.testing.assert_array_equal(qdd[0, 0], 0.0)
    free = PumaPlant()
    free._configure("p")
    assert {"tau", "q_init", "qd_init"} == set(free.inputs)
    with pytest.raises(DiagramError, match="both q0 and qd0"):
        build(T, {"tau": Inport(width=3), "plant": PumaPlant(q0=Q0)}, ["tau.y -> plant.tau"])


@pytest.mark.parametrize("bad,param", [({"coulomb": -1.0}, "coulomb"), ({"viscous": -1.0}, "viscous"),
                                       ({"coulomb": [1.0, 2.0]}, "coulomb"),
                                       ({"viscous": [1.0, -2.0, 3.0]}, "viscous")])
def test_bad_friction_names_the_parameter(bad, param):
    with pytest.raises(DiagramError) as info:
        open_loop(**bad)
    assert info.value.param == param


@pytest.mark.parametrize("params,model", [
    ({}, puma560_true(10.0, coulomb=5.0, viscous=8.0)),
    ({"payload_mass": 0.0, "coulomb": 0.0, "viscous": 0.0}, puma560_nominal()),
    ({"payload_mass": 0.0}, puma560_true(0.0)),
    ({"coulomb": 0.0, "viscous": 0.0}, puma560_true(10.0, coulomb=0.0, viscous=0.0)),
    ({"payload_mass": 3.0, "payload_point": [0.05, -0.02, 0.3], "coulomb": [1.0, 2.0, 3.0],
      "viscous": [4.0, 0.5, 2.0]},
     puma560_true(3.0, (0.05, -0.02, 0.3), coulomb=(1.0, 2.0, 3.0), viscous=(4.0, 0.5, 2.0))),
])
def test_parameters_reach_the_integrated_model(params, model):
    taus = torque_sequence(puma560_true(), 20, seed=4)
    q, qd, _ = drive(open_loop(**params), taus)
    q_ref, qd_ref, _ = rk4_run(model, Q0, QD0, taus)
    np.testing.assert_allclose(q[:, 0], q_ref, rtol=0, atol=1e-11)
    np.testing.assert_allclose(qd[:, 0], qd_ref, rtol=0, atol=1e-10)


def test_payload_and_friction_change_the_motion():
    taus = torque_sequence(puma560_true(), 100, seed=5)
    runs = {name: drive(open_loop(**p), taus)[0][:, 0] for name, p in {
        "true": {},
        "free": {"payload_mass": 0.0, "coulomb": 0.0, "viscous": 0.0},
        "payload_only": {"coulomb": 0.0, "viscous": 0.0},
        "friction_only": {"payload_mass": 0.0},
    }.items()}
    for name in ("true", "payload_only", "friction_only"):
        assert np.max(np.abs(runs[name] - runs["free"])) > 1e-2, name  # rad, over 0.5 s
    # the default payload sits at the wrist centre
    assert np.allclose(PumaPlant.param_specs()["payload_point"].default, [0, 0, PUMA560_WRIST_OFFSET])
