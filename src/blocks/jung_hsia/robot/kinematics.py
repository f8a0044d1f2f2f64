"""Wrist-centre kinematics of the 3-link arm: forward, Jacobian, J'q', and analytic inverse.

The wrist centre is the origin of DH frame 4, the point (0, 0, d4) of frame 3 (d4 =
``model.wrist_offset`` = 0.4318 m on the PUMA 560).  Positions are in m in the base frame,
joint angles in rad.  All functions accept (3,) or (..., 3) arrays.  The payload does not
change the kinematics; only the DH lengths of the model are used.

Geometry, in DH frame 1 (turned by q1 about the vertical z0; its y axis points up) and measured
from the joint-1 axis at the shoulder height d1, the wrist is at

    X = a1 + a2 cos q2 + a3 cos(q2+q3) - d4 sin(q2+q3)      (horizontal, in the arm's plane)
    Y =      a2 sin q2 + a3 sin(q2+q3) + d4 cos(q2+q3)      (vertical)
    Z = d2 + d3                                             (the shoulder offset)

and in the base frame x = (cos q1 X + sin q1 Z, sin q1 X - cos q1 Z, d1 + Y).
"""

from __future__ import annotations

import numpy as np

from .puma560 import ArmModel, puma560_nominal

__all__ = ["wrist_position", "jacobian", "jacobian_dot_qdot", "inverse_kinematics"]

_DEFAULT = puma560_nominal()


def _geometry(model: ArmModel | None):
    m = _DEFAULT if model is None else model
    return m.a[0], m.a[1], m.a[2], m.d[0], m.d[1] + m.d[2], m.wrist_offset


def _angles(q):
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != 3:
        raise ValueError(f"q must have shape (3,) or (batch, 3), got {q.shape}")
    q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2]
    return np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2), np.cos(q2 + q3), np.sin(q2 + q3)


def _planar(model, c2, s2, c23, s23):
    """X, Y and the forearm terms U = dY/dq3, V = -dX/dq3 of the wrist in frame 1."""
    a1, a2, a3, _, _, d4 = _geometry(model)
    u = a3 * c23 - d4 * s23
    v = a3 * s23 + d4 * c23
    return a1 + a2 * c2 + u, a2 * s2 + v, u, v


def wrist_position(q, model: ArmModel | None = None) -> np.ndarray:
    """Wrist-centre position (m, base frame), shape (..., 3), for joint angles q (rad)."""
    c1, s1, c2, s2, c23, s23 = _angles(q)
    _, _, _, d1, z_off, _ = _geometry(model)
    x, y, _, _ = _planar(model, c2, s2, c23, s23)
    return np.stack((c1 * x + s1 * z_off, s1 * x - c1 * z_off, d1 + y), axis=-1)


def jacobian(q, model: ArmModel | None = None) -> np.ndarray:
    """Jacobian d(wrist_position)/dq, m/rad, shape (..., 3, 3) (rows x, y, z; columns q1..q3)."""
    c1, s1, c2, s2, c23, s23 = _angles(q)
    a1, _, _, _, z_off, _ = _geometry(model)
    x, y, u, v = _planar(model, c2, s2, c23, s23)
    px, py = c1 * x + s1 * z_off, s1 * x - c1 * z_off
    zero = np.zeros_like(px)
    rows = (
        (-py, -c1 * y, -c1 * v),
        (px, -s1 * y, -s1 * v),
        (zero, x - a1, u),
    )
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def jacobian_dot_qdot(q, qd, model: ArmModel | None = None) -> np.ndarray:
    """J'(q, q') q', the velocity-product part of the wrist acceleration, m/s^2, shape (..., 3).

    The wrist acceleration is J q'' + J' q'.  q in rad, qd in rad/s.
    """
    c1, s1, c2, s2, c23, s23 = _angles(q)
    qd = np.asarray(qd, dtype=float)
    w1, w2, w23 = qd[..., 0], qd[..., 1], qd[..., 1] + qd[..., 2]
    _, a2, _, _, z_off, _ = _geometry(model)
    x, y, u, v = _planar(model, c2, s2, c23, s23)
    xdot = -(a2 * s2) * w2 - v * w23  # dX/dt
    xdd = -(a2 * c2) * w2**2 - u * w23**2  # d2X/dt2 at q'' = 0
    ydd = -(a2 * s2) * w2**2 - v * w23**2
    radial = xdd - w1**2 * x
    tangential = 2.0 * w1 * xdot + w1**2 * z_off
    return np.stack((c1 * radial - s1 * tangential, s1 * radial + c1 * tangential, ydd), axis=-1)


