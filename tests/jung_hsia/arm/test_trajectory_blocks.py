"""Trajectory source blocks and WristPosition against blocks.jung_hsia.robot sampled directly.

The sources tabulate their trajectory (one period, or chunks of 1024 samples) and look rows
up; the outputs at tick k must equal the trajectory object evaluated at t = k·dt, across
chunk boundaries and period wraps.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from blocks.jung_hsia.arm import (CircleTrajectory, CompositeTrajectory, JointQuinticTrajectory,
                        JointSineTrajectory, WristPosition)
from blocks.core import Simulator, build
from blocks.library import Inport
from blocks.jung_hsia.robot import Circle, Composite, JointQuintic, JointSine, wrist_position

T = 0.005
PORTS = ("q_d", "qd_d", "qdd_d", "x_d")


def sample_block(block, steps, T=T, every=None):
    if every is not None:
        block = type(block)(**block._given_params, every=every)
    d = build(T, {"traj": block}, [], record=[f"traj.{p}" for p in PORTS])
    res = Simulator(d).run(steps=steps)
    return [res[f"traj.{p}"][:, 0] for p in PORTS]


def direct(traj, times):
    s = traj(times)
    return [s.q, s.qd, s.qdd, s.x]


def assert_same(got, expected, atol=1e-12):
    for g, e, name in zip(got, expected, PORTS):
        scale = max(1.0, float(np.max(np.abs(e))))
        np.testing.assert_allclose(g, e, rtol=0, atol=atol * scale, err_msg=name)


CASES = {
    # periodic with a whole number of samples: one table of 800 rows, wrapped twice
    "circle": (CircleTrajectory(radius=0.15, period=4.0), Circle(0.15, 4.0), 1700),
    # a period that is not a whole number of samples: chunks of 1024
    "circle_odd_period": (CircleTrajectory(radius=0.1, period=3.0013), Circle(0.1, 3.0013), 2100),
    "circle_centre": (CircleTrajectory(radius=0.05, period=2.0, centre=[0.5, -0.15, 0.9]),
                      Circle(0.05, 2.0, (0.5, -0.15, 0.9)), 1100),
    "composite": (CompositeTrajectory(radius=0.15, period=4.0), Composite(0.15, 4.0), 1700),
    "composite_16s": (CompositeTrajectory(), Composite(0.15, 16.0), 3300),
    "quintic": (JointQuinticTrajectory(q1=[0.5, 0.5, -2.5], duration=6.0),
                JointQuintic([0.0, math.pi / 4, -math.pi], [0.5, 0.5, -2.5], 6.0), 2500),
    "sine_equal_freq": (JointSineTrajectory(amplitude=[0.2, 0.1, 0.3], frequency=0.5, phase=[0, 1, 2]),
                        JointSine([0.2, 0.1, 0.3], 0.5, [0.0, math.pi / 4, -math.pi], [0, 1, 2]), 1100),
    "sine_mixed_freq": (JointSineTrajectory(amplitude=0.2, frequency=[0.25, 0.3, 0.7], offset=[0.1, 0.2, -2.0]),
                        JointSine(0.2, [0.25, 0.3, 0.7], [0.1, 0.2, -2.0]), 2100),
}


@pytest.mark.parametrize("case", list(CASES))
def test_source_equals_direct_sampling(case):
    block, traj, steps = CASES[case]
    assert steps > 1024
    got = sample_block(block, steps)
    assert_same(got, direct(traj, np.arange(steps) * T))


def test_the_circle_wraps_its_period_exactly():
    """Rows after the wrap are the first period's rows; they equal direct sampling too."""
    q, qd, qdd, x = sample_block(CircleTrajectory(), 1700)
    np.testing.assert_array_equal(q[800:1600], q[:800])
    t = np.array([799, 800, 801, 1599, 1600, 1699]) * T
    assert_same([a[[799, 800, 801, 1599, 1600, 1699]] for a in (q, qd, qdd, x)],
                direct(Circle(), t))


def test_slower_rate_samples_at_its_own_ticks():
    """every = 3: the source runs at 3T and holds its outputs in between."""
    block, traj, _ = CASES["quintic"]
    got = sample_block(block, 3200, every=3)
    held = (np.arange(3200) // 3) * 3 * T
    assert_same(got, direct(traj, held))


def test_wrist_position_block():
    rng = np.random.default_rng(0)
    d = build(T, {"q": Inport(width=3), "w": WristPosition()}, ["q.y -> w.q"], record=["w.x"])
    sim = Simulator(d, batch=5, engine="numpy")  # the block's numpy code (the C: test_engine.py)
    for _ in range(3):
        q = rng.uniform(-3, 3, size=(5, 3))
        sim.set_input("q.y", q)
        sim.step()
        np.testing.assert_array_equal(sim.signal("w.x"), wrist_position(q))


def test_circle_x_d_is_the_wrist_position_of_q_d():
    """Consistency of the source's own outputs: x_d = FK(q_d), q̇_d = d q_d/dt."""
    q, qd, qdd, x = sample_block(CircleTrajectory(), 900)
    np.testing.assert_allclose(wrist_position(q), x, atol=1e-12)
    # central differences are off by T²/6 times the next derivative: 4.9e-6 rad/s and
    # 9.2e-6 rad/s² measured (|q̇| up to 0.43, |q̈| up to 0.69)
    np.testing.assert_allclose((q[2:] - q[:-2]) / (2 * T), qd[1:-1], atol=2e-5)
    np.testing.assert_allclose((qd[2:] - qd[:-2]) / (2 * T), qdd[1:-1], atol=2e-5)
