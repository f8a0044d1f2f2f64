"""A block type made from the user's own ``control.nlsys``: a damped pendulum driven by a
torque, registered as ``Pendulum`` with its physical parameters, so a diagram file can name it.

The system is an ordinary python-control object (:func:`pendulum_system`, usable on its own with
``control.input_output_response``); the block type is :class:`blocks.library.NonlinearSystem`
with that system fixed and its parameters declared as block parameters (units, limits, one
value per batch row), which is what a diagram file can set.
"""
from __future__ import annotations

import control
import numpy as np

from blocks.core import Param, register
from blocks.core.params import row_items
from blocks.library import NonlinearSystem


def _pendulum_rates(t, x, u, params):
    """ẋ for x = (θ rad, ω rad/s) under the torque u = (τ N·m): θ̇ = ω,
    ω̇ = (τ − c·ω)/(m·l²) − (g/l)·sin θ."""
    inertia = params["mass"] * params["length"] ** 2
    omega_dot = ((u[0] - params["damping"] * x[1]) / inertia
                 - params["gravity"] / params["length"] * np.sin(x[0]))
    return [x[1], omega_dot]


def pendulum_system(mass: float = 1.0, length: float = 0.5, damping: float = 0.1,
                    gravity: float = 9.81) -> control.NonlinearIOSystem:
    """The pendulum as a continuous ``control.nlsys``: input ``tau`` (N·m), states and outputs
    ``theta`` (rad, from hanging straight down) and ``omega`` (rad/s). ``mass`` (kg) sits at
    ``length`` (m) from the pivot; ``damping`` is viscous (N·m·s/rad); ``gravity`` in m/s²."""
    return control.nlsys(_pendulum_rates, None, inputs="tau", states=("theta", "omega"),
                         outputs=("theta", "omega"), name="pendulum", dt=0,
                         params={"mass": mass, "length": length, "damping": damping,
                                 "gravity": gravity})


@register
class Pendulum(NonlinearSystem):
    """Damped pendulum under a torque, integrated by the diagram's solver between ticks: the
    user's control.nlsys (blocks_ema.pendulum_system) as a registered block type. Input u: the
    torque τ (N·m); output y = state x = (θ rad from hanging down, ω rad/s)."""

    summary = "damped pendulum from a control.nlsys (an example plugin)"
    sys = Param(pendulum_system(), kind="object",
                doc="the pendulum's control.nlsys (fixed: use NonlinearSystem for another system)")
    mass = Param(1.0, minimum=0.0, per_row=True, unit="kg", doc="the bob's mass (> 0)")
    length = Param(0.5, minimum=0.0, per_row=True, unit="m", doc="pivot to bob (> 0)")
    damping = Param(0.1, minimum=0.0, per_row=True, unit="N·m·s/rad", doc="viscous friction")
    gravity = Param(9.81, per_row=True, unit="m/s²", doc="gravitational acceleration")
    x0 = Param(0.0, kind="array", ndim=(0, 1), per_row=True,
               doc="initial (θ rad, ω rad/s); a number sets both")

    _PHYSICAL = ("mass", "length", "damping", "gravity")

    def _checked_params(self, system) -> dict:
        for name in ("sys", "params"):
            if name in self._given_params:
                raise self.param_error(name, "is fixed for Pendulum: set mass, length, damping and "
                                       "gravity instead (NonlinearSystem takes any system)")
        for name in ("mass", "length"):
            if any(value <= 0.0 for value in row_items(getattr(self, name))):
                raise self.param_error(name, "must be positive")
        return {name: getattr(self, name) for name in self._PHYSICAL}
