"""Diagram files: their format, ``extends`` and ``--set`` overrides, and building a Diagram.

Format (every key but ``T`` and ``blocks`` optional)::

    name: scheme_b               # default: the file name
    description: one line
    extends: base.yaml           # path relative to this file; see merge_specs
    T: 0.005                     # base sample time, s
    duration: 8.0                # default run length, s
    seed: 0                      # int, or one int per batch row
    batch: 1
    blocks:
      ref:  {type: Constant, params: {value: [1.0]}}
      loop: {type: Gain, params: {K: $K}, every: 1}
      ctl:  {type: Subsystem, params: {diagram: controller.yaml}}   # see blocks.io.subsystems
    wires:
      - ref.y -> loop.u          # several destinations: 'a.y -> b.u, c.u'
    record: [loop.y]             # default: every output
    limits: {loop.y: 100.0}      # stop the run if |signal| exceeds the bound
    remove: [old_block]          # with extends: drop a parent's block and its wires
    params: {K: 2.0}             # shared parameters, referenced as $K (see blocks.io.subsystems)
    plugins: [my_blocks]         # installed modules whose import registers block types
    sweep:                       # read by `blocks sweep` only; see blocks.sweep
      grid: {loop.K: "logspace(-1, 1, 20)"}
      metrics: {E: ref.y - loop.y}   # Σ‖ref.y − loop.y‖² over the window
      window: [4.0, 8.0]         # s, default: the second half of the run
      chunk: 250
"""
from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..core.registry import Registry
from ..core.builder import DiagramBuilder
from ..core.diagram import Diagram
from ..core.errors import DiagramError, SourceLocation
from ..core.flatten import INPORT, OUTPORT, SEP
from ..core.params import brief_repr
from ..core.settings import check_batch, check_seed, steps_for
from ..core.solver import Solver, check_solver, with_setting
from .located_yaml import LocatedDict, LocatedList, load_located, load_located_file
from .plugins import load_plugins, parse_plugins
from .subsystems import (DIAGRAM_PARAM, SUBSYSTEM, SubsystemSpec, check_subsystem,
                         include_subsystems, parse_params, resolved_params)

TOP_KEYS = ("name", "description", "extends", "T", "duration", "seed", "batch", "solver", "params",
            "plugins", "blocks", "wires", "record", "limits", "remove", "sweep")
BLOCK_KEYS = ("type", "params", "every", "doc")
SWEEP_KEYS = ("grid", "metrics", "window", "chunk")
_PORT = r"[A-Za-z_]\w*(?:/[A-Za-z_]\w*)*\.[A-Za-z_]\w*"
#: a sweep metric: Σ‖a − b‖² (``a.port - b.port``) or Σ‖a‖² (``a.port``) over the window; the
#: groups are a and b
METRIC_PATTERN = rf"^\s*({_PORT})\s*(?:-\s*({_PORT})\s*)?$"
METRIC_NAME_PATTERN = r"^[A-Za-z_]\w*$"
METRIC_FORM = "a.port - b.port (Σ‖a − b‖²) or a.port (Σ‖a‖²)"
_MAX_EXTENDS = 16


@dataclass
class BlockSpec:
    name: str
    type: str
    params: dict[str, Any]
    param_locations: dict[str, SourceLocation]
    location: SourceLocation | None
    type_location: SourceLocation | None


@dataclass
class WireSpec:
    src: str
    dst: str
    location: SourceLocation | None


