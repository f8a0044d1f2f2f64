"""The Jung & Hsia study: neural-network inverse control of a PUMA 560 arm, built on the toolkit.

Jung, S. and Hsia, T. C., "Neural network inverse control techniques for PD controlled robot
manipulator", Robotica (2000). Everything specific to the paper lives here and only here: the
robot model (:mod:`.robot`), the arm blocks (:mod:`.arm`: trajectory sources, the
computed-torque law, the plant), the NN prefilter (:mod:`.nn`), their C kernels registered as
the blocks' compiled implementations (:mod:`.compiled`), the paper's sections of
``blocks analyze`` (:mod:`.analysis`), the plant FMU (:mod:`.plant_fmu`, ``blocks export-fmu
plant`` through :mod:`.export_kind`) and the experiments behind ``blocks reproduce``
(:mod:`.experiments`; the command is :mod:`.cli`). It depends on the toolkit; the toolkit never
imports it: it is found as a plugin (the ``blocks.blocks`` and ``blocks.commands`` entry points
in ``pyproject.toml``).
"""
from __future__ import annotations

from .arm import (CircleTrajectory, CompositeTrajectory, ComputedTorque, JointQuinticTrajectory,
                  JointSineTrajectory, PumaPlant, WristPosition)
from .nn.block import NNPrefilter
from .nn.torque import NNTorqueCompensator
from . import export_kind  # noqa: F401  (registers `blocks export-fmu plant`)
from .analysis import sections as _analysis_sections  # noqa: F401  (registers them with blocks analyze)
from .compiled import implementations  # noqa: F401  (the blocks' compiled implementations)

__all__ = ["PumaPlant", "ComputedTorque", "CircleTrajectory", "CompositeTrajectory",
           "JointQuinticTrajectory", "JointSineTrajectory", "WristPosition", "NNPrefilter",
           "NNTorqueCompensator"]
