"""The computed-torque law (eq. 2-3) on the nominal model."""
from __future__ import annotations

import numpy as np

from blocks.core import Block, Param, positive_vector, register
from ..robot import dynamics_terms
from ._model import arm_model


@register
class ComputedTorque(Block):
    """τ = D̂(q)u + Ĥ(q, q̇), u = q̈_r + K_D(q̇_r − q̇) + K_P(q_r − q)   (eq. 2-3).

    D̂, Ĥ = Ĉq̇ + Ĝ come from the nominal arm: by default without payload and friction, as in
    the paper; ``payload_mass`` etc. give the controller a different model.
    """

    summary = "computed-torque law on the nominal PUMA 560 model"
    K_P = Param(100.0, kind="array", ndim=(0, 1), unit="1/s²", per_row=True, doc="position gain (diagonal)")
    K_D = Param(20.0, kind="array", ndim=(0, 1), unit="1/s", per_row=True, doc="velocity gain (diagonal)")
    payload_mass = Param(0.0, unit="kg", minimum=0.0, per_row=True, doc="payload the model assumes")
    coulomb = Param(0.0, kind="array", ndim=(0, 1), unit="N·m", per_row=True,
                    doc="Coulomb friction the model compensates")
    viscous = Param(0.0, kind="array", ndim=(0, 1), unit="N·m·s/rad", per_row=True,
                    doc="viscous friction the model compensates")

    def setup(self):
        self.kp = positive_vector(self, "K_P", 3)     # (3,), or (batch, 3) per row, 1/s²
        self.kd = positive_vector(self, "K_D", 3)     # 1/s
        # one nominal model per distinct per-row payload/friction: [(rows or None = all, ArmModel)]
        self.models = [(rows, arm_model(self, v["payload_mass"], coulomb=v["coulomb"], viscous=v["viscous"]))
                       for rows, v in self.row_groups(("payload_mass", "coulomb", "viscous"))]
        self.model = self.models[0][1] if len(self.models) == 1 else None
        for name, unit in (("q_r", "rad"), ("qd_r", "rad/s"), ("qdd_r", "rad/s²"),
                           ("q", "rad"), ("qd", "rad/s")):
            self.add_input(name, 3, unit=unit, doc="reference" if name.endswith("_r") else "measured")
        self.add_output("tau", 3, unit="N·m", doc="joint torques")

    def outputs(self, t, ctx):
        u = ctx.qdd_r + self.kd * (ctx.qd_r - ctx.qd) + self.kp * (ctx.q_r - ctx.q)
        for rows, model in self.models:
            if rows is None:
                ctx.tau[...] = self._torque(model, u, ctx.q, ctx.qd)
            else:
                ctx.tau[rows] = self._torque(model, u[rows], ctx.q[rows], ctx.qd[rows])

    @staticmethod
    def _torque(model, u, q, qd):
        """τ = D̂(q)u + Ĉq̇ + Ĝ (+ friction) for rows of one model, N·m."""
        D, c, g = dynamics_terms(model, q, qd)
        tau = np.matmul(D, u[:, :, None])[:, :, 0]
        tau += c
        tau += g
        if model.has_friction:
            tau += model.coulomb * np.sign(qd) + model.viscous * qd
        return tau