@dataclass
class DiagramSpec:
    """A diagram file after parsing, ``extends`` and overrides, before building."""

    name: str
    T: float | None = None
    duration: float | None = None
    seed: Any = 0
    batch: int = 1
    solver: Solver = field(default_factory=Solver)  # of the continuous states (blocks.core.solver)
    description: str = ""
    blocks: dict[str, BlockSpec] = field(default_factory=dict)
    wires: list[WireSpec] = field(default_factory=list)
    record: list[tuple[str, SourceLocation | None]] = field(default_factory=list)
    limits: dict[str, tuple[float, SourceLocation | None]] = field(default_factory=dict)
    locations: dict[str, SourceLocation | None] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    texts: dict[str, str] = field(default_factory=dict)
    overrides: list[str] = field(default_factory=list)
    remove: list[tuple[str, SourceLocation | None]] = field(default_factory=list)
    sweep: dict[str, Any] | None = None     # the `sweep:` section (plain values), for blocks.sweep
    # where its entries are: "grid", "metrics", "window", "chunk" and "metrics.NAME" (the expression)
    sweep_locations: dict[str, SourceLocation | None] = field(default_factory=dict)
    # shared parameters: name -> (value, where given); see blocks.io.subsystems
    params: dict[str, tuple[Any, SourceLocation | None]] = field(default_factory=dict)
    plugins: list[tuple[str, SourceLocation | None]] = field(default_factory=list)
    subsystems: dict[str, SubsystemSpec] = field(default_factory=dict)  # path -> what it is


# ---------------------------------------------------------------------- parsing
def _expect(value, kind, what: str, where) -> Any:
    if not isinstance(value, kind):
        names = {dict: "a mapping", list: "a list", str: "a string"}
        raise DiagramError(f"{what} must be {names.get(kind, kind)}, got {brief_repr(value)}", location=where)
    return value


def _number(value, what, where, *, positive=False, integer=False):
    ok = isinstance(value, int) if integer else isinstance(value, (int, float))
    if ok and not integer:  # .inf, .nan and integers too large for a float are no durations
        try:
            ok = math.isfinite(value)
        except OverflowError:
            ok = False
    if isinstance(value, bool) or not ok or (positive and not value > 0) or value != value:
        raise DiagramError(f"{what} must be a {'positive ' if positive else ''}"
                           f"{'integer' if integer else 'number'}, got {brief_repr(value)}", location=where)
    return value


def parse_spec(data: Any, file: str, *, name: str | None = None, text: str = "") -> tuple[DiagramSpec, str | None]:
    """Turn one file's located YAML into a DiagramSpec. Returns (spec, extends-path or None)."""
    file_loc = SourceLocation(file, 1, 1)
    if data is None:
        raise DiagramError("the diagram file is empty", location=file_loc)
    if not isinstance(data, LocatedDict):
        raise DiagramError(f"a diagram file must be a mapping of keys ({', '.join(TOP_KEYS)}), "
                           f"got {brief_repr(data)}", location=getattr(data, "location", file_loc))
    for key in data:
        if key not in TOP_KEYS:
            raise DiagramError(f"unknown key '{key}'; a diagram has: {', '.join(TOP_KEYS)}",
                               location=data.key_loc(key))
    spec = DiagramSpec(name=name or Path(file).stem, files=[file], texts={file: text})
    spec.locations = {k: data.loc(k) for k in data}
    if "name" in data:
        spec.name = _expect(data["name"], str, "'name'", data.loc("name"))
    if "description" in data:
        spec.description = _expect(data["description"], str, "'description'", data.loc("description"))
    if "T" in data:
        spec.T = float(_number(data["T"], "'T' (sample time, s)", data.loc("T"), positive=True))
    if "duration" in data:
        spec.duration = float(_number(data["duration"], "'duration' (s)", data.loc("duration"),
                                      positive=True))
    if "batch" in data:
        spec.batch = _number(data["batch"], "'batch'", data.loc("batch"), positive=True, integer=True)
    if "seed" in data:
        spec.seed = _parse_seed(data["seed"], data.loc("seed"))
    if "solver" in data:
        spec.solver = check_solver(_plain(data["solver"]), location=data.loc("solver"))
    if "blocks" in data:
        blocks = _expect(data["blocks"], dict, "'blocks'", data.loc("blocks"))
        for bname, entry in blocks.items():
            spec.blocks[bname] = _parse_block(bname, entry, blocks)
    if "wires" in data:
        spec.wires = _parse_wires(data["wires"], data.loc("wires"))
    if "record" in data:
        rec = _expect(data["record"], list, "'record'", data.loc("record"))
        for i, sig in enumerate(rec):
            spec.record.append((_expect(sig, str, "a recorded signal", rec.loc(i)), rec.loc(i)))
    if "limits" in data:
        lim = _expect(data["limits"], dict, "'limits'", data.loc("limits"))
        for sig, bound in lim.items():
            _expect(sig, str, "a limited signal", lim.key_loc(sig))
            spec.limits[sig] = (float(_number(bound, f"the limit of '{sig}'", lim.loc(sig),
                                              positive=True)), lim.loc(sig))
    if "sweep" in data:
        spec.sweep, spec.sweep_locations = _parse_sweep(data["sweep"], data.loc("sweep"))
    if "params" in data:
        spec.params = parse_params(data["params"], data.loc("params"))
    if "plugins" in data:
        spec.plugins = parse_plugins(data["plugins"], data.loc("plugins"))
    extends = None
    if "extends" in data:
        extends = _expect(data["extends"], str, "'extends'", data.loc("extends"))
    if "remove" in data:
        if extends is None:
            raise DiagramError("'remove' only makes sense with 'extends'", location=data.key_loc("remove"))
        rem = _expect(data["remove"], list, "'remove'", data.loc("remove"))
        spec.remove = [(_expect(r, str, "a removed block name", rem.loc(i)), rem.loc(i))
                                   for i, r in enumerate(rem)]
    return spec, extends


