"""Structural properties of the closed-form dynamics, and agreement with the reference RNE."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from blocks.jung_hsia.robot import (
    ArmModel,
    coriolis,
    coriolis_matrix,
    dynamics_terms,
    forward_dynamics,
    friction,
    gravity,
    inertia,
    inverse_dynamics,
    kinetic_energy,
    potential_energy,
    puma560_nominal,
    puma560_true,
    rne,
)

NOMINAL = puma560_nominal()
TRUE = puma560_true()
MODELS = pytest.mark.parametrize("model", [NOMINAL, TRUE], ids=["nominal", "true"])

angles = arrays(np.float64, 3, elements=st.floats(-math.pi, math.pi))
rates = arrays(np.float64, 3, elements=st.floats(-5.0, 5.0))
accels = arrays(np.float64, 3, elements=st.floats(-50.0, 50.0))


def _states(n, seed=0):
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(-math.pi, math.pi, (n, 3)),
        rng.uniform(-3.0, 3.0, (n, 3)),
        rng.uniform(-10.0, 10.0, (n, 3)),
    )


# --- model parameters -------------------------------------------------------------------------
def test_parameters_are_the_specified_ones():
    np.testing.assert_allclose(NOMINAL.d, [0.67183, 0.0, 0.15005], atol=1e-12)
    np.testing.assert_allclose(NOMINAL.a, [0.0, 0.4318, 0.0203])
    np.testing.assert_allclose(NOMINAL.alpha, [math.pi / 2, 0.0, -math.pi / 2])
    np.testing.assert_allclose(NOMINAL.motor_inertia, [0.784, 2.325, 0.577], atol=5e-4)
    assert NOMINAL.payload_mass == 0.0 and not NOMINAL.has_friction
    assert TRUE.payload_mass == 10.0
    np.testing.assert_allclose(TRUE.payload_point, [0.0, 0.0, 0.4318])
    np.testing.assert_allclose(TRUE.coulomb, [5.0] * 3)
    np.testing.assert_allclose(TRUE.viscous, [8.0] * 3)


def test_model_is_immutable():
    with pytest.raises(AttributeError):
        NOMINAL.payload_mass = 3.0
    with pytest.raises(ValueError):
        NOMINAL.mass[1] = 0.0
    changed = TRUE.with_changes(payload_mass=2.0)
    assert changed.payload_mass == 2.0 and TRUE.payload_mass == 10.0


def test_model_copies_its_inputs():
    mass = np.array([0.0, 17.4, 4.8])
    model = NOMINAL.with_changes(mass=mass)
    mass[1] = 100.0
    assert model.mass[1] == 17.4


@pytest.mark.parametrize(
    "changes",
    [
        {"alpha": (0.0, 0.0, 0.0)},
        {"mass": (1.0, -1.0, 1.0)},
        {"com": (0.0, 0.0)},
        {"inertia": np.array([np.eye(3), np.eye(3), [[1, 1, 0], [0, 1, 0], [0, 0, 1]]])},
        {"payload_mass": -1.0},
        {"viscous": (1.0, -1.0, 0.0)},
        {"gravity": math.nan},
    ],
)
def test_model_rejects_bad_parameters(changes):
    with pytest.raises(ValueError):
        NOMINAL.with_changes(**changes)


def test_payload_and_friction_are_configurable():
    model = puma560_true(payload_mass=2.0, payload_point=(0, 0, 0.1), coulomb=(1, 2, 3), viscous=0)
    np.testing.assert_allclose(friction(model, [1.0, -1.0, 0.0]), [1.0, -2.0, 0.0])
    heavy = puma560_true(payload_mass=20.0)
    q = np.array([0.0, 0.3, -2.0])
    assert gravity(heavy, q)[1] > gravity(TRUE, q)[1] > gravity(NOMINAL, q)[1]


# --- friction ---------------------------------------------------------------------------------
def test_friction_law():
    qd = np.array([[2.0, -0.5, 0.0], [0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(
        friction(TRUE, qd), [[5 + 16.0, -5 - 4.0, 0.0], [0.0, 0.0, 0.0]]
    )
    np.testing.assert_array_equal(friction(NOMINAL, qd), np.zeros((2, 3)))


# --- shapes -----------------------------------------------------------------------------------
@MODELS
def test_batch_agrees_with_single(model):
    q, qd, qdd = _states(5)
    tau = inverse_dynamics(model, q, qd, qdd)
    assert inertia(model, q).shape == (5, 3, 3)
    assert coriolis_matrix(model, q, qd).shape == (5, 3, 3)
    for k in range(5):
        assert inertia(model, q[k]).shape == (3, 3)
        np.testing.assert_allclose(inertia(model, q[k]), inertia(model, q)[k], rtol=0, atol=1e-13)
        np.testing.assert_allclose(inverse_dynamics(model, q[k], qd[k], qdd[k]), tau[k])
        np.testing.assert_allclose(
            forward_dynamics(model, q[k], qd[k], tau[k]),
            forward_dynamics(model, q, qd, tau)[k],
        )
    assert kinetic_energy(model, q, qd).shape == (5,)
    assert potential_energy(model, q).shape == (5,)
    assert np.shape(kinetic_energy(model, q[0], qd[0])) == ()


def test_rejects_wrong_width():
    with pytest.raises(ValueError, match="shape"):
        inertia(NOMINAL, np.zeros(4))
    with pytest.raises(ValueError, match="shape"):
        forward_dynamics(NOMINAL, np.zeros(3), np.zeros((2, 2)), np.zeros(3))


# --- structure --------------------------------------------------------------------------------
@MODELS
def test_inertia_symmetric_positive_definite(model):
    q = _states(200, seed=1)[0]
    d = inertia(model, q)
    np.testing.assert_allclose(d, np.swapaxes(d, 1, 2), rtol=0, atol=1e-13)
    assert np.all(np.linalg.eigvalsh(d) > 0.1)


@MODELS
def test_d_dot_minus_2c_is_skew_symmetric(model):
    q, qd, _ = _states(50, seed=2)
    h = 1e-6
    d_dot = (inertia(model, q + h * qd) - inertia(model, q - h * qd)) / (2 * h)
    n = d_dot - 2 * coriolis_matrix(model, q, qd)
    assert np.max(np.abs(n)) > 0.1  # not trivially zero
    np.testing.assert_allclose(n + np.swapaxes(n, 1, 2), 0.0, atol=1e-7)


@MODELS
def test_coriolis_matrix_times_qd_is_coriolis(model):
    q, qd, _ = _states(50, seed=3)
    np.testing.assert_allclose(
        (coriolis_matrix(model, q, qd) @ qd[..., None])[..., 0],
        coriolis(model, q, qd),
        rtol=0,
        atol=1e-12,
    )


@MODELS
def test_coriolis_is_quadratic_in_qd(model):
    q, qd, _ = _states(20, seed=4)
    np.testing.assert_allclose(coriolis(model, q, 3 * qd), 9 * coriolis(model, q, qd), atol=1e-11)
    np.testing.assert_allclose(coriolis(model, q, -qd), coriolis(model, q, qd), atol=1e-12)


@MODELS
def test_gravity_is_gradient_of_potential(model):
    q = _states(30, seed=5)[0]
    h = 1e-6
    grad = np.stack(
        [
            (potential_energy(model, q + h * e) - potential_energy(model, q - h * e)) / (2 * h)
            for e in np.eye(3)
        ],
        axis=-1,
    )
    np.testing.assert_allclose(gravity(model, q), grad, rtol=0, atol=1e-6)


def test_potential_energy_absolute():
    """At q = 0 the links' COM heights follow from the DH table directly."""
    d1, d3 = NOMINAL.d[0], NOMINAL.d[2]
    # frame 1 y axis is vertical: link 2 COM height d1 + r2y, link 3 COM height d1 + r3z
    expected = 9.81 * (17.4 * (d1 + 0.006) + 4.8 * (d1 + 0.070))
    assert potential_energy(NOMINAL, np.zeros(3)) == pytest.approx(expected, rel=1e-12)
    assert potential_energy(TRUE, np.zeros(3)) == pytest.approx(
        expected + 9.81 * 10.0 * (d1 + 0.4318), rel=1e-12
    )
    assert d3 > 0  # the offset does not change heights at q = 0


