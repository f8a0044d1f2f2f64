"""Wrist-centre kinematics: FK geometry, Jacobian, J'q', and the analytic inverse."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from blocks.jung_hsia.robot import (
    Q_NOMINAL,
    inverse_kinematics,
    jacobian,
    jacobian_dot_qdot,
    puma560_nominal,
    puma560_true,
    wrist_position,
)

NOMINAL = puma560_nominal()
Q0 = np.array(Q_NOMINAL)
D1, A2, D3, A3, D4 = 0.67183, 0.4318, 0.15005, 0.0203, 0.4318


def _near_nominal(n, spread=0.6, seed=0):
    rng = np.random.default_rng(seed)
    return Q0 + rng.uniform(-spread, spread, (n, 3))


def test_wrist_position_at_zero_and_nominal():
    np.testing.assert_allclose(wrist_position(np.zeros(3)), [A2 + A3, -D3, D1 + D4], atol=1e-12)
    # at (0, pi/4, -pi): upper arm up at 45 deg, forearm down at 45 deg
    r = math.sqrt(0.5)
    expected = [A2 * r - A3 * r + D4 * r, -D3, D1 + A2 * r - A3 * r - D4 * r]
    np.testing.assert_allclose(wrist_position(Q0), expected, atol=1e-12)


def test_wrist_distance_from_shoulder_depends_on_q3_only():
    q = _near_nominal(20, spread=2.0, seed=1)
    shoulder = np.array([0.0, 0.0, D1])
    dist = np.linalg.norm(wrist_position(q) - shoulder, axis=-1)
    forearm_sq = A3**2 + D4**2
    beta = math.atan2(D4, A3)
    planar_sq = A2**2 + forearm_sq + 2 * A2 * math.sqrt(forearm_sq) * np.cos(q[:, 2] + beta)
    np.testing.assert_allclose(dist**2, planar_sq + D3**2, rtol=1e-12)


def test_payload_does_not_change_kinematics():
    q = _near_nominal(5)
    np.testing.assert_array_equal(wrist_position(q), wrist_position(q, puma560_true()))


def test_kinematics_follow_model_geometry():
    longer = NOMINAL.with_changes(a=(0.0, 0.5, 0.0203))
    assert wrist_position(np.zeros(3), longer)[0] == pytest.approx(0.5 + A3)
    x = wrist_position(Q0 + 0.1, longer)
    np.testing.assert_allclose(inverse_kinematics(x, longer), Q0 + 0.1, atol=1e-10)


def test_jacobian_matches_finite_differences():
    q = _near_nominal(30, spread=3.0, seed=2)
    h = 1e-6
    numeric = np.stack(
        [(wrist_position(q + h * e) - wrist_position(q - h * e)) / (2 * h) for e in np.eye(3)],
        axis=-1,
    )
    assert jacobian(q).shape == (30, 3, 3)
    np.testing.assert_allclose(jacobian(q), numeric, rtol=0, atol=1e-9)
    np.testing.assert_allclose(jacobian(q[0]), jacobian(q)[0])


def test_jacobian_dot_qdot_matches_finite_differences():
    rng = np.random.default_rng(3)
    q = _near_nominal(30, spread=3.0, seed=3)
    qd = rng.uniform(-3, 3, (30, 3))
    h = 1e-6
    jq_plus = (jacobian(q + h * qd) @ qd[..., None])[..., 0]
    jq_minus = (jacobian(q - h * qd) @ qd[..., None])[..., 0]
    numeric = (jq_plus - jq_minus) / (2 * h)
    assert np.max(np.abs(numeric)) > 0.5
    np.testing.assert_allclose(jacobian_dot_qdot(q, qd), numeric, rtol=0, atol=1e-7)


def test_wrist_acceleration_is_j_qdd_plus_jdot_qd():
    """Second time derivative of FK along q(t) = q0 + qd t + qdd t^2 / 2, by differences."""
    rng = np.random.default_rng(4)
    q, qd, qdd = Q0, rng.normal(size=3), rng.normal(size=3)
    h = 1e-4

    def x(t):
        return wrist_position(q + qd * t + 0.5 * qdd * t**2)

    numeric = (x(h) - 2 * x(0.0) + x(-h)) / h**2
    analytic = jacobian(q) @ qdd + jacobian_dot_qdot(q, qd)
    np.testing.assert_allclose(analytic, numeric, rtol=0, atol=1e-6)


def test_ik_of_nominal_pose():
    np.testing.assert_allclose(inverse_kinematics(wrist_position(Q0)), Q0, atol=1e-12)


def test_ik_round_trip_near_circle():
    """Random reachable points within 0.25 m of the circle centre map back to themselves."""
    rng = np.random.default_rng(5)
    centre = wrist_position(Q0)
    direction = rng.normal(size=(200, 3))
    direction /= np.linalg.norm(direction, axis=-1, keepdims=True)
    x = centre + direction * rng.uniform(0, 0.25, (200, 1))
    q = inverse_kinematics(x)
    np.testing.assert_allclose(wrist_position(q), x, rtol=0, atol=1e-12)
    # and the solution is the nominal branch, close to the nominal pose
    assert np.all(np.abs(q - Q0) < 1.2)


@settings(max_examples=200, deadline=None)
@given(st.tuples(*[st.floats(-0.8, 0.8)] * 3))
def test_fk_ik_round_trip_on_branch(dq):
    q = Q0 + np.array(dq)
    np.testing.assert_allclose(inverse_kinematics(wrist_position(q)), q, rtol=0, atol=1e-9)


def test_ik_branch_is_elbow_up_and_in_front():
    q = inverse_kinematics(wrist_position(_near_nominal(50, spread=0.8, seed=6)))
    beta = math.atan2(D4, A3)
    assert np.all((q[:, 2] + beta < 0) & (q[:, 2] + beta > -math.pi))
    # In the arm's vertical plane (shoulder at the origin, X forward, Y up) the elbow lies
    # above the shoulder-wrist line and the wrist in front of the shoulder.
    c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
    c23, s23 = np.cos(q[:, 1] + q[:, 2]), np.sin(q[:, 1] + q[:, 2])
    wx, wy = A2 * c2 + A3 * c23 - D4 * s23, A2 * s2 + A3 * s23 + D4 * c23
    ex, ey = A2 * c2, A2 * s2
    assert np.all(wx > 0)
    assert np.all(wx * ey - wy * ex > 0)


def test_ik_batch_shapes():
    x = wrist_position(_near_nominal(4))
    assert inverse_kinematics(x).shape == (4, 3)
    assert inverse_kinematics(x[0]).shape == (3,)


@pytest.mark.parametrize(
    "point, reason",
    [
        ((2.0, 0.0, 0.7), "out of reach"),  # too far from the shoulder
        ((0.0, 0.05, 0.67), "shoulder offset"),  # inside the d3 cylinder round joint 1
        ((0.2, -0.15, 1.6), "out of reach"),  # above the shoulder, beyond a2 + |(a3, d4)|
    ],
)
def test_ik_rejects_unreachable_points(point, reason):
    with pytest.raises(ValueError, match=reason):
        inverse_kinematics(np.array(point))
    with pytest.raises(ValueError, match=reason):
        inverse_kinematics(np.array([wrist_position(Q0), point]))


@pytest.mark.parametrize("point", [[1e300, 0.0, 0.0], [1e300, 1e300, 1e300], [np.nan, 0.3, 0.5]])
def test_inverse_kinematics_of_huge_or_nan_points_is_out_of_reach_without_warnings(point):
    """A circle of radius 1e300 (a mutated diagram): one clear error, no numpy overflow warning."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="out of reach|unreachable"):
            inverse_kinematics(np.array(point))
