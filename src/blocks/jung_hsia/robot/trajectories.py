"""Desired trajectories for the 3-link arm, sampled at arbitrary times.

Each trajectory is a small immutable object; calling it with times t (s), a scalar or an
array of shape (n,), returns a :class:`JointTrajectory` of joint angles q (rad), velocities
qd (rad/s), accelerations qdd (rad/s^2) and the wrist-centre position x (m, base frame),
each of shape (n, 3) (or (3,) for a scalar t).

Cartesian paths (:class:`Circle`, :class:`Composite`) are mapped to joint space exactly:
q = IK(x) on the elbow-up branch of :func:`~blocks.jung_hsia.robot.kinematics.inverse_kinematics`,
q' = J^-1 x', q'' = J^-1 (x'' - J' q').  Joint-space sources compute x by forward kinematics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .kinematics import inverse_kinematics, jacobian, jacobian_dot_qdot, wrist_position
from .puma560 import Q_NOMINAL, ArmModel

__all__ = [
    "JointTrajectory",
    "quintic_scaling",
    "Circle",
    "Composite",
    "JointQuintic",
    "JointSine",
]


class JointTrajectory(NamedTuple):
    """Samples of a desired trajectory: q (rad), qd (rad/s), qdd (rad/s^2), x (m)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    x: np.ndarray


def quintic_scaling(u):
    """Rest-to-rest quintic s(u) = 10u^3 - 15u^4 + 6u^5 on [0, 1] and its first two derivatives.

    u is clipped to [0, 1], so s holds at 0 before and at 1 after; s' and s'' vanish at both
    ends, which makes piecewise paths built from it C^2.  Returns (s, ds/du, d2s/du2).
    """
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    s = u**3 * (10.0 + u * (-15.0 + 6.0 * u))
    ds = 30.0 * u**2 * (1.0 - u) ** 2
    dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    return s, ds, dds


def _times(t):
    t = np.asarray(t, dtype=float)
    if t.ndim > 1:
        raise ValueError(f"t must be a scalar or a 1-D array of times, got shape {t.shape}")
    return np.atleast_1d(t), t.ndim == 0


def _finish(traj: JointTrajectory, scalar: bool) -> JointTrajectory:
    return JointTrajectory(*(a[0] for a in traj)) if scalar else traj


def _joint_from_cartesian(x, xd, xdd, model) -> JointTrajectory:
    q = inverse_kinematics(x, model)
    jac = jacobian(q, model)
    qd = np.linalg.solve(jac, xd[..., None])[..., 0]
    qdd = np.linalg.solve(jac, (xdd - jacobian_dot_qdot(q, qd, model))[..., None])[..., 0]
    return JointTrajectory(q, qd, qdd, np.array(x))


def _centre(centre, model) -> np.ndarray:
    """The circle centre as a read-only (3,) array: `centre`, or the nominal wrist position."""
    c = wrist_position(np.array(Q_NOMINAL), model) if centre is None else np.array(centre, float)
    if c.shape != (3,):
        raise ValueError(f"centre must have shape (3,), got {c.shape}")
    c.setflags(write=False)
    return c


_Y, _Z = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])


def _circle_point(centre, radius, angle, rate, accel):
    """Point c + r (cos a y + sin a z) of the y-z circle, with its first two time derivatives
    for angle a(t) with a' = rate and a'' = accel (arrays of shape (n,))."""
    ca, sa = np.cos(angle)[:, None], np.sin(angle)[:, None]
    rate, accel = rate[:, None], accel[:, None]
    radial = ca * _Y + sa * _Z
    tangent = -sa * _Y + ca * _Z
    x = centre + radius * radial
    xd = radius * rate * tangent
    xdd = radius * (accel * tangent - rate**2 * radial)
    return x, xd, xdd


@dataclass(frozen=True)
class _OnCircle:
    """Fields, checks and IK mapping shared by the paths built on the paper's circle."""

    radius: float = 0.15
    period: float = 4.0
    centre: tuple | None = None
    model: ArmModel | None = field(default=None, repr=False)
    _c: np.ndarray = field(init=False, repr=False, compare=False)  # the resolved centre

    def __post_init__(self):
        if self.radius <= 0 or self.period <= 0:
            raise ValueError(f"{type(self).__name__}: radius and period must be positive")
        if self.centre is not None:  # a tuple keeps the object hashable and comparable
            object.__setattr__(self, "centre", tuple(_centre(self.centre, None).tolist()))
        object.__setattr__(self, "_c", _centre(self.centre, self.model))

    def cartesian(self, t):  # pragma: no cover - every path defines it
        raise NotImplementedError

    def __call__(self, t) -> JointTrajectory:
        t, scalar = _times(t)
        return _finish(_joint_from_cartesian(*self.cartesian(t), self.model), scalar)


@dataclass(frozen=True)
class Circle(_OnCircle):
    """The paper's circle: the wrist centre goes round a vertical circle at constant speed.

    x(t) = c + r (cos wt y^ + sin wt z^), w = 2 pi / period, in the base frame's y-z plane,
    with c the wrist position at q = (0, pi/4, -pi) unless `centre` is given.

    Args:
        radius: circle radius r, m.
        period: time for one revolution, s.
        centre: circle centre c (3,), m; None for the wrist position at (0, pi/4, -pi).
        model: arm whose kinematics map the path to joints (None: nominal PUMA 560).
    """

    def cartesian(self, t):
        """Wrist position, velocity and acceleration (m, m/s, m/s^2), each (n, 3), at t (s)."""
        t, _ = _times(t)
        w = 2.0 * math.pi / self.period
        return _circle_point(
            self._c, self.radius, w * t, np.full_like(t, w), 0.0 * t
        )


