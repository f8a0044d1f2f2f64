"""Desired-trajectory sources: q_d, q̇_d, q̈_d and the wrist position x_d."""
from __future__ import annotations

import math

import numpy as np

from blocks.core import Block, DiagramError, Param, ops, register
from ..robot import Circle, Composite, JointQuintic, JointSine, wrist_position

_CHUNK = 1024
_MAX_CYCLE = 1 << 16  # samples


class _TrajectorySource(Block):
    """Samples a trajectory object (robot.trajectories) at the block's ticks.

    Samples are computed in vectorised chunks (or one period, for periodic paths) and then
    looked up, so IK runs once per sample, not once per tick.
    """

    #: parameters that may take one value per batch row (one trajectory per distinct value)
    per_row_names: tuple[str, ...] = ()

    def make(self, values: dict):  # -> callable t -> JointTrajectory
        """The trajectory for ``values`` of :attr:`per_row_names` (other parameters: self)."""
        raise NotImplementedError

    def repeats_every(self, values: dict) -> float | None:
        """The path's period in s, if it is periodic (then one period is tabulated)."""
        return None

    def setup(self):
        self.trajectories = []  # [(rows or None = every row, trajectory, values)]
        for rows, values in self.row_groups(self.per_row_names):
            try:
                self.trajectories.append((rows, self.make(values), values))
            except ValueError as exc:
                # robot.trajectories names the argument at fault in its message
                named = [p for p in self.param_specs() if p in str(exc)]
                if named:
                    raise self.param_error(named[0], str(exc)) from None
                raise DiagramError(str(exc), block=self.name, location=self.location) from None
        self.trajectory = self.trajectories[0][1]
        for name, unit, doc in (("q_d", "rad", "desired joint angles"),
                                ("qd_d", "rad/s", "desired joint velocities"),
                                ("qdd_d", "rad/s²", "desired joint accelerations"),
                                ("x_d", "m", "desired wrist-centre position")):
            self.add_output(name, 3, depends_on=(), unit=unit, doc=doc)

    def init(self, ctx):
        ctx._paths = []
        for rows, trajectory, values in self.trajectories:
            period = self.repeats_every(values)
            samples = None if period is None else period / ctx.dt
            # a period that is a whole number of samples repeats the same table for ever
            whole = samples is not None and abs(samples - round(samples)) < 1e-9
            # long periods are sampled chunk by chunk like aperiodic paths, not tabulated whole
            cycle = int(round(samples)) if whole and round(samples) <= _MAX_CYCLE else None
            ctx._paths.append(_Tabulated(rows, trajectory, cycle))

    def outputs(self, t, ctx):
        k = int(round(t / ctx.dt))
        for path in ctx._paths:
            row = path.row(k, ctx.dt)
            where = slice(None) if path.rows is None else path.rows
            ctx.q_d[where] = row[0:3]
            ctx.qd_d[where] = row[3:6]
            ctx.qdd_d[where] = row[6:9]
            ctx.x_d[where] = row[9:12]

    def tick_ops(self, ctx):
        # the same table rows, looked up by tick; aperiodic paths (sampled chunk by chunk)
        # keep the method
        if any(path.cycle is None for path in ctx._paths):
            return None, None
        outputs = [ctx.q_d, ctx.qd_d, ctx.qdd_d, ctx.x_d]
        try:
            tables = [path.periodic_table(ctx.dt) for path in ctx._paths]
        except ValueError:  # a path out of reach: the method says so at the first tick, located
            return None, None
        return [ops.PeriodicTable(table, self.every, outputs, path.rows)
                for table, path in zip(tables, ctx._paths)], None


class _Tabulated:
    """Samples of one trajectory, computed a period (or a chunk) at a time, for some rows."""

    def __init__(self, rows, trajectory, cycle):
        self.rows, self.trajectory, self.cycle = rows, trajectory, cycle
        self.table, self.first = None, None

    def _fill(self, first: int, dt: float) -> None:
        n = self.cycle or _CHUNK
        t = (first + np.arange(n)) * dt
        traj = self.trajectory(t)
        self.table = np.concatenate([traj.q, traj.qd, traj.qdd, traj.x], axis=1)
        self.first = first

    def periodic_table(self, dt: float) -> np.ndarray:
        """The (cycle, 12) table of a periodic path: row k % cycle is tick k's sample."""
        if self.table is None:
            self._fill(0, dt)
        return self.table

    def row(self, k: int, dt: float) -> np.ndarray:
        if self.cycle:
            if self.table is None:
                self._fill(0, dt)
            return self.table[k % self.cycle]
        if self.table is None or not self.first <= k < self.first + _CHUNK:
            self._fill(k, dt)
        return self.table[k - self.first]


