"""The closed-form dynamics and the kinematics against roboticstoolbox-python (test-only)."""

import math

import numpy as np
import pytest

from blocks.jung_hsia.robot import (
    ArmModel,
    coriolis,
    coriolis_matrix,
    dynamics_terms,
    friction,
    gravity,
    inertia,
    inverse_dynamics,
    puma560_nominal,
    puma560_true,
    rne,
    wrist_position,
)

N_STATES = 120
TOL = 1e-10


@pytest.fixture(scope="module")
def rtb():
    import roboticstoolbox  # a declared test dependency: missing means failing, not skipping

    return roboticstoolbox


def _rtb_arm(rtb, payload=None):
    """The first three links of rtb's Puma560, with its armature but without its friction."""
    robot = rtb.DHRobot([link.copy() for link in rtb.models.DH.Puma560().links[:3]])
    if payload is not None:
        # payload() must come before nofriction(): in rtb 1.5 the copy nofriction() makes
        # still points ee_links at the original links, so a later payload() is lost.
        robot.payload(*payload)
    robot = robot.nofriction(coulomb=True, viscous=True)
    for link in robot.links:
        assert link.B == 0 and not np.any(link.Tc)
    return robot


def _rtb_from_model(rtb, model: ArmModel):
    links = [
        rtb.RevoluteDH(
            d=model.d[i],
            a=model.a[i],
            alpha=model.alpha[i],
            m=model.mass[i],
            r=model.com[i],
            I=model.inertia[i],
            Jm=model.motor_inertia[i],
            G=1.0,
        )
        for i in range(3)
    ]
    robot = rtb.DHRobot(links)
    if model.payload_mass:
        robot.payload(model.payload_mass, model.payload_point)
    return robot


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(20240601)
    q = rng.uniform(-math.pi, math.pi, (N_STATES, 3))
    qd = rng.uniform(-3.0, 3.0, (N_STATES, 3))
    qdd = rng.uniform(-10.0, 10.0, (N_STATES, 3))
    return q, qd, qdd


def _random_model(rng) -> ArmModel:
    """A PUMA-shaped arm with arbitrary masses, COMs, full inertia tensors and offsets."""
    inertias = []
    for _ in range(3):
        a = rng.normal(size=(3, 3))
        inertias.append(a @ a.T * 0.1)
    return ArmModel(
        d=(0.5 + rng.uniform(0, 0.3), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)),
        a=(rng.uniform(-0.1, 0.1), 0.3 + rng.uniform(0, 0.3), rng.uniform(-0.1, 0.1)),
        alpha=(math.pi / 2, 0.0, -math.pi / 2),
        mass=rng.uniform(0.5, 20.0, 3),
        com=rng.uniform(-0.3, 0.3, (3, 3)),
        inertia=np.array(inertias),
        motor_inertia=rng.uniform(0.0, 3.0, 3),
        payload_mass=rng.uniform(1.0, 10.0),
        payload_point=rng.uniform(-0.4, 0.4, 3),
        wrist_offset=0.3 + rng.uniform(0, 0.2),
    )


def _compare(robot, model, states):
    q, qd, qdd = states
    d_all, h_all, g_all = dynamics_terms(model, q, qd)
    tau_all = inverse_dynamics(model, q, qd, qdd) - friction(model, qd)
    for k in range(len(q)):
        np.testing.assert_allclose(inertia(model, q[k]), robot.inertia(q[k]), rtol=0, atol=TOL)
        np.testing.assert_allclose(d_all[k], robot.inertia(q[k]), rtol=0, atol=TOL)
        c_ref = robot.coriolis(q[k], qd[k])
        np.testing.assert_allclose(coriolis_matrix(model, q[k], qd[k]), c_ref, rtol=0, atol=TOL)
        np.testing.assert_allclose(coriolis(model, q[k], qd[k]), c_ref @ qd[k], rtol=0, atol=TOL)
        np.testing.assert_allclose(h_all[k], c_ref @ qd[k], rtol=0, atol=TOL)
        # rtb's default gravity vector (0, 0, -9.81) points down -z0, as in our model
        np.testing.assert_allclose(gravity(model, q[k]), robot.gravload(q[k]), rtol=0, atol=TOL)
        np.testing.assert_allclose(g_all[k], robot.gravload(q[k]), rtol=0, atol=TOL)
        np.testing.assert_allclose(tau_all[k], robot.rne(q[k], qd[k], qdd[k]), rtol=0, atol=TOL)


def test_nominal_matches_rtb(rtb, states):
    model = puma560_nominal()
    robot = _rtb_arm(rtb)
    np.testing.assert_allclose(
        model.motor_inertia, [link.Jm * link.G**2 for link in robot.links], rtol=1e-14
    )
    _compare(robot, model, states)


def test_true_plant_matches_rtb_with_payload(rtb, states):
    model = puma560_true()
    robot = _rtb_arm(rtb, payload=(10.0, [0.0, 0.0, 0.4318]))
    assert robot.links[2].m == pytest.approx(4.8 + 10.0)
    _compare(robot, model, states)


def test_payload_changes_the_dynamics(rtb, states):
    """Guards the comparison above: the payload must be visible in rtb's torques."""
    q, qd, qdd = states
    robot = _rtb_arm(rtb)
    model = puma560_true()
    tau = inverse_dynamics(model, q[0], qd[0], qdd[0]) - friction(model, qd[0])
    assert np.max(np.abs(tau - robot.rne(q[0], qd[0], qdd[0]))) > 1.0


def test_random_arms_match_rtb(rtb, states):
    rng = np.random.default_rng(7)
    small = tuple(s[:25] for s in states)
    for _ in range(4):
        model = _random_model(rng)
        _compare(_rtb_from_model(rtb, model), model, small)


def test_rne_matches_rtb(rtb, states):
    q, qd, qdd = (s[:30] for s in states)
    model = puma560_true(coulomb=0.0, viscous=0.0)
    robot = _rtb_arm(rtb, payload=(10.0, [0.0, 0.0, 0.4318]))
    tau = rne(model, q, qd, qdd)
    ref = np.array([robot.rne(*row) for row in zip(q, qd, qdd)])
    np.testing.assert_allclose(tau, ref, rtol=0, atol=TOL)


def test_wrist_position_matches_rtb_fkine(rtb, states):
    """rtb's 6-link Puma560 has its frame-6 origin at the wrist centre (a4..a6 = d5 = d6 = 0)."""
    robot = rtb.models.DH.Puma560()
    q = states[0][:50]
    x = wrist_position(q)
    for k in range(len(q)):
        ref = robot.fkine(np.r_[q[k], 0.3, -0.2, 0.1]).t
        np.testing.assert_allclose(x[k], ref, rtol=0, atol=1e-12)
