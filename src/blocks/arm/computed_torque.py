"""The computed-torque law (eq. 2-3) on the nominal model."""
from __future__ import annotations

import numpy as np

from ..core import Block, Param, positive_vector, register
from ..robot import dynamics_terms
from ._model import arm_model


@register
class ComputedTorque(Block):
    """τ = D̂(q)u + Ĥ(q, q̇), u = q̈_r + K_D(q̇_r − q̇) + K_P(q_r − q)   (eq. 2-3).

    D̂, Ĥ = Ĉq̇ + Ĝ come from the nominal arm: by default without payload and friction, as in
    the paper; ``payload_mass`` etc. give the controller a different model.
    """

    summary = "computed-torque law on the nominal PUMA 560 model"
    K_P = Param(100.0, kind="array", ndim=(0, 1), unit="1/s²", doc="position gain (diagonal)")
    K_D = Param(20.0, kind="array", ndim=(0, 1), unit="1/s", doc="velocity gain (diagonal)")
    payload_mass = Param(0.0, unit="kg", minimum=0.0, doc="payload the model assumes")
    coulomb = Param(0.0, kind="array", ndim=(0, 1), unit="N·m", doc="Coulomb friction the model compensates")
    viscous = Param(0.0, kind="array", ndim=(0, 1), unit="N·m·s/rad", doc="viscous friction the model compensates")

    def setup(self):
        self._kp = positive_vector(self, "K_P", 3)
        self._kd = positive_vector(self, "K_D", 3)
        self.model = arm_model(self, self.payload_mass, coulomb=self.coulomb, viscous=self.viscous)
        for name, unit in (("q_r", "rad"), ("qd_r", "rad/s"), ("qdd_r", "rad/s²"),
                           ("q", "rad"), ("qd", "rad/s")):
            self.add_input(name, 3, unit=unit, doc="reference" if name.endswith("_r") else "measured")
        self.add_output("tau", 3, unit="N·m", doc="joint torques")

    def outputs(self, t, ctx):
        u = ctx.qdd_r + self._kd * (ctx.qd_r - ctx.qd) + self._kp * (ctx.q_r - ctx.q)
        D, c, g = dynamics_terms(self.model, ctx.q, ctx.qd)
        tau = np.matmul(D, u[:, :, None])[:, :, 0]
        tau += c
        tau += g
        if self.model.has_friction:
            tau += self.model.coulomb * np.sign(ctx.qd) + self.model.viscous * ctx.qd
        ctx.tau[...] = tau