def _parse_sweep(value, where) -> tuple[dict[str, Any], dict[str, SourceLocation | None]]:
    """The ``sweep:`` section as plain values, with where each entry (and each metric) is. Its
    keys and the metrics' form are checked here; what they name is checked by the sweep."""
    section = _expect(value, dict, "'sweep'", where)
    locations = {}
    for key in section:
        if key not in SWEEP_KEYS:
            raise DiagramError(f"unknown key '{key}' in 'sweep'; it has: {', '.join(SWEEP_KEYS)}",
                               location=section.key_loc(key))
        locations[key] = section.loc(key)
    metrics = section.get("metrics")
    if metrics is not None:
        _expect(metrics, dict, "'sweep: metrics'", section.loc("metrics"))
        for name, expr in metrics.items():
            if not isinstance(name, str) or not re.match(METRIC_NAME_PATTERN, name):
                raise DiagramError(f"a metric's name is an identifier (E, Ep, ...), got {brief_repr(name)}",
                                   location=metrics.key_loc(name))
            if not isinstance(expr, str) or not re.match(METRIC_PATTERN, expr):
                raise DiagramError(f"metric {name}: write {name}: {METRIC_FORM}, got {brief_repr(expr)}",
                                   location=metrics.loc(name))
            locations[f"metrics.{name}"] = metrics.loc(name)
    return _plain(section), locations


def _parse_seed(value, where):
    if not isinstance(value, (int, list)) or isinstance(value, bool):
        raise DiagramError(f"'seed' must be a non-negative integer or a list of them, got "
                           f"{brief_repr(value)}", location=where)
    return check_seed(value, location=where)


