"""A sweep's plan: its configurations, cut into batches (chunks), each with a key.

Configurations that differ only in per-row quantities (parameters declared ``per_row``, and
the seed) share a batch, one row each; configurations that differ in anything else (``T``,
``nn.gradient``, ...) go into different batches. A chunk's key hashes the diagram's text
(every file of its ``extends`` chain), the fixed overrides, the files its blocks read (an FMU's
resolved path and sha256, ``Diagram.key_material``), the chunk's configurations, the
metrics, the code version and the engine that runs (numpy where a compiled run falls back),
so a stored chunk is only ever reused for exactly that work.
"""
from __future__ import annotations

import copy
import functools
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import catalog
from ..core.errors import DiagramError, SourceLocation
from ..core.results import code_fingerprint, numerical_versions
from ..core.engines import AUTO, check_engine, engine_that_runs
from ..core.solver import with_setting
from ..io.plugins import load_plugins
from ..io.spec import (DiagramSpec, apply_overrides, build_diagram, is_solver_setting, load_spec,
                       set_block_param, set_solver_setting, settable_blocks)
from ..io.subsystems import SUBSYSTEM
from . import metrics as _metrics
from .axes import Axis, product, read_list, axes_from_section

TOP_LEVEL = ("seed", "T")
DEFAULT_CHUNK = 250


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of every module of the package and of the numerical packages' versions: results of
    other code are never reused."""
    payload = json.dumps({"code": code_fingerprint(), "versions": numerical_versions()}, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=repr).encode()).hexdigest()[:16]


@dataclass
class Chunk:
    """One batch: ``configs`` (tuples in the order of the plan's names), run as rows."""

    index: int
    configs: list[tuple]
    positions: list[int]     # where its configurations are in the plan
    key: str = ""


@dataclass
class Plan:
    """What to run: the diagram (spec with fixed overrides), the swept names and configurations,
    the metrics, and the chunks."""

    diagram: str
    spec: DiagramSpec
    names: list[str]
    configs: list[tuple]
    metrics: _metrics.MetricSpec
    duration: float
    chunks: list[Chunk] = field(default_factory=list)
    per_row: dict[str, bool] = field(default_factory=dict)
    engine: str = "auto"         # the Simulator's engine: auto, numpy or compiled
    runs_on: str = ""            # the engine that runs it here (numpy where compiled falls back)
    native_ticks: bool = False   # every block's tick has a form an engine runs outside Python
    # Diagram.key_material of the first chunk's diagram, less the swept names' files
    key_material: dict = field(default_factory=dict)

    @property
    def diagram_hash(self) -> str:
        """Hash of the diagram's text (all files of its extends chain), fixed overrides and the
        files its blocks read (an FMU's resolved path and sha256), but those of swept names."""
        return _digest(self.key_material)

    def chunk_spec(self, chunk: Chunk, *, keep_history: bool = False) -> tuple[DiagramSpec, int, Any]:
        """(spec with this chunk's values and the metric blocks, batch, seed) for one chunk;
        the diagram's own record list is kept only with ``keep_history``."""
        spec = copy.deepcopy(self.spec)
        rows = len(chunk.configs)
        seed: Any = spec.seed
        for j, name in enumerate(self.names):
            values = [c[j] for c in chunk.configs]
            where = SourceLocation(f"sweep axis {name}")
            if name == "seed":
                seed = [int(v) for v in values]
            elif name == "T":
                spec.T = float(values[0])
            elif name in spec.params:  # a shared parameter
                spec.params[name] = ({"per_row": values} if self.per_row[name] else values[0], where)
            elif is_solver_setting(spec, name):  # batch-wide: chunks split by its value
                set_solver_setting(spec, name, values[0], where)
            else:
                set_block_param(spec, name, {"per_row": values} if self.per_row[name] else values[0],
                                where, "sweep axis")
        return _metrics.attach(spec, self.metrics, keep_record=keep_history), rows, seed


def make_plan(diagram: str | Path, *, grid: list[Axis] | None = None, configs_csv: str | Path | None = None,
              overrides: list[str] | None = None, chunk_size: int | None = None,
              engine: str | None = None, metrics=None) -> Plan:
    """Plan a sweep of ``diagram`` over the product of ``grid`` (or the ``sweep:`` section's
    grid), or over the configurations of a CSV list, run with ``engine`` (auto, numpy or
    compiled; the engine that runs is part of the chunks' keys: a chaotic run's numbers differ between engines by more than
    round-off), measuring ``metrics`` (``NAME=EXPR`` texts as ``--metric`` takes them, or a
    mapping name -> 'a.port - b.port'; default: the ``sweep:`` section's). Errors are
    DiagramErrors naming the axis or the metric."""
    base = apply_overrides(load_spec(diagram), overrides)
    section = base.sweep or {}
    if configs_csv is not None:
        if grid:
            raise DiagramError("give either --grid axes or a --list of configurations, not both")
        names, configs = read_list(configs_csv)
    else:
        axes = grid or axes_from_section(section, str(diagram))
        if not axes:
            raise DiagramError("nothing to sweep: give --grid NAME=VALUES, --list FILE.csv or a "
                               "'sweep: grid:' section in the diagram")
        names, configs = product(axes)
    if base.duration is None:
        raise DiagramError("the diagram sets no 'duration'; add --set duration=SECONDS")
    if isinstance(base.seed, list) and "seed" not in names:
        raise DiagramError("the diagram gives one seed per row; sweep a seed axis instead "
                           "(--grid seed=0:10)")
    duration = base.duration
    measured = _metrics.metric_spec(base, duration, given=_metrics.given_metrics(metrics), file=str(diagram))
    for name, where in zip(measured.names, measured.locations):
        if name in names:
            raise DiagramError(f"metric {name} has the name of a swept axis; the table needs one "
                               "column each", location=where)
    engine = check_engine(AUTO if engine is None else engine)  # the Simulator's default
    size = chunk_size or section.get("chunk") or DEFAULT_CHUNK
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise DiagramError(f"the chunk size must be a positive integer, got {size!r}")
    plan = Plan(str(diagram), base, names, configs, measured, duration, engine=engine)
    plan.per_row = {n: _per_row(base, n) for n in names}
    _check_solver_values(base, names, configs)
    plan.chunks = _chunks(plan, size)
    first = _check(plan)
    plan.runs_on = engine_that_runs(engine, {type(b) for b in first.blocks.values()})  # in the keys
    plan.native_ticks = _ticks_outside_python(first, engine)
    _key_chunks(plan, first)
    return plan


def _check_solver_values(spec: DiagramSpec, names, configs) -> None:
    """Every value of a ``solver.<setting>`` axis checked before anything runs (an unknown
    setting or a bad value is a DiagramError naming the axis)."""
    for j, name in enumerate(names):
        if is_solver_setting(spec, name):
            for config in configs:
                with_setting(spec.solver, name.split(".", 1)[1], config[j],
                             location=SourceLocation(f"sweep axis {name}"))


def _ticks_outside_python(diagram, engine: str) -> bool:
    """Whether an available engine other than numpy has a form of every block's tick (an
    implementation, or the C of its tick_ops), so the run's ticks can leave Python (and its
    GIL): what makes threads pay (:func:`~blocks.sweep.execute.default_threads`)."""
    from ..core.block import Block
    from ..core.contract import overrides
    from ..core.engines import NUMPY, implementation_for

    name = engine_that_runs(engine)
    if name == NUMPY:
        return False
    return all(type(b).tick_ops is not Block.tick_ops or implementation_for(b, name) is not None
               or not (overrides(b, "outputs") or overrides(b, "update")
                       or any(p.compute for p in b.output_ports.values()))
               for b in diagram.blocks.values())


def _per_row(spec: DiagramSpec, name: str) -> bool:
    """Can ``name`` take one value per batch row? (seed yes; T, duration no; block.param by its
    declaration). Unknown names are DiagramErrors."""
    where = SourceLocation(f"sweep axis {name}")
    if name == "seed":
        return True
    if name in TOP_LEVEL:
        return False
    if name in spec.params:  # a shared parameter: per row where what it sets is
        return True
    if is_solver_setting(spec, name):  # one solver per batch (values: _check_solver_values)
        return False
    block, dot, param = name.partition(".")
    if not dot:
        raise DiagramError(f"cannot sweep '{name}': use seed, T, a shared parameter, "
                           f"solver.<setting> or block.param", location=where)
    if block not in spec.blocks:
        raise DiagramError(f"sweep axis names an unknown block; blocks are: "
                           f"{', '.join(settable_blocks(spec))}",
                           block=block, location=where)
    btype = spec.blocks[block].type
    if btype == SUBSYSTEM:  # a subsystem's parameter: per row where what it sets is
        declared = spec.subsystems[block].params
        if param not in declared:
            raise DiagramError(f"unknown parameter of this subsystem; known: "
                               f"{', '.join(declared) or 'none'}", block=block, param=param,
                               location=where)
        return True
    reg = catalog.registry()
    specs = reg.get(btype).param_specs() if btype in reg else {}
    if param not in specs:
        raise DiagramError(f"unknown parameter; known: {', '.join(sorted(specs))}", block=block,
                           param=param, location=where)
    return specs[param].per_row


def _chunks(plan: Plan, size: int) -> list[Chunk]:
    """Group configurations by their batch-wide values, in plan order, then cut into chunks."""
    fixed = [j for j, n in enumerate(plan.names) if not plan.per_row[n]]
    groups: dict[str, list[int]] = {}
    for i, c in enumerate(plan.configs):
        groups.setdefault(json.dumps([c[j] for j in fixed], default=repr), []).append(i)
    chunks, order = [], []
    for members in groups.values():
        for k in range(0, len(members), size):
            order.append(members[k:k + size])
    return [Chunk(index, [plan.configs[i] for i in members], members) for index, members in enumerate(order)]


def _key_chunks(plan: Plan, first) -> None:
    """Each chunk's key, with the files its diagram reads: those of the first chunk's diagram
    ``first``, but a swept name that names a file (an FMU's path) is read per chunk. The fixed
    file parameters are set to the files' resolved paths, so that every chunk, wherever it is
    built, reads the file its key holds."""
    material = first.key_material()
    swept = [n for n in plan.names if n in material["files"]]
    plan.key_material = {**material, "files": {n: f for n, f in material["files"].items() if n not in swept}}
    for name, (path, _) in plan.key_material["files"].items():
        block, param = name.split(".", 1)
        plan.spec.blocks[block].params[param] = path
    for chunk in plan.chunks:
        files = {n: f for n, f in _build(plan, chunk)[0].file_digests().items() if n in swept} if swept else {}
        chunk.key = _digest({"diagram": plan.diagram_hash, "names": plan.names, "configs": chunk.configs,
                             "files": files,
                             "metrics": [plan.metrics.exprs, plan.metrics.start, plan.metrics.stop],
                             "code": code_version(), "engine": plan.runs_on})


def _build(plan: Plan, chunk: Chunk):
    """(diagram, rows) of one chunk."""
    spec, rows, _ = plan.chunk_spec(chunk)
    load_plugins(spec.plugins)  # before the registry is copied: their types are in it
    return build_diagram(spec, _metrics.registry_with_metrics(catalog.registry())), rows


def _check(plan: Plan):
    """Build the first chunk's diagram once, so a bad value fails before anything runs; returns it."""
    diagram, rows = _build(plan, plan.chunks[0])
    for block in diagram.blocks.values():
        block.check_batch(rows)
    return diagram