def test_gravity_is_independent_of_q1_and_zero_on_joint_1():
    q = _states(10, seed=6)[0]
    g = gravity(TRUE, q)
    np.testing.assert_allclose(g[:, 0], 0.0, atol=1e-12)
    q_turned = q.copy()
    q_turned[:, 0] += 1.3
    np.testing.assert_allclose(gravity(TRUE, q_turned), g, atol=1e-12)


def test_kinetic_energy_definition():
    q, qd, _ = _states(10, seed=7)
    expected = 0.5 * np.einsum("bi,bij,bj->b", qd, inertia(TRUE, q), qd)
    np.testing.assert_allclose(kinetic_energy(TRUE, q, qd), expected)
    assert np.all(kinetic_energy(TRUE, q, qd) > 0)


def test_dynamics_terms_agree_with_separate_functions():
    q, qd, _ = _states(10, seed=8)
    d, h, g = dynamics_terms(TRUE, q, qd)
    np.testing.assert_allclose(d, inertia(TRUE, q))
    np.testing.assert_allclose(h, coriolis(TRUE, q, qd))
    np.testing.assert_allclose(g, gravity(TRUE, q))


# --- reference implementation -----------------------------------------------------------------
@MODELS
def test_rne_equals_closed_form(model):
    q, qd, qdd = _states(40, seed=9)
    np.testing.assert_allclose(
        rne(model, q, qd, qdd), inverse_dynamics(model, q, qd, qdd), rtol=0, atol=1e-10
    )


