"""Robot blocks: the PUMA 560 plant, the computed-torque law, trajectory sources, kinematics.
Importing this package registers them."""
from .computed_torque import ComputedTorque
from .plant import PumaPlant
from .trajectory import (CircleTrajectory, CompositeTrajectory, JointQuinticTrajectory,
                         JointSineTrajectory, WristPosition)

__all__ = ["PumaPlant", "ComputedTorque", "CircleTrajectory", "CompositeTrajectory",
           "JointQuinticTrajectory", "JointSineTrajectory", "WristPosition"]
