"""Parameters of the first three links of the PUMA 560, as an immutable :class:`ArmModel`.

The numbers are those of ``roboticstoolbox.models.DH.Puma560`` (roboticstoolbox-python 1.5,
file ``roboticstoolbox/models/DH/Puma560.py``), which takes them from Armstrong, Khatib &
Burdick (1986) as collated by Corke & Armstrong-Helouvry, "A search for consensus among model
parameters reported for the PUMA 560 robot", ICRA 1994.  They are copied here so that the
package needs nothing but numpy at run time.

Conventions (those of the toolbox):

* standard (distal) Denavit-Hartenberg parameters; link ``i`` carries frame ``i``;
* centre of mass and inertia tensor of link ``i`` are expressed in frame ``i``, the inertia
  about the centre of mass;
* gravity acts along -z0, so the gravity torque G(q) is the torque that holds the arm still;
* the reflected motor (armature) inertia G_r^2 * J_m of each joint adds to the diagonal of D.

Jung & Hsia's plant ("true" model) adds a 10 kg point payload at the wrist centre and
Coulomb + viscous joint friction; their controller's model ("nominal") has neither.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "ArmModel",
    "puma560_nominal",
    "puma560_true",
    "PUMA560_D",
    "PUMA560_A",
    "PUMA560_ALPHA",
    "PUMA560_MASS",
    "PUMA560_COM",
    "PUMA560_INERTIA",
    "PUMA560_MOTOR_INERTIA",
    "PUMA560_WRIST_OFFSET",
    "GRAVITY",
    "Q_NOMINAL",
]

_INCH = 0.0254

# --- Kinematics (standard DH), links 1-3 of rtb Puma560 -------------------------------------
#: link offsets d_i (m); d1 = 26.45 in (mounting surface to shoulder axis) = 0.67183 m
PUMA560_D = (26.45 * _INCH, 0.0, 0.15005)
#: link lengths a_i (m)
PUMA560_A = (0.0, 0.4318, 0.0203)
#: link twists alpha_i (rad)
PUMA560_ALPHA = (math.pi / 2, 0.0, -math.pi / 2)
#: d4 of the PUMA 560 (m): the wrist centre (origin of DH frame 4) is (0, 0, d4) in frame 3
PUMA560_WRIST_OFFSET = 0.4318

# --- Dynamics, links 1-3 of rtb Puma560 -------------------------------------------------------
#: link masses (kg); m1 = 0 as in the toolbox: Armstrong found no value for it and it does not
#: enter the dynamics once link 1's inertia is taken about the joint axis
PUMA560_MASS = (0.0, 17.4, 4.8)
#: centre of mass of link i in frame i (m)
PUMA560_COM = (
    (0.0, 0.0, 0.0),
    (-0.3638, 0.006, 0.2275),
    (-0.0203, -0.0141, 0.070),
)
#: inertia tensors about the centre of mass, frame i axes (kg m^2); the toolbox lists
#: [Ixx, Iyy, Izz, Ixy, Iyz, Ixz] = [.., .., .., 0, 0, 0] for all three links
PUMA560_INERTIA = (
    ((0.0, 0.0, 0.0), (0.0, 0.35, 0.0), (0.0, 0.0, 0.0)),
    ((0.13, 0.0, 0.0), (0.0, 0.524, 0.0), (0.0, 0.0, 0.539)),
    ((0.066, 0.0, 0.0), (0.0, 0.086, 0.0), (0.0, 0.0, 0.0125)),
)
_MOTOR_JM = (200e-6, 200e-6, 200e-6)  # motor rotor inertia Jm (kg m^2)
_GEAR_RATIO = (-62.6111, 107.815, -53.7063)  # gear ratio G
#: reflected motor inertia G^2 Jm seen at each joint (kg m^2), ~ (0.784, 2.325, 0.577)
PUMA560_MOTOR_INERTIA = tuple(jm * g * g for jm, g in zip(_MOTOR_JM, _GEAR_RATIO))

#: gravitational acceleration (m/s^2), acting along -z0
GRAVITY = 9.81

#: the configuration the paper's circle is centred on (rad): q = (0, pi/4, -pi)
Q_NOMINAL = (0.0, math.pi / 4, -math.pi)

# The closed-form dynamics and the kinematics rely on joint 1 being vertical and joints 2 and 3
# parallel and horizontal, with link 3's frame turned as on the PUMA.
_REQUIRED_ALPHA = PUMA560_ALPHA


def _frozen(value, shape, name):
    """A read-only float copy of `value` (scalars broadcast), checked for shape and finiteness."""
    arr = np.array(value, dtype=float)  # a copy, so the caller's array cannot alias ours
    if arr.ndim == 0:
        arr = np.full(shape, float(arr))
    if arr.shape != shape:
        raise ValueError(f"ArmModel.{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"ArmModel.{name}: values must be finite")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class ArmModel:
    """Rigid-body model of a 3-link PUMA-like arm, with optional point payload and friction.

    All array fields are stored as read-only float arrays.  Equality is identity (the fields
    are arrays); use :meth:`with_changes` to derive a modified model.

    Attributes
    ----------
    d
        DH link offsets d_i, shape (3,), m.
    a
        DH link lengths a_i, shape (3,), m.
    alpha
        DH link twists alpha_i, shape (3,), rad.  Must be (pi/2, 0, -pi/2): the closed form
        assumes a vertical joint 1 and parallel joints 2 and 3.
    mass
        link masses, shape (3,), kg.
    com
        centre of mass of link i in DH frame i (row i), shape (3, 3), m.
    inertia
        inertia tensor of link i about its centre of mass in frame-i axes, shape (3, 3, 3),
        kg m^2.
    motor_inertia
        reflected motor inertia G^2 Jm added to D's diagonal, shape (3,), kg m^2.
    gravity
        gravitational acceleration along -z0, m/s^2.
    payload_mass
        point mass rigidly attached to link 3, kg.
    payload_point
        where the payload sits, in DH frame 3, shape (3,), m.
    coulomb
        Coulomb friction level per joint, shape (3,), N m.
    viscous
        viscous friction coefficient per joint, shape (3,), N m s/rad.
    wrist_offset
        distance d4 from frame 3's origin along z3 to the wrist centre, m.
    """

    d: np.ndarray
    a: np.ndarray
    alpha: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    motor_inertia: np.ndarray
    gravity: float = GRAVITY
    payload_mass: float = 0.0
    payload_point: np.ndarray = (0.0, 0.0, PUMA560_WRIST_OFFSET)
    coulomb: np.ndarray = (0.0, 0.0, 0.0)
    viscous: np.ndarray = (0.0, 0.0, 0.0)
    wrist_offset: float = PUMA560_WRIST_OFFSET

    def __post_init__(self):
        shapes = {
            "d": (3,),
            "a": (3,),
            "alpha": (3,),
            "mass": (3,),
            "com": (3, 3),
            "inertia": (3, 3, 3),
            "motor_inertia": (3,),
            "payload_point": (3,),
            "coulomb": (3,),
            "viscous": (3,),
        }
        for name, shape in shapes.items():
            object.__setattr__(self, name, _frozen(getattr(self, name), shape, name))
        for name in ("gravity", "payload_mass", "wrist_offset"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"ArmModel.{name}: must be finite, got {value}")
            object.__setattr__(self, name, value)
        if not np.allclose(self.alpha, _REQUIRED_ALPHA, rtol=0.0, atol=1e-12):
            raise ValueError(
                f"ArmModel.alpha must be (pi/2, 0, -pi/2) for this arm, got {self.alpha.tolist()}"
            )
        if np.any(self.mass < 0) or self.payload_mass < 0:
            raise ValueError("ArmModel: masses must be non-negative")
        if np.any(self.motor_inertia < 0):
            raise ValueError("ArmModel.motor_inertia must be non-negative")
        if not np.allclose(self.inertia, np.swapaxes(self.inertia, 1, 2), rtol=0.0, atol=1e-12):
            raise ValueError("ArmModel.inertia: each tensor must be symmetric")
        if np.any(self.coulomb < 0) or np.any(self.viscous < 0):
            raise ValueError("ArmModel: friction coefficients must be non-negative")

    def with_changes(self, **changes) -> "ArmModel":
        """Return a copy with the given fields replaced (see :func:`dataclasses.replace`)."""
        return dataclasses.replace(self, **changes)

    @property
    def has_friction(self) -> bool:
        """True if any Coulomb or viscous coefficient is non-zero."""
        return bool(np.any(self.coulomb) or np.any(self.viscous))


def puma560_nominal() -> ArmModel:
    """The controller's model: PUMA 560 links 1-3 with armature, no payload, no friction."""
    return ArmModel(
        d=PUMA560_D,
        a=PUMA560_A,
        alpha=PUMA560_ALPHA,
        mass=PUMA560_MASS,
        com=PUMA560_COM,
        inertia=PUMA560_INERTIA,
        motor_inertia=PUMA560_MOTOR_INERTIA,
        gravity=GRAVITY,
    )


def puma560_true(
    payload_mass: float = 10.0,
    payload_point=(0.0, 0.0, PUMA560_WRIST_OFFSET),
    coulomb=5.0,
    viscous=8.0,
) -> ArmModel:
    """The simulated plant of Jung & Hsia: the nominal arm plus payload and joint friction.

    Args:
        payload_mass: point mass on link 3, kg (paper: 10 kg).
        payload_point: its position in DH frame 3, m (default: the wrist centre).
        coulomb: Coulomb friction level, N m, scalar or per joint (paper: 5).
        viscous: viscous coefficient, N m s/rad, scalar or per joint (paper: 8).
    """
    return puma560_nominal().with_changes(
        payload_mass=payload_mass,
        payload_point=payload_point,
        coulomb=coulomb,
        viscous=viscous,
    )
