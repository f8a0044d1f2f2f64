"""Desired trajectories: derivatives, geometry, periodicity and smoothness."""

import math

import numpy as np
import pytest

from blocks.jung_hsia.robot import (
    Q_NOMINAL,
    Circle,
    Composite,
    JointQuintic,
    JointSine,
    JointTrajectory,
    quintic_scaling,
    wrist_position,
)

CENTRE = wrist_position(np.array(Q_NOMINAL))
TRAJECTORIES = {
    "circle": Circle(),
    "composite": Composite(),
    "quintic": JointQuintic((0.0, 0.5, -2.0), (0.4, 0.9, -2.6), duration=2.0),
    "sine": JointSine((0.2, 0.3, 0.25), (0.5, 0.25, 0.4), phase=(0.0, 1.0, 2.0)),
}
ALL = pytest.mark.parametrize("traj", TRAJECTORIES.values(), ids=TRAJECTORIES.keys())


def _sample_times(traj, n=200, seed=0):
    """Random times over two periods (or around a quintic's move), avoiding the exact joints
    of piecewise definitions, where one-sided differences would straddle a junction."""
    rng = np.random.default_rng(seed)
    span = 2 * getattr(traj, "period", 4.0)
    t = rng.uniform(-0.5, span, n)
    if isinstance(traj, Composite):
        seg = traj.period / 4
        t = t[np.abs(t / seg - np.round(t / seg)) > 1e-3]
    return t


@ALL
def test_shapes(traj):
    out = traj(np.linspace(0.0, 1.0, 7))
    assert isinstance(out, JointTrajectory)
    for a in out:
        assert a.shape == (7, 3)
    single = traj(0.3)
    for a, b in zip(single, traj(np.array([0.3]))):
        assert a.shape == (3,)
        np.testing.assert_allclose(a, b[0])
    with pytest.raises(ValueError):
        traj(np.zeros((2, 2)))


@ALL
def test_velocity_is_derivative_of_position(traj):
    t, h = _sample_times(traj), 1e-5
    numeric = (traj(t + h).q - traj(t - h).q) / (2 * h)
    np.testing.assert_allclose(traj(t).qd, numeric, rtol=0, atol=1e-7)


@ALL
def test_acceleration_is_derivative_of_velocity(traj):
    t, h = _sample_times(traj, seed=1), 1e-5
    numeric = (traj(t + h).qd - traj(t - h).qd) / (2 * h)
    np.testing.assert_allclose(traj(t).qdd, numeric, rtol=0, atol=1e-6)


@ALL
def test_x_is_forward_kinematics_of_q(traj):
    out = traj(_sample_times(traj, seed=2))
    np.testing.assert_allclose(out.x, wrist_position(out.q), rtol=0, atol=1e-12)


@ALL
def test_trajectory_moves(traj):
    out = traj(np.linspace(0.0, 8.0, 400))
    assert np.ptp(out.q, axis=0).max() > 0.1
    assert np.abs(out.qd).max() > 0.1 and np.abs(out.qdd).max() > 0.1


@pytest.mark.parametrize("traj", [Circle(), Composite(), Circle(period=3.0, radius=0.1)])
def test_periodic(traj):
    t = np.linspace(0.0, traj.period, 50)
    a, b = traj(t), traj(t + traj.period)
    for u, v in zip(a, b):
        np.testing.assert_allclose(u, v, rtol=0, atol=1e-9)


def test_circle_geometry():
    circle = Circle(radius=0.15, period=4.0)
    t = np.linspace(0.0, 4.0, 101)
    out = circle(t)
    rel = out.x - CENTRE
    np.testing.assert_allclose(rel[:, 0], 0.0, atol=1e-12)  # in the y-z plane through c
    np.testing.assert_allclose(np.linalg.norm(rel, axis=-1), 0.15, atol=1e-12)
    np.testing.assert_allclose(rel[0], [0.0, 0.15, 0.0], atol=1e-12)  # starts at c + r y
    np.testing.assert_allclose(rel[25], [0.0, 0.0, 0.15], atol=1e-12)  # a quarter later: c + r z
    x, xd, xdd = circle.cartesian(t)
    np.testing.assert_allclose(np.linalg.norm(xd, axis=-1), 0.15 * 2 * math.pi / 4.0)
    np.testing.assert_allclose(out.x, x)


def test_circle_centre_is_configurable():
    c = CENTRE + np.array([0.0, 0.05, -0.05])
    out = Circle(centre=c)(np.linspace(0, 4, 9))
    np.testing.assert_allclose(np.linalg.norm(out.x - c, axis=-1), 0.15, atol=1e-12)


