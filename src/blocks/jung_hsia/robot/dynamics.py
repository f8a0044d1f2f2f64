"""Joint-space dynamics of the 3-link arm: D(q) q'' + C(q, q') q' + G(q) + F(q') = tau.

Units: q in rad, q' in rad/s, q'' in rad/s^2, tau in N m, D in kg m^2, energies in J.
Every function takes joint vectors of shape (3,) or (..., 3) (typically (batch, 3)) and
returns results with the same leading shape: (..., 3) vectors, (..., 3, 3) matrices.

How the closed form works
-------------------------
Joint 1 is vertical and joints 2, 3 are parallel and horizontal, so in DH frame 1 (which turns
with q1, its y axis vertical) links 2, 3 and the payload move in a plane.  Every entry of
D(q), of the Christoffel symbols of D, and of G(q) is then a quadratic form in the eight
"trigonometric features"

    f(q) = (1, cos q2, cos q3, cos(q2+q3), 0, sin q2, sin q3, sin(q2+q3)),

(the 1 and 0 are cos 0 and sin 0, which lets one sin/cos call produce them).  The Lagrangian
is assembled symbolically in that basis once per model (:func:`_coefficients`, cached):
a body's kinetic energy is m/2 |v_COM|^2 + 1/2 w^T I w with v_COM and w written in frame 1,
differentiating f is a constant matrix, and the Christoffel symbols
c_ijk = (dD_kj/dq_i + dD_ki/dq_j - dD_ij/dq_k) / 2 follow exactly.  Evaluating the dynamics
is then one sin, one cos, an outer product f f^T and one small matrix product, which keeps a
call at a few tens of microseconds even for a single arm.

:func:`rne` is an independent, plainly written recursive Newton-Euler implementation, kept as a
cross-check of the closed form.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from .puma560 import ArmModel

__all__ = [
    "inertia",
    "coriolis",
    "coriolis_matrix",
    "gravity",
    "friction",
    "dynamics_terms",
    "inverse_dynamics",
    "forward_dynamics",
    "kinetic_energy",
    "potential_energy",
    "rne",
]

# --- Trigonometric feature basis ------------------------------------------------------------
# q @ _ANGLE_MAP = (0, q2, q3, q2+q3); cos and sin of those, concatenated, give f(q).
_ANGLE_MAP = np.array([[0, 0, 0, 0], [0, 1, 0, 1], [0, 0, 1, 1]], dtype=float)
_ONE, _C2, _C3, _C23, _ZERO, _S2, _S3, _S23 = range(8)
_NF = 8


def _feature_derivatives() -> np.ndarray:
    """Matrices M[k] (3, 8, 8) with df/dq_k = M[k] @ f."""
    m = np.zeros((3, _NF, _NF))
    for k, pairs in ((1, ((_C2, _S2), (_C23, _S23))), (2, ((_C3, _S3), (_C23, _S23)))):
        for c, s in pairs:
            m[k, c, s] = -1.0  # d cos = -sin
            m[k, s, c] = 1.0  # d sin = cos
    return m


_DF = _feature_derivatives()
_E = np.eye(_NF)[_ONE]  # linear form of the constant 1
_EE = np.outer(_E, _E)  # quadratic form of the constant 1


def _unit(index: int, value: float = 1.0) -> np.ndarray:
    form = np.zeros(_NF)
    form[index] = value
    return form


class _PlanarBody(NamedTuple):
    """A rigid body moving in frame 1's x-y plane, in feature-basis linear forms.

    Its centre of mass is at (x.f, y.f, z) in frame 1 (measured from the joint-1 axis, y up),
    it is turned by an angle theta about z1 with cos theta = cos_t.f, sin theta = sin_t.f and
    d theta/dq = dtheta, and `inertia` is its tensor about the centre of mass in frame-1 axes
    at theta = 0.
    """

    mass: float
    x: np.ndarray
    y: np.ndarray
    z: float
    cos_t: np.ndarray
    sin_t: np.ndarray
    dtheta: tuple
    inertia: np.ndarray


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _planar_bodies(model: ArmModel) -> list:
    """Links 2 and 3 and the payload as planar bodies (see :class:`_PlanarBody`)."""
    a1, a2, a3 = model.a
    d2, d3 = model.d[1], model.d[2]
    bodies = []

    # Link 2: its frame is Rz(q2) Trans(a2, 0, d2) from frame 1 (alpha2 = 0).
    r = model.com[1]
    ux, uy = a2 + r[0], r[1]
    bodies.append(
        _PlanarBody(
            mass=model.mass[1],
            x=a1 * _E + ux * _unit(_C2) - uy * _unit(_S2),
            y=ux * _unit(_S2) + uy * _unit(_C2),
            z=d2 + r[2],
            cos_t=_unit(_C2),
            sin_t=_unit(_S2),
            dtheta=(0.0, 1.0, 0.0),
            inertia=model.inertia[1],
        )
    )

    # Link 3 and the payload: frame 3 is Rz(q3) Trans(a3, 0, d3) Rx(alpha3) from frame 2, so a
    # point p of link 3 sits at w = (a3, 0, d3) + Rx(alpha3) p in frame 2, turned by q3.
    r3 = _rot_x(model.alpha[2])
    elbow_x = a1 * _E + a2 * _unit(_C2)
    elbow_y = a2 * _unit(_S2)

    def on_link3(mass, point, inertia):
        w = np.array([a3, 0.0, d3]) + r3 @ point
        return _PlanarBody(
            mass=mass,
            x=elbow_x + w[0] * _unit(_C23) - w[1] * _unit(_S23),
            y=elbow_y + w[0] * _unit(_S23) + w[1] * _unit(_C23),
            z=d2 + w[2],
            cos_t=_unit(_C23),
            sin_t=_unit(_S23),
            dtheta=(0.0, 1.0, 1.0),
            inertia=r3 @ inertia @ r3.T,
        )

    bodies.append(on_link3(model.mass[2], model.com[2], model.inertia[2]))
    if model.payload_mass:
        bodies.append(on_link3(model.payload_mass, model.payload_point, np.zeros((3, 3))))
    return bodies


def _lagrangian_forms(model: ArmModel):
    """Quadratic forms Q (3, 3, 8, 8) with D_ij = f^T Q_ij f, and linear form v with V = v.f."""
    q_forms = np.zeros((3, 3, _NF, _NF))
    v_form = np.zeros(_NF)
    g, d1 = model.gravity, model.d[0]

    # Link 1 only spins about the vertical axis y1; its COM is r1 + (a1, 0, 0) from that axis.
    r1 = model.com[0] + np.array([model.a[0], 0.0, 0.0])
    q_forms[0, 0] += (model.inertia[0][1, 1] + model.mass[0] * (r1[0] ** 2 + r1[2] ** 2)) * _EE
    v_form += model.mass[0] * g * (d1 + r1[1]) * _E

    for b in _planar_bodies(model):
        # Frame 1 turns at q1' about y1, so v_COM = (X' + q1' Z, Y', -q1' X) in frame-1 axes
        # and the body's angular velocity is (0, q1', theta').
        dx = [_DF[k].T @ b.x for k in range(3)]
        dy = [_DF[k].T @ b.y for k in range(3)]
        inert, s, c = b.inertia, b.sin_t, b.cos_t
        q_forms[0, 0] += (
            b.mass * (np.outer(b.x, b.x) + b.z**2 * _EE)
            + inert[0, 0] * np.outer(s, s)
            + inert[0, 1] * (np.outer(s, c) + np.outer(c, s))
            + inert[1, 1] * np.outer(c, c)
        )
        for r in (1, 2):
            cross = b.mass * b.z * np.outer(_E, dx[r]) + b.dtheta[r] * (
                inert[0, 2] * np.outer(_E, s) + inert[1, 2] * np.outer(_E, c)
            )
            q_forms[0, r] += cross
            q_forms[r, 0] += cross
            for p in (1, 2):
                q_forms[r, p] += (
                    b.mass * (np.outer(dx[r], dx[p]) + np.outer(dy[r], dy[p]))
                    + inert[2, 2] * b.dtheta[r] * b.dtheta[p] * _EE
                )
        v_form += b.mass * g * (d1 * _E + b.y)

    for i in range(3):
        q_forms[i, i] += model.motor_inertia[i] * _EE
    q_forms = 0.5 * (q_forms + np.swapaxes(q_forms, -1, -2))
    return q_forms, v_form


class _Coefficients(NamedTuple):
    """Per-model matrices mapping the flattened f f^T (..., 64) to D, Gamma and G."""

    all: np.ndarray  # (64, 9 + 27 + 3): D, Christoffel symbols, G side by side
    inertia: np.ndarray  # (64, 9)
    christoffel: np.ndarray  # (64, 27), Gamma[k, j, i] = c_ijk
    gravity: np.ndarray  # (64, 3)
    potential: np.ndarray  # (8,), V = potential . f


@functools.lru_cache(maxsize=128)
def _coefficients(model: ArmModel) -> _Coefficients:
    q_forms, v_form = _lagrangian_forms(model)
    # dQ[i] is the form of dD/dq_i: d(f^T Q f)/dq = f^T (M^T Q + Q M) f
    dq_forms = np.stack([_DF[i].T @ q_forms + q_forms @ _DF[i] for i in range(3)])
    gamma = np.empty((3, 3, 3, _NF, _NF))
    for k in range(3):
        for j in range(3):
            for i in range(3):
                gamma[k, j, i] = 0.5 * (dq_forms[i, k, j] + dq_forms[j, k, i] - dq_forms[k, i, j])
    g_forms = np.stack([np.outer(_E, _DF[k].T @ v_form) for k in range(3)])

    def columns(forms):
        return forms.reshape(-1, _NF * _NF).T

    d_cols, c_cols, g_cols = columns(q_forms), columns(gamma), columns(g_forms)
    full = np.ascontiguousarray(np.concatenate([d_cols, c_cols, g_cols], axis=1))
    return _Coefficients(
        all=full,
        inertia=np.ascontiguousarray(d_cols),
        christoffel=np.ascontiguousarray(c_cols),
        gravity=np.ascontiguousarray(g_cols),
        potential=v_form,
    )


# --- Evaluation -------------------------------------------------------------------------------
def _joint(x, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 or x.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (3,) or (batch, 3), got {x.shape}")
    return x


def _trig(q: np.ndarray) -> np.ndarray:
    ang = q @ _ANGLE_MAP
    return np.concatenate((np.cos(ang), np.sin(ang)), axis=-1)


def _pair_features(q: np.ndarray) -> np.ndarray:
    f = _trig(q)
    return (f[..., :, None] * f[..., None, :]).reshape(q.shape[:-1] + (_NF * _NF,))


def _coriolis_vector(gamma_flat: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """sum_ij Gamma[k, j, i] qd_j qd_i from the flattened (..., 27) Christoffel symbols."""
    gamma = gamma_flat.reshape(gamma_flat.shape[:-1] + (3, 9))
    qq = (qd[..., :, None] * qd[..., None, :]).reshape(qd.shape[:-1] + (9, 1))
    return (gamma @ qq)[..., 0]


def inertia(model: ArmModel, q) -> np.ndarray:
    """Joint-space inertia matrix D(q), kg m^2, shape (..., 3, 3); q in rad."""
    q = _joint(q, "q")
    flat = _pair_features(q) @ _coefficients(model).inertia
    return flat.reshape(q.shape[:-1] + (3, 3))


def coriolis_matrix(model: ArmModel, q, qd) -> np.ndarray:
    """Coriolis/centrifugal matrix C(q, q') in Christoffel form, N m s/rad, shape (..., 3, 3).

    C_kj = sum_i c_ijk q'_i, so that C q' is the Coriolis/centrifugal torque and D' - 2C is
    skew-symmetric.  q in rad, qd in rad/s.
    """
    q, qd = _joint(q, "q"), _joint(qd, "qd")
    flat = _pair_features(q) @ _coefficients(model).christoffel
    gamma = flat.reshape(q.shape[:-1] + (3, 3, 3))
    return (gamma @ qd[..., None, :, None])[..., 0]


def coriolis(model: ArmModel, q, qd) -> np.ndarray:
    """Coriolis and centrifugal torque C(q, q') q', N m, shape (..., 3); q rad, qd rad/s."""
    q, qd = _joint(q, "q"), _joint(qd, "qd")
    return _coriolis_vector(_pair_features(q) @ _coefficients(model).christoffel, qd)


def gravity(model: ArmModel, q) -> np.ndarray:
    """Gravity torque G(q) = dV/dq (the torque that holds the arm still), N m; q in rad."""
    q = _joint(q, "q")
    return _pair_features(q) @ _coefficients(model).gravity


def friction(model: ArmModel, qd) -> np.ndarray:
    """Joint friction F(q') = coulomb sgn(q') + viscous q', N m; qd in rad/s, sgn(0) = 0."""
    qd = _joint(qd, "qd")
    return model.coulomb * np.sign(qd) + model.viscous * qd


def dynamics_terms(model: ArmModel, q, qd):
    """(D(q), C(q, q') q', G(q)) in one evaluation, for the computed-torque law.

    Returns D in kg m^2 (..., 3, 3) and the Coriolis and gravity torques in N m (..., 3);
    q in rad, qd in rad/s.  Friction is not included.
    """
    q, qd = _joint(q, "q"), _joint(qd, "qd")
    out = _pair_features(q) @ _coefficients(model).all
    lead = q.shape[:-1]
    d = out[..., :9].reshape(lead + (3, 3))
    h = _coriolis_vector(out[..., 9:36], qd)
    return d, h, out[..., 36:39]


def inverse_dynamics(model: ArmModel, q, qd, qdd) -> np.ndarray:
    """Joint torque tau = D q'' + C q' + G + F, N m; q rad, qd rad/s, qdd rad/s^2."""
    qdd = _joint(qdd, "qdd")
    d, h, g = dynamics_terms(model, q, qd)
    return (d @ qdd[..., None])[..., 0] + h + g + friction(model, qd)


def forward_dynamics(model: ArmModel, q, qd, tau) -> np.ndarray:
    """Joint acceleration q'' = D^-1 (tau - C q' - G - F), rad/s^2; q rad, qd rad/s, tau N m.

    Friction is F(q') with sgn(0) = 0, so a joint at rest feels no Coulomb friction (no
    stiction model).
    """
    tau = _joint(tau, "tau")
    d, h, g = dynamics_terms(model, q, qd)
    rhs = tau - h - g - friction(model, qd)
    return np.linalg.solve(d, rhs[..., None])[..., 0]


def kinetic_energy(model: ArmModel, q, qd) -> np.ndarray:
    """Kinetic energy q'^T D q' / 2 of links, payload and motor rotors, J, shape (...)."""
    qd = _joint(qd, "qd")
    return 0.5 * np.einsum("...i,...ij,...j->...", qd, inertia(model, q), qd)


def potential_energy(model: ArmModel, q) -> np.ndarray:
    """Gravitational potential energy sum m g z_COM (z from the base frame origin), J."""
    q = _joint(q, "q")
    return _trig(q) @ _coefficients(model).potential


# --- Recursive Newton-Euler (reference implementation) ----------------------------------------
def _dh_transform(theta: float, d: float, a: float, alpha: float):
    """Rotation and origin of frame j in frame j-1 for standard DH parameters."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    rot = np.array([[ct, -st * ca, st * sa], [st, ct * ca, -ct * sa], [0.0, sa, ca]])
    return rot, np.array([a * ct, a * st, d])


def _links_with_payload(model: ArmModel):
    """(mass, COM, inertia about COM) per link, the payload lumped into link 3."""
    links = [(model.mass[i], model.com[i], model.inertia[i]) for i in range(3)]
    mp = model.payload_mass
    if mp:
        m3, r3, i3 = links[2]
        p = model.payload_point
        mc = m3 + mp
        rc = (m3 * r3 + mp * p) / mc
        eye = np.eye(3)

        def shift(m, r):  # parallel-axis term of a point mass m at r about rc
            dr = r - rc
            return m * (dr @ dr * eye - np.outer(dr, dr))

        links[2] = (mc, rc, i3 + shift(m3, r3) + shift(mp, p))
    return links


def _rne_one(model: ArmModel, links, q, qd, qdd, g: float) -> np.ndarray:
    rot, origin = np.eye(3), np.zeros(3)
    w, wd = np.zeros(3), np.zeros(3)
    acc = np.array([0.0, 0.0, g])  # gravity as an upward acceleration of the base
    per_link = []
    for j in range(3):
        axis, prev_origin = rot[:, 2].copy(), origin
        r_j, p_j = _dh_transform(q[j], model.d[j], model.a[j], model.alpha[j])
        origin = origin + rot @ p_j
        rot = rot @ r_j
        wd = wd + qdd[j] * axis + np.cross(w, qd[j] * axis)
        w = w + qd[j] * axis
        arm = origin - prev_origin
        acc = acc + np.cross(wd, arm) + np.cross(w, np.cross(w, arm))
        mass, com, inertia_c = links[j]
        com_arm = rot @ com
        acc_com = acc + np.cross(wd, com_arm) + np.cross(w, np.cross(w, com_arm))
        inertia_base = rot @ inertia_c @ rot.T
        force = mass * acc_com
        moment = inertia_base @ wd + np.cross(w, inertia_base @ w)
        per_link.append((axis, prev_origin, origin, origin + com_arm, force, moment))

    tau = np.zeros(3)
    f_next, n_next = np.zeros(3), np.zeros(3)  # wrench on link j+1, moment about o_j
    for j in reversed(range(3)):
        axis, prev_origin, origin, com, force, moment = per_link[j]
        n_j = (
            moment
            + np.cross(com - prev_origin, force)
            + n_next
            + np.cross(origin - prev_origin, f_next)
        )
        f_next, n_next = force + f_next, n_j
        tau[j] = n_j @ axis
    return tau


def rne(model: ArmModel, q, qd, qdd, gravity: bool = True) -> np.ndarray:
    """Joint torque by recursive Newton-Euler (slow reference), N m, shape (..., 3).

    Includes the motor inertia and friction of `model`, so with ``gravity=True`` it equals
    :func:`inverse_dynamics`.  q in rad, qd in rad/s, qdd in rad/s^2.
    """
    q, qd, qdd = np.broadcast_arrays(_joint(q, "q"), _joint(qd, "qd"), _joint(qdd, "qdd"))
    links = _links_with_payload(model)
    g = model.gravity if gravity else 0.0
    flat = [a.reshape(-1, 3) for a in (q, qd, qdd)]
    tau = np.array([_rne_one(model, links, *row, g) for row in zip(*flat)])
    tau = tau + model.motor_inertia * flat[2] + friction(model, flat[1])
    return tau.reshape(q.shape)