def _parse_block(bname, entry, parent: LocatedDict) -> BlockSpec:
    where = parent.key_loc(bname)
    if not isinstance(bname, str):
        raise DiagramError(f"block names must be strings, got {brief_repr(bname)}", location=where)
    if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", bname):
        # 'a/b' is the name of block b inside subsystem a, given by a's own file
        raise DiagramError(f"block names must be identifiers, got {bname!r}"
                           + (" (a path names a block inside a subsystem; set it there, or "
                              "with --set)" if "/" in bname else ""), location=where)
    if not isinstance(entry, LocatedDict):
        raise DiagramError(f"a block entry must be a mapping with 'type' and 'params', got "
                           f"{brief_repr(entry)}", block=bname, location=parent.loc(bname))
    for key in entry:
        if key not in BLOCK_KEYS:
            raise DiagramError(f"unknown key '{key}' in block entry; allowed: {', '.join(BLOCK_KEYS)}",
                               block=bname, location=entry.key_loc(key))
    btype = entry.get("type")
    if btype is not None and not isinstance(btype, str):
        raise DiagramError(f"'type' must be a block type name, got {brief_repr(btype)}", block=bname,
                           location=entry.loc("type"))
    params = entry.get("params")
    if params is None:
        params = LocatedDict()
    if not isinstance(params, LocatedDict):
        raise DiagramError(f"'params' must be a mapping, got {brief_repr(params)}", block=bname,
                           location=entry.loc("params"))
    values = {}
    for k, v in params.items():
        try:
            values[k] = _plain(v)
        except (ValueError, RecursionError) as exc:
            raise DiagramError(f"value too large: {exc}", block=bname, param=str(k),
                               location=params.loc(k)) from None
    locs = {k: params.loc(k) for k in params}
    for k in values:
        if not isinstance(k, str):
            raise DiagramError(f"parameter names must be strings, got {brief_repr(k)}", block=bname,
                               location=params.key_loc(k))
    if "every" in entry:
        if "every" in values:
            raise DiagramError(f"'every' is given twice: here and in 'params' (line "
                               f"{params.key_loc('every').line}); give it once",
                               block=bname, param="every", location=entry.key_loc("every"))
        values["every"] = entry["every"]
        locs["every"] = entry.loc("every")
    return BlockSpec(bname, btype, values, locs, where, entry.loc("type") if "type" in entry else where)


_MAX_PARAM_ELEMENTS = 1_000_000


def _plain(value):
    """Located containers -> plain lists/dicts for block parameters.

    YAML aliases share one object; a file of nested aliases ("billion laughs") would expand
    exponentially in anything that walks it (numpy, repr), so a value with more than
    _MAX_PARAM_ELEMENTS elements once expanded is refused (ValueError)."""
    sizes: dict[int, int] = {}

    def expanded(v) -> int:
        if not isinstance(v, (dict, list)):
            return 1
        if id(v) not in sizes:
            sizes[id(v)] = 0  # a cycle counts once
            sizes[id(v)] = sum(expanded(x) for x in (v.values() if isinstance(v, dict) else v))
        return sizes[id(v)]

    if expanded(value) > _MAX_PARAM_ELEMENTS:
        raise ValueError(f"more than {_MAX_PARAM_ELEMENTS} elements (nested YAML aliases?)")

    def convert(v):
        if isinstance(v, dict):
            return {k: convert(x) for k, x in v.items()}
        if isinstance(v, list):
            return [convert(x) for x in v]
        return v

    return convert(value)


def _parse_wires(value, where) -> list[WireSpec]:
    wires = _expect(value, list, "'wires'", where)
    out = []
    for i, text in enumerate(wires):
        loc = wires.loc(i)
        if isinstance(text, LocatedDict) and len(text) == 1:
            # 'a.y: b.u' written without quotes parses as a one-key mapping
            (src, dst), = text.items()
            text = f"{src} -> {dst}"
        if not isinstance(text, str) or text.count("->") != 1:
            raise DiagramError(f"a wire is written 'src.port -> dst.port', got {brief_repr(text)}", location=loc)
        src, dsts = (part.strip() for part in text.split("->"))
        for dst in dsts.split(","):
            out.append(WireSpec(src, dst.strip(), loc))
    return out


