"""Metrics computed while a sweep runs, so memory does not grow with the run's length.

A metric is Σ‖a − b‖² (or Σ‖a‖²) over the ticks of a time window, summed by a small block
added to the diagram; nothing of the history is recorded. The defaults are the paper's
tracking errors over the second half of the run (the circle's second period):

    Ep: traj.q_d - plant.q      (rad²)
    Ev: traj.qd_d - plant.qd    (rad²/s²)
    Ec: traj.x_d - wrist.x      (m²)

``final_error`` is ‖a − b‖ of the first metric at the last tick.
"""
from __future__ import annotations

import copy
import re
from dataclasses import dataclass

import numpy as np

from ..core import Block, Param, ops
from ..core.block import Registry
from ..core.errors import DiagramError, SourceLocation
from ..io.spec import BlockSpec, DiagramSpec, WireSpec

DEFAULT_METRICS = {"Ep": "traj.q_d - plant.q", "Ev": "traj.qd_d - plant.qd", "Ec": "traj.x_d - wrist.x"}
_SIGNAL = r"[A-Za-z_]\w*\.[A-Za-z_]\w*"
_EXPR = re.compile(rf"^\s*({_SIGNAL})\s*(?:-\s*({_SIGNAL})\s*)?$")
PREFIX = "sweep_metric_"


class WindowedSquareSum(Block):
    """Σ‖u‖² over the ticks with start ≤ t < stop, and ‖u‖² at the latest tick (a sink for
    sweeps: state only, read at the end of the run)."""

    type_name = "WindowedSquareSum"
    summary = "sum of squares of the input over a time window (sweep metrics)"
    start = Param(0.0, unit="s", minimum=0.0, doc="first time summed")
    stop = Param(None, kind="float", optional=True, unit="s", doc="end of the window, excluded (unset: never)")

    def setup(self):
        self.add_input("u", None, doc="signal whose squares are summed")
        self.add_output("y", 1, depends_on=(), doc="the sum so far")
        self.add_state("total", 1, doc="Σ‖u‖² over the window so far")
        self.add_state("last", 1, doc="‖u‖² at the latest tick")

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.total)

    def update(self, t, ctx):
        # Σ u_i² summed left to right, as the compiled engine's runner sums it (einsum's order
        # depends on numpy's SIMD width)
        sq, u = ctx.last, ctx.u
        if u.shape[1]:
            np.multiply(u[:, :1], u[:, :1], out=sq)
        else:
            sq[...] = 0.0
        for i in range(1, u.shape[1]):
            sq += u[:, i:i + 1] * u[:, i:i + 1]
        half = 0.5 * ctx.dt  # a tick belongs to the window by its index, not by round-off
        if t >= self.start - half and (self.stop is None or t < self.stop - half):
            np.add(ctx.total, sq, out=ctx.total)  # no Context.__setattr__ per tick

    def tick_ops(self, ctx):
        return [ops.Copy(ctx.y, ctx.total)], [ops.WindowedSquareSum(
            ctx.u, ctx.total, ctx.last, ctx.T, ctx.dt, self.start, self.stop)]


@dataclass(frozen=True)
class MetricSpec:
    """Named metrics (name -> 'a.port - b.port' or 'a.port') over the window [start, stop) s."""

    exprs: tuple[tuple[str, str], ...]
    start: float
    stop: float

    @property
    def names(self) -> list[str]:
        return [n for n, _ in self.exprs]


def metric_spec(section: dict | None, duration: float, *, file: str = "sweep") -> MetricSpec:
    """Metrics and window from a ``sweep:`` section (``metrics:``, ``window: [start, stop]``),
    defaulting to the paper's E_p, E_v, E_c over the second half of ``duration`` (s)."""
    section = section or {}
    exprs = section.get("metrics") or DEFAULT_METRICS
    window = section.get("window") or [duration / 2, duration]
    where = SourceLocation(f"{file}: sweep")
    if (not isinstance(window, list) or len(window) != 2
            or not all(isinstance(w, (int, float)) and not isinstance(w, bool) for w in window)
            or not 0 <= window[0] < window[1]):
        raise DiagramError(f"'window' must be [start, stop] in s with 0 <= start < stop, got {window!r}",
                           location=where)
    if not isinstance(exprs, dict):
        raise DiagramError("'metrics' must map names to 'a.port - b.port'", location=where)
    for name, expr in exprs.items():
        if not isinstance(expr, str) or not _EXPR.match(expr) or not re.match(r"^[A-Za-z_]\w*$", str(name)):
            raise DiagramError(f"metric {name!r}: write NAME: a.port - b.port (or a.port), got {expr!r}",
                               location=where)
    return MetricSpec(tuple((str(k), v) for k, v in exprs.items()), float(window[0]), float(window[1]))


def attach(spec: DiagramSpec, metrics: MetricSpec, *, keep_record: bool = False) -> DiagramSpec:
    """A copy of ``spec`` with one summing block per metric (and a Sum for a difference). Only
    the first metric's sum is recorded (the history is not kept) unless ``keep_record``."""
    out = copy.deepcopy(spec)
    where = SourceLocation("sweep metrics")
    for name, expr in metrics.exprs:
        a, b = _EXPR.match(expr).groups()
        for signal in (a, b) if b is not None else (a,):
            if signal.split(".")[0] not in spec.blocks:
                default = " (a default metric: the paper's tracking errors; give the diagram a " \
                          "'sweep: metrics:' section)" if DEFAULT_METRICS.get(name) == expr else ""
                raise DiagramError(f"metric {name} reads '{signal}', but the diagram has no block "
                                   f"'{signal.split('.')[0]}'{default}", location=where)
        block = PREFIX + name
        out.blocks[block] = BlockSpec(block, WindowedSquareSum.type_name,
                                      {"start": metrics.start, "stop": metrics.stop}, {}, where, where)
        if b is None:
            out.wires.append(WireSpec(a, f"{block}.u", where))
        else:
            diff = block + "_diff"
            out.blocks[diff] = BlockSpec(diff, "Sum", {"signs": "+-"}, {}, where, where)
            out.wires += [WireSpec(a, f"{diff}.u1", where), WireSpec(b, f"{diff}.u2", where),
                          WireSpec(f"{diff}.y", f"{block}.u", where)]
    if not keep_record:
        out.record = [(f"{PREFIX}{metrics.names[0]}.y", where)]
    return out


def registry_with_metrics(base: Registry) -> Registry:
    """The diagram registry plus the metric block (diagram files themselves cannot name it)."""
    reg = Registry(dict(base.types))
    reg.register(WindowedSquareSum)
    return reg


def read(sim, metrics: MetricSpec) -> dict[str, np.ndarray]:
    """Each metric's value per batch row at the end of a run, and ``final_error``."""
    out = {name: sim.signal(f"{PREFIX}{name}.total")[:, 0] for name in metrics.names}
    out["final_error"] = np.sqrt(sim.signal(f"{PREFIX}{metrics.names[0]}.last")[:, 0])
    return out