def inverse_kinematics(x, model: ArmModel | None = None) -> np.ndarray:
    """Joint angles (rad) that put the wrist centre at x (m, base frame), shape (..., 3).

    The branch is the one of the nominal pose q = (0, pi/4, -pi): the wrist in front of the
    shoulder (X > 0 in frame 1, "right-handed" for the PUMA's d3 offset) and the elbow up
    (the elbow above the shoulder-wrist line, q3 + atan2(d4, a3) in (-pi, 0)).  q1 and q2 are
    wrapped to (-pi, pi]; q3 lies in (-pi - atan2(d4, a3), -atan2(d4, a3)).

    Raises:
        ValueError: if a point is out of reach (farther than a2 + sqrt(a3^2 + d4^2) from the
            shoulder, closer than ``|a2 - sqrt(a3^2 + d4^2)|``, or within d2 + d3 of the joint-1
            axis).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 or x.shape[-1] != 3:
        raise ValueError(f"x must have shape (3,) or (batch, 3), got {x.shape}")
    a1, a2, a3, d1, z_off, d4 = _geometry(model)
    px, py, pz = x[..., 0], x[..., 1], x[..., 2]

    if not np.all(np.isfinite(x)):
        raise ValueError(f"inverse_kinematics: {np.count_nonzero(~np.all(np.isfinite(x), axis=-1))} "
                         f"point(s) are not finite; unreachable")
    # points far beyond reach (a radius of 1e300) overflow here; they are out of reach below
    with np.errstate(over="ignore", invalid="ignore"):
        horizontal_sq = px**2 + py**2 - z_off**2
    if np.any(horizontal_sq < 0):
        raise ValueError(
            f"inverse_kinematics: {np.count_nonzero(horizontal_sq < 0)} point(s) lie within the "
            f"shoulder offset {z_off:.4f} m of the joint-1 axis; unreachable"
        )
    arm_x = np.sqrt(horizontal_sq)  # X > 0: the wrist in front of the shoulder
    q1 = np.arctan2(py, px) - np.arctan2(-z_off, arm_x)

    forearm = np.hypot(a3, d4)
    beta = np.arctan2(d4, a3)  # angle of the forearm vector (a3, d4) in link 3's plane
    rx, ry = arm_x - a1, pz - d1
    with np.errstate(over="ignore", invalid="ignore"):
        cos_elbow = (rx**2 + ry**2 - a2**2 - forearm**2) / (2.0 * a2 * forearm)
    bad = ~(np.abs(cos_elbow) <= 1.0 + 1e-12)  # NaN (inf − inf) is out of reach too
    if np.any(bad):
        raise ValueError(
            f"inverse_kinematics: {np.count_nonzero(bad)} point(s) out of reach: the distance "
            f"from the shoulder must lie in [{abs(a2 - forearm):.4f}, {a2 + forearm:.4f}] m"
        )
    elbow = -np.arccos(np.clip(cos_elbow, -1.0, 1.0))  # elbow up
    q3 = elbow - beta
    q2 = np.arctan2(ry, rx) - np.arctan2(forearm * np.sin(elbow), a2 + forearm * np.cos(elbow))
    return np.stack((_wrap(q1), _wrap(q2), q3), axis=-1)


def _wrap(angle):
    """Wrap to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)
