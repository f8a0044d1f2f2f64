"""The study's C: the PUMA 560 dynamics, plant, computed-torque law, wrist kinematics and NN
tick, registered as the compiled implementations of the study's blocks."""
from .puma import puma_sources  # noqa: F401
