"""Subsystem files and shared parameters in diagram files.

A block entry ``ctl: {type: Subsystem, params: {diagram: controller.yaml, K_P: 50}}`` includes
another diagram file (its path relative to the file that names it). When a diagram file is
read, every subsystem's blocks join the including diagram's under the names ``ctl/<name>``
(nested files give ``ctl/inner/<name>``), its wires with them; the subsystem's ``Inport`` and
``Outport`` blocks are its ports ``ctl.u``/``ctl.y``, taken out when the diagram is built
(:mod:`blocks.core.flatten`). The entry ``ctl`` stays, holding the file and the values given
to the subsystem's parameters, so ``--set ctl.K_P=50`` and a sweep axis ``ctl.K_P`` set them.

Parameters (Simulink's mask): a diagram file may declare ``params: {K_P: 100.0}``, names with
default values, and any block parameter of that file may be the reference ``$K_P`` (the whole
value: ``K_P: $K_P``; write ``$$`` for a text that starts with ``$``). In a subsystem file they
are the subsystem's parameters, set by the including entry (``K_P: 50``, or ``K_P: $K_P`` to
pass on one of the including file's own); at the top level they are the diagram's shared
parameters, set with ``--set K_P=50``. A reference sees only its own file's parameters.

Of a subsystem file, the blocks, wires, ``params``, ``plugins`` and ``T`` count (``T``, if
given, must be the including diagram's); its ``record``, ``limits``, ``sweep`` and run
settings are those of its own runs.
"""
from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ..core.errors import DiagramError, SourceLocation
from ..core.flatten import INPORT, OUTPORT, SEP, Subsystem
from ..core.params import brief_repr

SUBSYSTEM = "Subsystem"     # the type name of a subsystem entry (no Block class has it)
DIAGRAM_PARAM = "diagram"   # its parameter: the file
MAX_DEPTH = 16
_REF = re.compile(r"^\$([A-Za-z_][A-Za-z0-9_]*)$")
#: a parameter reference, as the JSON Schema checks it
REF_PATTERN = _REF.pattern
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass
class SubsystemSpec:
    """A subsystem as read: its path, its file (real path, and as the including file names
    it), its ports, its parameters with their defaults (name -> (value, location)), its ``T``
    and where it was included."""

    path: str
    file: str
    shown: str
    inports: tuple[str, ...]
    outports: tuple[str, ...]
    params: dict[str, tuple[Any, SourceLocation | None]] = field(default_factory=dict)
    T: float | None = None
    T_location: SourceLocation | None = None
    location: SourceLocation | None = None

    def boundary(self) -> Subsystem:
        return Subsystem(self.path, self.inports, self.outports, self.shown, self.location)


def parse_params(data, where) -> dict[str, tuple[Any, SourceLocation | None]]:
    """A ``params:`` section: name -> (default value, location). Defaults are values: a
    reference there would have nothing to refer to."""
    from .spec import _expect, _plain

    section = _expect(data, dict, "'params'", where)
    out = {}
    for name, value in section.items():
        if not isinstance(name, str) or not _IDENT.match(name):
            raise DiagramError(f"a parameter's name is an identifier (K_P, eta, ...), got "
                               f"{brief_repr(name)}", location=section.key_loc(name))
        if is_reference(value):
            raise DiagramError(f"the default of parameter '{name}' must be a value, not the "
                               f"reference {value}", param=name, location=section.loc(name))
        try:
            out[name] = (_plain(value), section.loc(name))
        except (ValueError, RecursionError) as exc:
            raise DiagramError(f"value too large: {exc}", param=name,
                               location=section.loc(name)) from None
    return out


def is_reference(value) -> bool:
    return isinstance(value, str) and _REF.match(value) is not None


def scope_of(block: str) -> str:
    """The subsystem whose parameters a block's references see ('' for the top level)."""
    return block.rpartition(SEP)[0]