# ---------------------------------------------------------------------- extends / overrides
def merge_specs(parent: DiagramSpec, child: DiagramSpec, child_data_keys) -> DiagramSpec:
    """``child extends parent``.

    Settings the child gives replace the parent's. A child block of the parent's name and type
    (or with no type) updates the parent's parameters; with another type it replaces the block.
    Child wires are added; a child wire into an input the parent already drives re-drives it.
    ``record`` lists are joined, ``limits`` merged, and ``remove`` drops parent blocks with every
    wire and record entry that names them. The ``sweep`` section is merged key by key: the
    child's ``grid``, ``metrics``, ``window`` or ``chunk`` replaces the parent's, the others are
    inherited.
    """
    out = copy.deepcopy(parent)
    out.name = child.name
    out.files = parent.files + child.files
    out.texts = {**parent.texts, **child.texts}
    for key in ("T", "duration", "seed", "batch", "solver", "description"):
        if key in child_data_keys:
            setattr(out, key, getattr(child, key))
    if child.sweep is not None:  # key by key: a child that gives a grid keeps its parent's metrics
        out.sweep = {**(out.sweep or {}), **child.sweep}
        given = set(child.sweep)
        out.sweep_locations = {k: v for k, v in out.sweep_locations.items()
                               if k.split(".")[0] not in given}
        out.sweep_locations.update(child.sweep_locations)
    out.locations.update(child.locations)
    out.params.update(child.params)
    out.plugins += [p for p in child.plugins if p[0] not in {q[0] for q in out.plugins}]
    out.remove = []
    for bname, where in child.remove:
        if bname not in out.blocks:
            raise DiagramError(f"cannot remove '{bname}': the parent has no such block", location=where)
        del out.blocks[bname]
        out.wires = [w for w in out.wires if bname not in (w.src.split(".")[0], w.dst.split(".")[0])]
        out.record = [r for r in out.record if r[0].split(".")[0] != bname]
        out.limits = {k: v for k, v in out.limits.items() if k.split(".")[0] != bname}
    for bname, blk in child.blocks.items():
        base = out.blocks.get(bname)
        if base is None or (blk.type is not None and blk.type != base.type):
            if blk.type is None:
                raise DiagramError("a new block needs a 'type'", block=bname, location=blk.location)
            out.blocks[bname] = copy.deepcopy(blk)
        else:
            base.params.update(blk.params)
            base.param_locations.update(blk.param_locations)
    redriven = {w.dst.replace(" ", "") for w in child.wires}
    out.wires = [w for w in out.wires if w.dst.replace(" ", "") not in redriven] + list(child.wires)
    known = {r[0] for r in out.record}
    out.record += [r for r in child.record if r[0] not in known]
    out.limits.update(child.limits)
    return out


def _real_path(path: Path) -> Path:
    """The file's one name: absolute, no '..', symlinks followed (the path as given where the
    file system cannot say)."""
    try:
        return path.resolve()
    except (OSError, RuntimeError, ValueError):  # a symlink loop, a NUL byte
        return path.absolute()


def load_spec(path: str | Path, *, within: tuple[str, ...] = (), _subsystem_depth: int = 0,
              _subsystem_seen: tuple = ()) -> DiagramSpec:
    """Read a diagram file, following ``extends`` chains, with its subsystems' files included
    (:func:`blocks.io.subsystems.include_subsystems`; ``within``: where this file is included,
    for messages)."""
    spec = _load_spec(path, within=within)
    spec = include_subsystems(spec, _load_subsystem, depth=_subsystem_depth,
                              seen=_subsystem_seen + (str(_real_path(Path(path))),))
    load_plugins(spec.plugins)  # before anything copies the registry (a sweep's metrics)
    return spec


def _load_subsystem(path, within, depth, seen) -> DiagramSpec:
    return load_spec(path, within=within, _subsystem_depth=depth, _subsystem_seen=seen)


def _load_spec(path: str | Path, *, within: tuple[str, ...] = (), _depth: int = 0,
               _seen: tuple = ()) -> DiagramSpec:
    """Read a diagram file, following ``extends`` chains.

    Messages name each file as it was given; ``files`` and the keys of ``texts`` are each
    file's real path (:func:`_real_path`), so the same diagram reached by another path (relative,
    with '..', a symlink) has the same texts and hits the same caches. An ``extends`` path is
    relative to the real file (a symlinked diagram extends its target's neighbours)."""
    path = Path(path)
    data, text = load_located_file(path, within)
    spec, extends = parse_spec(data, str(path), text=text)
    real = _real_path(path)
    spec.files, spec.texts = [str(real)], {str(real): text}
    if extends is None:
        return spec
    try:
        parent_path = (real.parent / extends).resolve()
        is_file = parent_path.is_file()
    except (OSError, RuntimeError, ValueError):  # a name too long for the file system, a NUL byte
        parent_path, is_file = None, False
    if parent_path is not None and (parent_path in _seen or _depth >= _MAX_EXTENDS):
        raise DiagramError(f"'extends' forms a cycle or is nested more than {_MAX_EXTENDS} deep "
                           f"(at {extends})", location=data.loc("extends"))
    if not is_file:
        raise DiagramError(f"extends a file that does not exist: {extends}", location=data.loc("extends"))
    parent = _load_spec(parent_path, within=within, _depth=_depth + 1, _seen=_seen + (real,))
    return merge_specs(parent, spec, set(data))