def test_rne_without_gravity():
    q, qd, qdd = _states(10, seed=10)
    np.testing.assert_allclose(
        rne(TRUE, q, qd, qdd, gravity=False),
        inverse_dynamics(TRUE, q, qd, qdd) - gravity(TRUE, q),
        rtol=0,
        atol=1e-10,
    )


def test_rne_equals_closed_form_on_arbitrary_arm():
    rng = np.random.default_rng(11)
    a = rng.normal(size=(3, 3, 3))
    model = NOMINAL.with_changes(
        d=(0.7, 0.05, -0.1),
        a=(0.03, 0.5, -0.04),
        mass=(2.0, 9.0, 3.0),
        com=rng.uniform(-0.3, 0.3, (3, 3)),
        inertia=a @ np.swapaxes(a, 1, 2) * 0.05,
        payload_mass=3.0,
        payload_point=(0.1, -0.05, 0.3),
        coulomb=(1.0, 2.0, 3.0),
        viscous=(0.5, 0.6, 0.7),
    )
    q, qd, qdd = _states(20, seed=12)
    np.testing.assert_allclose(
        rne(model, q, qd, qdd), inverse_dynamics(model, q, qd, qdd), rtol=0, atol=1e-10
    )


# --- forward dynamics ---------------------------------------------------------------------------
@settings(max_examples=150, deadline=None)
@given(q=angles, qd=rates, qdd=accels)
def test_forward_inverts_inverse_dynamics(q, qd, qdd):
    for model in (NOMINAL, TRUE):
        tau = inverse_dynamics(model, q, qd, qdd)
        np.testing.assert_allclose(forward_dynamics(model, q, qd, tau), qdd, rtol=0, atol=1e-9)


@MODELS
def test_forward_dynamics_batch_round_trip(model):
    q, qd, qdd = _states(100, seed=13)
    tau = inverse_dynamics(model, q, qd, qdd)
    np.testing.assert_allclose(forward_dynamics(model, q, qd, tau), qdd, rtol=0, atol=1e-10)


def test_arm_at_rest_under_gravity_torque_stays():
    q = _states(10, seed=14)[0]
    qd = np.zeros_like(q)
    np.testing.assert_allclose(forward_dynamics(TRUE, q, qd, gravity(TRUE, q)), 0.0, atol=1e-12)
    # and without support it falls: joint 2 accelerates against its gravity torque
    qdd = forward_dynamics(TRUE, q, qd, np.zeros_like(q))
    assert np.all(np.einsum("bi,bi->b", qdd, gravity(TRUE, q)) < 0)


def _rk4(model, q, qd, dt, steps):
    zero = np.zeros_like(q)

    def f(q, qd):
        return qd, forward_dynamics(model, q, qd, zero)

    energies = [kinetic_energy(model, q, qd) + potential_energy(model, q)]
    kinetic = [kinetic_energy(model, q, qd)]
    for _ in range(steps):
        k1 = f(q, qd)
        k2 = f(q + dt / 2 * k1[0], qd + dt / 2 * k1[1])
        k3 = f(q + dt / 2 * k2[0], qd + dt / 2 * k2[1])
        k4 = f(q + dt * k3[0], qd + dt * k3[1])
        q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        energies.append(kinetic_energy(model, q, qd) + potential_energy(model, q))
        kinetic.append(kinetic_energy(model, q, qd))
    return np.array(energies), np.array(kinetic)


@pytest.mark.parametrize(
    "model", [NOMINAL, puma560_true(coulomb=0.0, viscous=0.0)], ids=["nominal", "payload"]
)
def test_energy_conserved_by_unforced_frictionless_arm(model):
    q, qd, _ = _states(6, seed=15)
    energy, kinetic = _rk4(model, q, qd, dt=1e-3, steps=3000)
    scale = kinetic.max(axis=0)  # drift relative to the energy that is actually exchanged
    assert np.all(scale > 1.0)
    drift = np.abs(energy - energy[0]).max(axis=0) / scale
    # RK4 at 1 ms over 3 s: 2.7e-12 (nominal) and 1.5e-10 (payload) measured
    assert np.all(drift < 1e-8), drift


def test_friction_dissipates_energy():
    model = puma560_true()
    q, qd, _ = _states(4, seed=16)
    energy, _ = _rk4(model, q, qd, dt=1e-3, steps=500)
    assert np.all(energy[-1] < energy[0] - 1.0)