def include_subsystems(spec, load: Callable, *, depth: int = 0, seen: tuple = ()):
    """``spec`` with every Subsystem entry's file read (``load(path, within, depth, seen)``
    gives its spec, itself with its subsystems included) and its blocks, wires, plugins and
    texts added (see the module doc)."""
    if not any(b.type == SUBSYSTEM for b in spec.blocks.values()):
        return spec
    from .spec import WireSpec, _real_path

    blocks = {}
    for bname, bspec in spec.blocks.items():
        blocks[bname] = bspec
        if bspec.type != SUBSYSTEM:
            continue
        where = bspec.param_locations.get(DIAGRAM_PARAM, bspec.location)
        given = bspec.params.get(DIAGRAM_PARAM)
        if not isinstance(given, str) or not given.strip():
            raise DiagramError("a Subsystem needs the parameter 'diagram': its diagram file, "
                               "relative to this file", block=bname, param=DIAGRAM_PARAM,
                               location=where)
        including = where.file if where is not None and where.file else None
        base = _real_path(Path(including)).parent if including and Path(including).is_file() \
            else Path.cwd()
        try:
            path = _real_path(base / given)
            is_file = path.is_file()
        except (OSError, RuntimeError, ValueError):
            path, is_file = None, False
        if path is not None and (str(path) in seen or depth >= MAX_DEPTH):
            raise DiagramError(f"subsystems include themselves or are nested more than "
                               f"{MAX_DEPTH} deep (at {given})", block=bname,
                               param=DIAGRAM_PARAM, location=where)
        if not is_file:
            raise DiagramError(f"no such subsystem file: {given}", block=bname,
                               param=DIAGRAM_PARAM, location=where)
        plain_where = SourceLocation(where.file, where.line, where.column) if where else None
        within = (f"subsystem '{bname}' at {plain_where}",) + (where.within if where else ())
        inner = load(path, within, depth + 1, seen + (str(path),))
        inports = tuple(n for n, b in inner.blocks.items() if SEP not in n and b.type == INPORT)
        outports = tuple(n for n, b in inner.blocks.items() if SEP not in n and b.type == OUTPORT)
        spec.subsystems[bname] = SubsystemSpec(
            bname, str(path), given, inports, outports, dict(inner.params), inner.T,
            inner.locations.get("T"), bspec.location)
        for path_in, sub in inner.subsystems.items():
            moved = copy.copy(sub)
            moved.path = f"{bname}{SEP}{path_in}"
            spec.subsystems[moved.path] = moved
        for iname, ispec in inner.blocks.items():
            moved = copy.copy(ispec)
            moved.name = f"{bname}{SEP}{iname}"
            blocks[moved.name] = moved
        spec.wires = spec.wires + [WireSpec(_prefixed(bname, w.src), _prefixed(bname, w.dst),
                                            w.location) for w in inner.wires]
        spec.plugins = spec.plugins + [p for p in inner.plugins
                                       if p[0] not in {q[0] for q in spec.plugins}]
        spec.texts = {**spec.texts, **inner.texts}
        spec.files = spec.files + [f for f in inner.files if f not in spec.files]
    spec.blocks = blocks
    return spec


def _prefixed(path: str, signal: str) -> str:
    return f"{path}{SEP}{signal.strip()}"


def resolved_params(spec, bname: str, bspec) -> tuple[dict, dict]:
    """(parameter values, their locations) of block ``bname`` with every reference replaced
    by the value it names, located where that value was given."""
    values, locations = {}, dict(bspec.param_locations)
    for pname, value in bspec.params.items():
        where = bspec.param_locations.get(pname, bspec.location)
        if isinstance(value, str) and value.startswith("$$"):
            values[pname] = value[1:]
        elif is_reference(value):
            values[pname], locations[pname] = _lookup(spec, scope_of(bname), value[1:], where,
                                                      bname, pname)
        else:
            values[pname] = value
    return values, locations


def _lookup(spec, scope: str, name: str, where, bname: str, pname: str):
    """The value of parameter ``name`` of ``scope`` ('' for the top level) and where it was
    given, following references up through the including files."""
    while True:
        if scope == "":
            table, owner = spec.params, "the diagram"
        else:
            sub = spec.subsystems[scope]
            table, owner = sub.params, f"subsystem '{scope}' ({sub.shown})"
        if name not in table:
            known = ", ".join(table) or "none"
            raise DiagramError(f"${name} names no parameter of {owner}; its params: {known} "
                               f"(declare it under 'params:' of its file)", block=bname,
                               param=pname, location=where)
        value, where = table[name]
        if scope != "" and name in spec.blocks[scope].params:  # given where it is included
            value = spec.blocks[scope].params[name]
            where = spec.blocks[scope].param_locations.get(name, spec.blocks[scope].location)
        if isinstance(value, str) and value.startswith("$$"):
            return value[1:], where
        if not is_reference(value):
            return value, where
        if scope == "":
            raise DiagramError(f"a shared parameter's value must be a value, not the "
                               f"reference {value}", param=name, location=where)
        name, scope = value[1:], scope_of(scope)


def check_subsystem(spec, bname: str, T: float) -> SubsystemSpec:
    """The subsystem entry ``bname``, checked against its file: its parameters are declared
    there, and its file's T (if any) is the including diagram's."""
    sub = spec.subsystems[bname]
    bspec = spec.blocks[bname]
    for pname in bspec.params:
        if pname != DIAGRAM_PARAM and pname not in sub.params:
            known = ", ".join([DIAGRAM_PARAM] + list(sub.params))
            raise DiagramError(f"unknown parameter of this subsystem ({sub.shown}); known: "
                               f"{known} (a subsystem's parameters are its file's 'params:')",
                               block=bname, param=pname,
                               location=bspec.param_locations.get(pname, bspec.location))
    if sub.T is not None and sub.T != T:
        raise DiagramError(f"the subsystem's file gives T = {sub.T:g} s but the diagram runs at "
                           f"T = {T:g} s (leave T out of a subsystem file to take the "
                           f"including diagram's)", block=bname,
                           location=sub.T_location or bspec.location)
    return sub