def parse_text(text: str, file: str = "<string>") -> DiagramSpec:
    """A DiagramSpec from YAML text (``extends`` resolved against the working directory)."""
    data = load_located(text, file)
    spec, extends = parse_spec(data, file, name="diagram" if file.startswith("<") else None, text=text)
    if extends is not None:
        parent = _load_spec(Path(extends))
        spec = merge_specs(parent, spec, set(data))
    spec = include_subsystems(spec, _load_subsystem)
    load_plugins(spec.plugins)
    return spec


def apply_overrides(spec: DiagramSpec, overrides: list[str] | None) -> DiagramSpec:
    """Apply ``key=value`` overrides: ``T``, ``duration``, ``seed``, ``batch``,
    ``solver.<setting>`` (``solver.method=DOP853``) or ``block.param`` (also ``block.every``); values are read as YAML (``1e-3``, ``[1, 2]``)."""
    if not overrides:
        return spec
    spec = copy.deepcopy(spec)
    for text in overrides:
        where = SourceLocation(f"--set {text}")
        key, sep, raw = text.partition("=")
        key = key.strip()
        if not sep or not key:
            raise DiagramError("an override is written key=value, e.g. plant.payload_mass=5",
                               location=where)
        try:
            # the diagram files' own YAML reading, so 1e-3 is a number here too
            value = _plain(load_located(raw, where.file)) if raw.strip() else None
        except (DiagramError, ValueError, RecursionError):
            raise DiagramError(f"cannot read the value {raw!r}", location=where) from None
        if "." not in key and key in spec.params:
            spec.params[key] = (value, where)
        elif "." not in key:
            if key == "seed":
                spec.seed = _parse_seed(value, where)
            elif key in ("T", "duration"):
                setattr(spec, key, float(_number(value, f"'{key}'", where, positive=True)))
            elif key == "batch":
                spec.batch = _number(value, "'batch'", where, positive=True, integer=True)
            if key in ("seed", "T", "duration", "batch"):
                spec.locations[key] = where
            else:
                shared = f", a shared parameter ({', '.join(spec.params)})" if spec.params else ""
                raise DiagramError(f"cannot override '{key}': use T, duration, seed, batch"
                                   f"{shared}, solver.<setting> or block.param", location=where)
        elif is_solver_setting(spec, key):
            set_solver_setting(spec, key, value, where)
        else:
            set_block_param(spec, key, value, where, "override")
        spec.overrides.append(text)
    return spec


def is_solver_setting(spec: DiagramSpec, key: str) -> bool:
    """Whether ``key`` names a solver setting (``solver.method``), not a block named solver."""
    return key.startswith("solver.") and "solver" not in spec.blocks


def set_solver_setting(spec: DiagramSpec, key: str, value, where) -> None:
    """Set ``solver.<setting>`` in the spec, checked (an unknown setting or a bad value is a
    DiagramError located at ``where``)."""
    spec.solver = with_setting(spec.solver, key.split(".", 1)[1], value, location=where)
    spec.locations["solver"] = where


def settable_blocks(spec: DiagramSpec) -> list[str]:
    """The blocks an override or sweep axis can name: all but the subsystems' Inports and
    Outports, which flattening takes out of the diagram."""
    return [n for n, b in spec.blocks.items()
            if not (SEP in n and b.type in (INPORT, OUTPORT))]