def test_quintic_scaling():
    u = np.array([-1.0, 0.0, 0.5, 1.0, 2.0])
    s, ds, dds = quintic_scaling(u)
    np.testing.assert_allclose(s, [0.0, 0.0, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(ds, [0.0, 0.0, 1.875, 0.0, 0.0])
    np.testing.assert_allclose(dds, [0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-12)


def test_composite_waypoints():
    comp = Composite(period=16.0, radius=0.15)
    seg = 4.0
    verts = comp.vertices
    rel = verts - CENTRE
    np.testing.assert_allclose(np.linalg.norm(rel, axis=-1), 0.15, atol=1e-12)
    np.testing.assert_allclose(rel[:, 0], 0.0, atol=1e-12)
    side = np.linalg.norm(verts - np.roll(verts, 1, axis=0), axis=-1)
    np.testing.assert_allclose(side, 0.15 * math.sqrt(3))  # equilateral
    x = comp(np.array([0.0, seg, 2 * seg, 3 * seg, 4 * seg])).x
    np.testing.assert_allclose(x, verts[[0, 0, 1, 2, 0]], atol=1e-12)
    # the first quarter goes round the circle: at its middle the wrist is opposite V0
    np.testing.assert_allclose(comp(seg / 2).x, CENTRE - [0.0, 0.15, 0.0], atol=1e-12)
    # the line segments are straight
    t = np.linspace(seg, 2 * seg, 30)
    d = comp(t).x - verts[0]
    chord = verts[1] - verts[0]
    np.testing.assert_allclose(np.cross(d, chord), 0.0, atol=1e-12)


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_composite_is_c2_at_junctions(k):
    """Position, velocity and acceleration continuous at t = k P/4 (k = 4: the wrap-round),
    and the wrist at rest there."""
    comp = Composite()
    tj = k * comp.period / 4
    eps = 1e-7
    before, at, after = comp(tj - eps), comp(tj), comp(tj + eps)
    for a, b, c in zip(before, at, after):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)
        np.testing.assert_allclose(c, b, rtol=0, atol=1e-6)
    np.testing.assert_allclose(at.qd, 0.0, atol=1e-12)
    np.testing.assert_allclose(at.qdd, 0.0, atol=1e-12)
    _, xd, xdd = comp.cartesian(np.array([tj - eps, tj + eps]))
    np.testing.assert_allclose(xd, 0.0, atol=1e-9)
    np.testing.assert_allclose(xdd, 0.0, atol=1e-5)


def test_composite_has_a_jerk_jump_but_no_acceleration_jump():
    """The acceleration is continuous at a junction but its slope is not: C^2, not C^3.
    This guards test_composite_is_c2_at_junctions against being satisfied vacuously."""
    comp = Composite()
    tj, h = comp.period / 4, 1e-3
    _, _, a = comp.cartesian(np.array([tj - h, tj, tj + h]))
    left, right = (a[1] - a[0]) / h, (a[2] - a[1]) / h
    assert np.linalg.norm(left - right) > 1e-3
    np.testing.assert_allclose(a[1], 0.0, atol=1e-12)


def test_joint_quintic_holds_outside_the_move():
    move = TRAJECTORIES["quintic"]
    out = move(np.array([-1.0, 0.0, 2.0, 5.0]))
    np.testing.assert_allclose(out.q[[0, 1]], [move.q0, move.q0])
    np.testing.assert_allclose(out.q[[2, 3]], [move.q1, move.q1])
    np.testing.assert_allclose(out.qd, 0.0, atol=1e-12)
    np.testing.assert_allclose(out.qdd, 0.0, atol=1e-12)
    mid = move(1.0)
    np.testing.assert_allclose(mid.q, (move.q0 + move.q1) / 2)


def test_joint_sine_values():
    sine = JointSine(amplitude=0.2, frequency_hz=0.5, offset=(0.1, 0.2, -2.0), phase=0.0)
    out = sine(np.array([0.0, 0.5]))  # a quarter period apart
    np.testing.assert_allclose(out.q[0], [0.1, 0.2, -2.0])
    np.testing.assert_allclose(out.q[1], [0.3, 0.4, -1.8])
    np.testing.assert_allclose(out.qd[0], [0.2 * math.pi] * 3)
    np.testing.assert_allclose(out.qdd[1], [-0.2 * math.pi**2] * 3)


def test_invalid_arguments():
    with pytest.raises(ValueError):
        Circle(radius=-1.0)
    with pytest.raises(ValueError):
        Composite(period=0.0)
    with pytest.raises(ValueError):
        JointQuintic((0, 0, 0), (1, 1, 1), duration=0.0)
    with pytest.raises(ValueError):
        JointSine(amplitude=(1.0, 2.0), frequency_hz=1.0)
    with pytest.raises(ValueError):
        Circle(centre=(0.0, 0.0))
