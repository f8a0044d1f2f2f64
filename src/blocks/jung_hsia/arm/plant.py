"""The robot plant block: PUMA 560 links 1-3 with payload and friction, integrated by RK4."""
from __future__ import annotations

import numpy as np

from blocks.core import Block, Param, register
from blocks.core.params import row_array
from ..robot import forward_dynamics
from ..robot.puma560 import PUMA560_WRIST_OFFSET
from ._model import arm_model


@register
class PumaPlant(Block):
    """The true arm of Jung & Hsia (eq. 1): D(q)q̈ + C(q,q̇)q̇ + G(q) + F(q̇) = τ.

    τ is held over each sample (zero-order hold) and the state integrated by classic RK4 with
    ``substeps`` steps per sample. Outputs depend on the state only (no feedthrough): q̈ at
    tick k is the acceleration at the end of the previous interval, under τ[k−1] (0 at k = 0).

    The start state is q(0) = q0, q̇(0) = qd0 if given; otherwise the block has
    initial-condition inputs ``q_init`` and ``qd_init``, read once at t = 0 (wire the
    trajectory's q_d, qd_d there to start on the trajectory).
    """

    summary = "PUMA 560 links 1-3 with payload and friction (RK4, torque held per sample)"
    payload_mass = Param(10.0, unit="kg", minimum=0.0, per_row=True, doc="point payload at payload_point")
    payload_point = Param([0.0, 0.0, PUMA560_WRIST_OFFSET], kind="array", shape=(3,), unit="m",
                          per_row=True, doc="payload position in DH frame 3 (default: the wrist centre)")
    coulomb = Param(5.0, kind="array", ndim=(0, 1), unit="N·m", per_row=True,
                    doc="Coulomb friction level per joint")
    viscous = Param(8.0, kind="array", ndim=(0, 1), unit="N·m·s/rad", per_row=True,
                    doc="viscous friction per joint")
    # at most the plant FMU's declared maximum: more steps per sample buy nothing at any T
    substeps = Param(5, kind="int", minimum=1, maximum=100_000, doc="RK4 steps per sample")
    q0 = Param(None, kind="array", shape=(3,), optional=True, unit="rad", per_row=True,
               doc="initial joint angles (unset: from input q_init)")
    qd0 = Param(None, kind="array", shape=(3,), optional=True, unit="rad/s", per_row=True,
                doc="initial joint velocities (unset: from input qd_init)")

    def setup(self):
        # one model per distinct per-row payload/friction: [(rows or None = all, ArmModel)]
        self.models = [(rows, arm_model(self, v["payload_mass"], v["payload_point"], v["coulomb"],
                                        v["viscous"]))
                       for rows, v in self.row_groups(("payload_mass", "payload_point", "coulomb", "viscous"))]
        self.model = self.models[0][1] if len(self.models) == 1 else None
        if (self.q0 is None) != (self.qd0 is None):
            raise self.param_error("q0" if self.q0 is None else "qd0", "give both q0 and qd0, or neither")
        self._q0, self._qd0 = row_array(self, "q0"), row_array(self, "qd0")  # (3,) or (batch, 3)
        self.add_input("tau", 3, unit="N·m", doc="joint torques, held over the sample")
        if self.q0 is None:
            self.add_input("q_init", 3, unit="rad", doc="q(0), read once at t = 0")
            self.add_input("qd_init", 3, unit="rad/s", doc="q̇(0), read once at t = 0")
        for name, unit, doc in (("q", "rad", "joint angles"), ("qd", "rad/s", "joint velocities"),
                                ("qdd", "rad/s²", "acceleration at the end of the last interval")):
            self.add_output(name, 3, depends_on=(), unit=unit, doc=doc)
        self.add_state("x", 9, doc="q, q̇, q̈ (rad, rad/s, rad/s²)")

    def reset(self, ctx):
        ctx.x[...] = 0.0
        if self._q0 is not None:
            ctx.x[:, 0:3] = self._q0
            ctx.x[:, 3:6] = self._qd0

    def initialize(self, ctx):
        if self.q0 is None:
            ctx.x[:, 0:3] = ctx.q_init
            ctx.x[:, 3:6] = ctx.qd_init

    def outputs(self, t, ctx):
        x = ctx.x
        ctx.q[...] = x[:, 0:3]
        ctx.qd[...] = x[:, 3:6]
        ctx.qdd[...] = x[:, 6:9]

    def update(self, t, ctx):
        for rows, model in self.models:
            if rows is None:
                self._step(model, ctx.x, ctx.tau, ctx.dt)
            else:
                x = ctx.x[rows]
                self._step(model, x, ctx.tau[rows], ctx.dt)
                ctx.x[rows] = x

    def _step(self, model, x, tau, dt):
        """x (rows, 9) advanced by one sample of dt (s) under the held tau, in place."""
        q, qd = x[:, 0:3].copy(), x[:, 3:6].copy()
        h = dt / self.substeps
        for _ in range(self.substeps):
            a1 = forward_dynamics(model, q, qd, tau)
            v2 = qd + 0.5 * h * a1
            a2 = forward_dynamics(model, q + 0.5 * h * qd, v2, tau)
            v3 = qd + 0.5 * h * a2
            a3 = forward_dynamics(model, q + 0.5 * h * v2, v3, tau)
            v4 = qd + h * a3
            a4 = forward_dynamics(model, q + h * v3, v4, tau)
            q = q + (h / 6.0) * (qd + 2.0 * v2 + 2.0 * v3 + v4)
            qd = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        x[:, 0:3] = q
        x[:, 3:6] = qd
        x[:, 6:9] = forward_dynamics(model, q, qd, tau)
