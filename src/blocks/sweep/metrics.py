"""Metrics computed while a sweep runs, so memory does not grow with the run's length.

A metric is Σ‖a − b‖² (``a.port - b.port``) or Σ‖a‖² (``a.port``) over the ticks of a time
window, summed by a small block added to the diagram; nothing of the history is recorded. The
diagram declares its metrics (``sweep: {metrics: {E: ref.y - plant.y}, window: [start, stop]}``,
inherited through ``extends``), or the command line gives them (``--metric NAME=EXPR``,
repeatable, replacing the diagram's as ``--grid`` replaces its grid). The window defaults to the
second half of the run. There is no default metric: what a diagram's error is, only its author
knows, so a sweep without any is an error that says how to declare one.

``final_error`` is ‖a − b‖ of the first metric at the last tick.
"""
from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from ..core import Block, Param, ops
from ..core.registry import Registry
from ..core.errors import DiagramError, SourceLocation
from ..io.spec import METRIC_FORM, METRIC_NAME_PATTERN, METRIC_PATTERN, BlockSpec, DiagramSpec, WireSpec

_EXPR = re.compile(METRIC_PATTERN)
PREFIX = "sweep_metric_"
#: the table's columns besides the swept names and the metrics: no metric may take their names
RESULT_COLUMNS = ("diverged_at", "terminated_at", "final_error")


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
    """Named metrics (name -> 'a.port - b.port' or 'a.port') over the window [start, stop) s;
    ``locations``: where each was declared (a diagram's line, or ``--metric ...``), for errors
    (not part of what the metrics are: equal specs from other places are equal)."""

    exprs: tuple[tuple[str, str], ...]
    start: float
    stop: float
    locations: tuple[SourceLocation | None, ...] = field(default=(), compare=False)

    @property
    def names(self) -> list[str]:
        return [n for n, _ in self.exprs]

    def location(self, i: int) -> SourceLocation:
        """Where metric ``i`` was declared."""
        where = self.locations[i] if i < len(self.locations) else None
        return where or SourceLocation("sweep metrics")


Given = tuple[str, str, SourceLocation]


def _checked(name, expr, where: SourceLocation) -> Given:
    if not isinstance(name, str) or not re.match(METRIC_NAME_PATTERN, name.strip()):
        raise DiagramError(f"a metric's name is an identifier (E, Ep, ...), got {name!r}", location=where)
    if not isinstance(expr, str) or not _EXPR.match(expr):
        raise DiagramError(f"metric {name.strip()}: write {name.strip()}={METRIC_FORM}, got {expr!r}",
                           location=where)
    return name.strip(), expr.strip(), where


def parse_metric_option(text: str) -> Given:
    """(name, expression, location) of ``NAME=EXPR`` from the command line
    (``--metric 'E=ref.y - plant.y'``)."""
    where = SourceLocation(f"--metric {text}")
    name, sep, expr = text.partition("=")
    if not sep:
        raise DiagramError("a metric is written NAME=EXPR, e.g. 'E=ref.y - plant.y'", location=where)
    return _checked(name, expr, where)


def given_metrics(metrics: Mapping[str, str] | Sequence[str] | None) -> list[Given] | None:
    """Metrics given instead of the diagram's: ``NAME=EXPR`` texts (as ``--metric`` takes them)
    or a mapping name -> expression; None when none are given. A name given twice is an error."""
    if metrics is None:
        return None
    if isinstance(metrics, str):
        metrics = [metrics]
    if isinstance(metrics, Mapping):
        out = [_checked(n, e, SourceLocation(f"metric {n}")) for n, e in metrics.items()]
    else:
        out = [parse_metric_option(text) for text in metrics]
    names = [n for n, _, _ in out]
    for (name, _, where) in out:
        if names.count(name) > 1:
            raise DiagramError(f"metric {name} is given twice", location=where)
    return out or None


def metric_spec(spec: DiagramSpec, duration: float, *, given: Sequence[Given] | None = None,
                file: str = "sweep") -> MetricSpec:
    """The metrics and window of a sweep of ``spec``: ``given`` (:func:`given_metrics`) or the
    ``sweep:`` section's ``metrics``, over its ``window`` ([start, stop] s; default the second
    half of ``duration``, s). No metric at all is a DiagramError naming ``file`` that says how
    to declare one."""
    section = spec.sweep or {}
    where = spec.sweep_locations
    if given:
        entries = list(given)
    else:
        entries = [(n, e, where.get(f"metrics.{n}")) for n, e in (section.get("metrics") or {}).items()]
    if not entries:
        raise DiagramError("nothing to measure: the diagram declares no metrics; add to it "
                           "'sweep: {metrics: {E: ref.y - plant.y}}' (Σ‖ref.y − plant.y‖² over the "
                           "window) or give --metric 'E=ref.y - plant.y' (Python: metrics=...)",
                           location=SourceLocation(file))
    for name, _, loc in entries:
        if name in RESULT_COLUMNS:
            raise DiagramError(f"metric {name}: the sweep's table has a column '{name}' already; "
                               "choose another name", location=loc)
    window = section.get("window") or [duration / 2, duration]
    if (not isinstance(window, list) or len(window) != 2
            or not all(isinstance(w, (int, float)) and not isinstance(w, bool) for w in window)
            or not 0 <= window[0] < window[1]):
        raise DiagramError(f"'window' must be [start, stop] in s with 0 <= start < stop, got {window!r}",
                           location=where.get("window") or SourceLocation(f"{file}: sweep"))
    return MetricSpec(tuple((n, e) for n, e, _ in entries), float(window[0]), float(window[1]),
                      tuple(loc for _, _, loc in entries))


def attach(spec: DiagramSpec, metrics: MetricSpec, *, keep_record: bool = False) -> DiagramSpec:
    """A copy of ``spec`` with one summing block per metric (and a Sum for a difference), wired
    where the metric was declared (so a bad port names that line). Only the first metric's sum
    is recorded (the history is not kept) unless ``keep_record``. A metric that reads a block
    the diagram does not have is a DiagramError at the metric's location."""
    out = copy.deepcopy(spec)
    for i, (name, expr) in enumerate(metrics.exprs):
        where = metrics.location(i)
        a, b = _EXPR.match(expr).groups()
        for signal in (a, b) if b is not None else (a,):
            if signal.split(".")[0] not in spec.blocks:
                raise DiagramError(f"metric {name} reads '{signal}', but the diagram has no block "
                                   f"'{signal.split('.')[0]}'; blocks are: {', '.join(spec.blocks)}",
                                   location=where)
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
        out.record = [(f"{PREFIX}{metrics.names[0]}.y", metrics.location(0))]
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