class _CirclePath(_TrajectorySource):
    """Paths on the paper's circle: its radius and centre, and a trajectory class to build."""

    path: type = Circle
    per_row_names = ("radius", "period", "centre")
    radius = Param(0.15, unit="m", minimum=1e-6, per_row=True, doc="circle radius")
    centre = Param(None, kind="array", shape=(3,), optional=True, unit="m", per_row=True,
                   doc="centre (unset: wrist position at q = (0, π/4, −π))")

    def make(self, values):
        centre = values["centre"]
        return self.path(values["radius"], values["period"], None if centre is None else tuple(centre))

    def repeats_every(self, values):
        return values["period"]


@register
class CircleTrajectory(_CirclePath):
    """The wrist centre goes round a vertical circle at constant speed (paper, Table 1):
    x(t) = c + r(cos ωt·ŷ + sin ωt·ẑ), c = wrist position at q = (0, π/4, −π), ω = 2π/period.
    Joint values by IK (elbow up), q̇ = J⁻¹ẋ, q̈ = J⁻¹(ẍ − J̇q̇)."""

    summary = "the paper's circle (Table 1), joint values by IK"
    path = Circle
    period = Param(4.0, unit="s", minimum=1e-6, per_row=True, doc="time per revolution")


@register
class CompositeTrajectory(_CirclePath):
    """Our definition of the paper's 'composite trajectory' (Table 2, never defined there):
    in four equal quarters of the period, the circle once, then the three sides of the
    inscribed equilateral triangle, each rest-to-rest with quintic time scaling (C² and
    periodic)."""

    summary = "circle once, then three rest-to-rest lines (Table 2; our definition)"
    path = Composite
    period = Param(16.0, unit="s", minimum=1e-6, per_row=True, doc="time for the whole path")


@register
class JointQuinticTrajectory(_TrajectorySource):
    """Rest-to-rest joint-space quintic from q0 to q1 over ``duration``, then held."""

    summary = "joint-space rest-to-rest quintic"
    per_row_names = ("q0", "q1", "duration")
    q0 = Param([0.0, math.pi / 4, -math.pi], kind="array", shape=(3,), unit="rad", per_row=True,
               doc="start")
    q1 = Param(kind="array", shape=(3,), unit="rad", per_row=True, doc="end")
    duration = Param(2.0, unit="s", minimum=1e-6, per_row=True, doc="move time")
    example_params = {"q1": [0.5, 0.5, -2.5]}

    def make(self, values):
        return JointQuintic(values["q0"], values["q1"], values["duration"])


@register
class JointSineTrajectory(_TrajectorySource):
    """q_d = offset + amplitude·sin(2π·frequency·t + phase), per joint."""

    summary = "joint-space sinusoids"
    per_row_names = ("amplitude", "frequency", "offset", "phase")
    amplitude = Param(0.2, kind="array", ndim=(0, 1), unit="rad", per_row=True, doc="amplitude")
    frequency = Param(0.25, kind="array", ndim=(0, 1), unit="Hz", per_row=True, doc="frequency")
    offset = Param([0.0, math.pi / 4, -math.pi], kind="array", ndim=(0, 1), unit="rad", per_row=True,
                   doc="offset")
    phase = Param(0.0, kind="array", ndim=(0, 1), unit="rad", per_row=True, doc="phase")

    def make(self, values):
        return JointSine(values["amplitude"], values["frequency"], values["offset"], values["phase"])

    def repeats_every(self, values):
        f = np.atleast_1d(values["frequency"])
        return 1.0 / f[0] if np.all(f == f[0]) and f[0] > 0 else None


@register
class WristPosition(Block):
    """Forward kinematics: wrist-centre position x (m) of joint angles q (rad)."""

    summary = "wrist-centre forward kinematics"

    def setup(self):
        self.add_input("q", 3, unit="rad", doc="joint angles")
        self.add_output("x", 3, unit="m", doc="wrist-centre position, base frame")

    def outputs(self, t, ctx):
        ctx.x[...] = wrist_position(ctx.q)