@dataclass(frozen=True)
class Composite(_OnCircle):
    """A periodic composite path (our definition; the paper's Table 2 does not give one).

    The period P is split into four equal segments of duration P/4, each traversed with the
    rest-to-rest quintic time scaling s(u) = 10u^3 - 15u^4 + 6u^5, u = (t - t_start) / (P/4):

    1. the circle of :class:`Circle` (same centre c and radius r, y-z plane) once round,
       counter-clockwise seen from +x: x = c + r (cos a y^ + sin a z^) with a = 2 pi s(u),
       from and back to V0 = c + r y^;
    2. a straight line V0 -> V1, x = V0 + (V1 - V0) s(u);
    3. a straight line V1 -> V2;
    4. a straight line V2 -> V0,

    where V_k = c + r (cos(2 pi k/3) y^ + sin(2 pi k/3) z^): the equilateral triangle inscribed
    in the circle.  The wrist stops (zero velocity and acceleration) at every junction, so the
    path is C^2 everywhere, including where it wraps round at t = P; it repeats with period P.
    Defaults: P = 16 s, r = 0.15 m, c = wrist position at q = (0, pi/4, -pi).

    Args:
        radius: circle radius r, m.
        period: P, s.
        centre: c (3,), m; None for the wrist position at (0, pi/4, -pi).
        model: arm whose kinematics map the path to joints (None: nominal PUMA 560).
    """

    period: float = 16.0
    _vertices: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        super().__post_init__()
        angles = 2.0 * math.pi * np.arange(3) / 3.0
        verts = self._c + self.radius * (np.cos(angles)[:, None] * _Y
                                         + np.sin(angles)[:, None] * _Z)
        verts.setflags(write=False)
        object.__setattr__(self, "_vertices", verts)

    @property
    def vertices(self) -> np.ndarray:
        """Triangle vertices V0, V1, V2 (3, 3), m (read-only)."""
        return self._vertices

    def cartesian(self, t):
        """Wrist position, velocity and acceleration (m, m/s, m/s^2), each (n, 3), at t (s)."""
        t, _ = _times(t)
        seg_time = self.period / 4.0
        phase = np.mod(t, self.period) / seg_time
        segment = np.minimum(phase.astype(int), 3)  # guards phase == 4 from rounding
        s, ds, dds = quintic_scaling(phase - segment)
        ds, dds = ds / seg_time, dds / seg_time**2  # d/dt of s(u(t))

        turn = 2.0 * math.pi
        x, xd, xdd = _circle_point(self._c, self.radius, turn * s, turn * ds, turn * dds)
        verts = self._vertices
        start, end = verts[segment - 1], verts[segment % 3]  # segment k > 0: V_{k-1} -> V_{k%3}
        chord = end - start
        line = segment > 0
        x[line] = (start + chord * s[:, None])[line]
        xd[line] = (chord * ds[:, None])[line]
        xdd[line] = (chord * dds[:, None])[line]
        return x, xd, xdd


def _vector3(value, name) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise ValueError(f"{name} must be a scalar or have shape (3,), got {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class JointQuintic:
    """Rest-to-rest joint-space move q0 -> q1 over `duration` s with the quintic s(t/duration).

    q(t) = q0 + (q1 - q0) s(t / duration); q0 is held for t < 0 and q1 for t > duration.

    Args:
        q0, q1: start and end joint angles (3,), rad.
        duration: move time, s (> 0).
        model: arm for the wrist position x (None: nominal PUMA 560).
    """

    q0: np.ndarray
    q1: np.ndarray
    duration: float
    model: ArmModel | None = field(default=None, repr=False)

    def __post_init__(self):
        if self.duration <= 0:
            raise ValueError("JointQuintic: duration must be positive")
        object.__setattr__(self, "q0", _vector3(self.q0, "q0"))
        object.__setattr__(self, "q1", _vector3(self.q1, "q1"))
        object.__setattr__(self, "duration", float(self.duration))

    def __call__(self, t) -> JointTrajectory:
        t, scalar = _times(t)
        s, ds, dds = quintic_scaling(t / self.duration)
        delta = self.q1 - self.q0
        q = self.q0 + delta * s[:, None]
        qd = delta * (ds / self.duration)[:, None]
        qdd = delta * (dds / self.duration**2)[:, None]
        return _finish(JointTrajectory(q, qd, qdd, wrist_position(q, self.model)), scalar)


@dataclass(frozen=True, eq=False)
class JointSine:
    """Independent sinusoids per joint: q(t) = offset + amplitude sin(2 pi f t + phase).

    Args:
        amplitude: (3,) or scalar, rad.
        frequency_hz: f, (3,) or scalar, Hz.
        offset: (3,) or scalar, rad (default: the nominal pose (0, pi/4, -pi)).
        phase: (3,) or scalar, rad.
        model: arm for the wrist position x (None: nominal PUMA 560).
    """

    amplitude: np.ndarray
    frequency_hz: np.ndarray
    offset: np.ndarray = Q_NOMINAL
    phase: np.ndarray = 0.0
    model: ArmModel | None = field(default=None, repr=False)

    def __post_init__(self):
        for name in ("amplitude", "frequency_hz", "offset", "phase"):
            object.__setattr__(self, name, _vector3(getattr(self, name), name))

    def __call__(self, t) -> JointTrajectory:
        t, scalar = _times(t)
        w = 2.0 * math.pi * self.frequency_hz
        arg = w * t[:, None] + self.phase
        sin, cos = np.sin(arg), np.cos(arg)
        q = self.offset + self.amplitude * sin
        qd = self.amplitude * w * cos
        qdd = -self.amplitude * w**2 * sin
        return _finish(JointTrajectory(q, qd, qdd, wrist_position(q, self.model)), scalar)