def set_block_param(spec: DiagramSpec, key: str, value, where, what: str) -> None:
    """Set ``block.param`` (``ctl/nn.eta``; ``ctl.K_P`` for a subsystem's parameter) in the
    spec; ``what`` names the setter in errors ("override", "sweep axis")."""
    bname, param = key.split(".", 1)
    if bname not in spec.blocks:
        raise DiagramError(f"{what} names an unknown block; blocks are: "
                           f"{', '.join(settable_blocks(spec))}", block=bname, location=where)
    blk = spec.blocks[bname]
    if blk.type == SUBSYSTEM and param == DIAGRAM_PARAM:
        raise DiagramError(f"a subsystem's file is read with the diagram and cannot be changed "
                           f"by an {what}; edit the file", block=bname, param=param, location=where)
    blk.params[param] = value
    blk.param_locations[param] = where


def build_diagram(spec: DiagramSpec, registry: Registry | None = None) -> Diagram:
    """Build and check the Diagram a spec describes. Every problem is a located DiagramError.

    ``registry``: the block types the file may name (default: every shipped type,
    :func:`blocks.catalog.registry`). The Diagram carries the spec's duration, seed, batch,
    texts and overrides."""
    load_plugins(spec.plugins)  # again: a worker process builds specs it did not read
    if registry is None:
        from .. import catalog

        registry = catalog.registry()
    if spec.T is None:
        raise DiagramError("the diagram needs a sample time 'T' (s)",
                           location=SourceLocation(spec.files[-1] if spec.files else None, 1, 1))
    if not spec.blocks:
        raise DiagramError("the diagram has no 'blocks'",
                           location=spec.locations.get("blocks") or SourceLocation(spec.files[-1], 1, 1))
    file_loc = SourceLocation(spec.files[-1] if spec.files else None, 1, 1)
    batch_loc = spec.locations.get("batch") or file_loc
    seed_loc = spec.locations.get("seed") or file_loc
    if spec.duration is not None:
        steps_for(spec.duration, spec.T, what="'duration'",
                  location=spec.locations.get("duration") or file_loc)
    # without a 'batch' of its own, a list of seeds sets the batch (one row per seed)
    batch = spec.batch if "batch" in spec.locations or not isinstance(spec.seed, list) \
        else len(spec.seed)
    check_seed(spec.seed, check_batch(batch, location=batch_loc), location=seed_loc)
    builder = DiagramBuilder(spec.T, name=spec.name, source=spec.files[-1] if spec.files else None,
                             duration=spec.duration, seed=spec.seed, batch=batch, solver=spec.solver,
                             texts=spec.texts, overrides=spec.overrides, spec=spec)
    for bname, bspec in spec.blocks.items():
        if bspec.type is None:
            raise DiagramError("block entry has no 'type'", block=bname, location=bspec.location)
        if bspec.type == SUBSYSTEM:
            builder.declare_subsystem(check_subsystem(spec, bname, spec.T).boundary())
            continue
        if bspec.type not in registry:
            from ..catalog import unknown_type_hint
            raise DiagramError(f"unknown block type '{bspec.type}'{_suggest(bspec.type, registry)}; "
                               f"'blocks list' shows them all{unknown_type_hint()}", block=bname,
                               location=bspec.type_location)
        cls = registry.get(bspec.type)
        specs = cls.param_specs()
        params, param_locations = resolved_params(spec, bname, bspec)
        for pname in bspec.params:
            if pname in specs and specs[pname].kind == "object":
                raise DiagramError("this parameter takes a Python object and can only be given "
                                   "from Python", block=bname, param=pname,
                                   location=bspec.param_locations.get(pname))
        try:
            block = cls(**params)
        except TypeError as exc:  # a block class with its own __init__ signature
            raise DiagramError(str(exc), block=bname, location=bspec.location) from None
        builder.add(bname, block, location=bspec.location, param_locations=param_locations)
    for w in spec.wires:
        builder.connect(w.src, w.dst, location=w.location)
    for sig, loc in spec.record:
        builder.record(sig, location=loc)
    for sig, (bound, loc) in spec.limits.items():
        builder.limit(sig, bound, location=loc)
    return builder.build()


def _suggest(name: str, registry: Registry) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(registry), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""
