"""Robot maths for the Jung & Hsia reproduction: PUMA 560 links 1-3, pure numpy.

* :mod:`.puma560` -- the immutable :class:`ArmModel` and its nominal / true (payload +
  friction) instances;
* :mod:`.dynamics` -- D(q), C(q, q'), G(q), friction, inverse and forward dynamics (closed
  form, batch-capable) and a reference recursive Newton-Euler;
* :mod:`.kinematics` -- wrist-centre forward kinematics, Jacobian, J'q', analytic inverse;
* :mod:`.trajectories` -- circle, composite, joint quintic and joint sine trajectories.

Units: rad, rad/s, rad/s^2, N m, kg, m, s.  Nothing here imports the rest of ``blocks``.
"""

from .dynamics import (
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
    rne,
)
from .kinematics import inverse_kinematics, jacobian, jacobian_dot_qdot, wrist_position
from .puma560 import Q_NOMINAL, ArmModel, puma560_nominal, puma560_true
from .trajectories import (
    Circle,
    Composite,
    JointQuintic,
    JointSine,
    JointTrajectory,
    quintic_scaling,
)

__all__ = [
    "ArmModel",
    "puma560_nominal",
    "puma560_true",
    "Q_NOMINAL",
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
    "wrist_position",
    "jacobian",
    "jacobian_dot_qdot",
    "inverse_kinematics",
    "JointTrajectory",
    "quintic_scaling",
    "Circle",
    "Composite",
    "JointQuintic",
    "JointSine",
]
