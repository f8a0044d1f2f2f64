"""JSON Schema for diagram files, generated from the block registry (`blocks schema`)."""
from __future__ import annotations

from typing import Any

from ..core.registry import Registry
from ..core.params import Param
from ..core.solver import METHODS
from .spec import METRIC_NAME_PATTERN, METRIC_PATTERN
from .subsystems import DIAGRAM_PARAM, REF_PATTERN, SUBSYSTEM

_NUMBER = {"type": "number"}
_VECTOR = {"type": "array", "items": _NUMBER}
_MATRIX = {"type": "array", "items": _VECTOR}
_PATH = r"[A-Za-z_]\w*(?:/[A-Za-z_]\w*)*"   # a block, or a block inside subsystems: ctl/nn
_END = rf"{_PATH}\.[A-Za-z_]\w*"
_SIGNAL = {"type": "string", "pattern": rf"^{_PATH}(\.[A-Za-z_][A-Za-z0-9_]*)?$"}
_WIRE = {"type": "string",
         "pattern": rf"^\s*{_END}\s*->\s*{_END}(\s*,\s*{_END})*\s*$"}
#: a parameter's value may be a reference to a shared or subsystem parameter ($K_P)
_REFERENCE = {"type": "string", "pattern": REF_PATTERN,
              "description": "the value of parameter NAME of this file's params: ($NAME)"}


def _or_reference(s: dict[str, Any]) -> dict[str, Any]:
    """``s`` or a reference ($NAME). The keywords that apply to one JSON type only (minimum,
    items) stay where they are; those that would refuse a string (type, enum) move into the
    alternative."""
    s = dict(s)
    if "anyOf" in s:
        s["anyOf"] = s["anyOf"] + [_REFERENCE]
    else:
        own = {k: s.pop(k) for k in ("type", "enum") if k in s}
        s["anyOf"] = [own, _REFERENCE]
    return s


#: ``solver:``, the integration of continuous states (blocks.core.solver)
_SOLVER = {"description": "solver of the continuous states: a method name or its settings",
           "anyOf": [{"enum": list(METHODS)},
                     {"type": "object", "additionalProperties": False,
                      "properties": {"method": {"enum": list(METHODS)},
                                     "rtol": {"type": "number", "exclusiveMinimum": 0},
                                     "atol": {"type": "number", "exclusiveMinimum": 0},
                                     "max_step": {"type": "number", "exclusiveMinimum": 0},
                                     "substeps": {"type": "integer", "minimum": 1}}}]}


def param_schema(p: Param) -> dict[str, Any]:
    """Schema of one parameter value."""
    kind = p.kind
    if kind == "float":
        s: dict[str, Any] = dict(_NUMBER)
    elif kind == "int":
        s = {"type": "integer"}
    elif kind == "bool":
        s = {"type": "boolean"}
    elif kind == "str":
        s = {"type": "string"}
    elif kind == "choice":
        s = {"enum": list(p.choices)}
    elif kind == "int_list":
        s = {"type": "array", "items": {"type": "integer", "minimum": 0}}
    else:  # array
        options = {0: _NUMBER, 1: _VECTOR, 2: _MATRIX}
        dims = p.ndim if p.ndim is not None else (0, 1, 2)
        alts = [options[d] for d in dims if d in options]
        s = alts[0] if len(alts) == 1 else {"anyOf": alts}
        s = dict(s)
    if p.minimum is not None and kind in ("int", "float"):
        s["minimum"] = p.minimum
    if p.maximum is not None and kind in ("int", "float"):
        s["maximum"] = p.maximum
    if p.per_row:  # {per_row: [one value per batch row]} (module doc of blocks.core.params)
        s = {"anyOf": [s, {"type": "object", "properties": {"per_row": {"type": "array", "items": s,
                                                                          "minItems": 1}},
                           "required": ["per_row"], "additionalProperties": False}]
             + ([{"type": "array", "items": s, "minItems": 1}] if kind in ("float", "int") else [])}
    if p.optional:
        s = {"anyOf": [s, {"type": "null"}]}
    s = _or_reference(s)
    desc = p.doc + (f" [{p.unit}]" if p.unit else "")
    if desc:
        s["description"] = desc
    if not p.required and p.default is not None:
        d = p.default
        s["default"] = d.tolist() if hasattr(d, "tolist") else (list(d) if isinstance(d, tuple) else d)
    return s


def block_schema(type_name: str, cls) -> dict[str, Any]:
    params = {name: param_schema(p) for name, p in cls.param_specs().items() if p.kind != "object"}
    required = [name for name, p in cls.param_specs().items() if p.required and p.kind != "object"]
    # open_params: the block takes parameters named by its content (an FMU's parameters)
    params_schema: dict[str, Any] = {"type": "object", "properties": params,
                                     "additionalProperties": bool(getattr(cls, "open_params", False))}
    if required:
        params_schema["required"] = required
    doc = (cls.__doc__ or "").strip().splitlines()
    return {
        "type": "object",
        "description": cls.summary or (doc[0] if doc else type_name),
        "properties": {"type": {"const": type_name}, "params": params_schema,
                       "every": {"type": "integer", "minimum": 1}, "doc": {"type": "string"}},
        "required": ["type"] + (["params"] if required else []),
        "additionalProperties": False,
    }


_PARTIAL = "partial_block_entry"


def subsystem_schema() -> dict[str, Any]:
    """A ``type: Subsystem`` entry: its file and the values of the parameters that file
    declares (which the schema of the including file cannot know)."""
    return {
        "type": "object",
        "description": "a diagram file used as a block (blocks.io.subsystems); its Inports and "
                       "Outports are its ports",
        "properties": {"type": {"const": SUBSYSTEM},
                       "params": {"type": "object",
                                  "properties": {DIAGRAM_PARAM: {
                                      "type": "string", "description": "its diagram file, "
                                      "relative to this file"}},
                                  "required": [DIAGRAM_PARAM]},
                       "doc": {"type": "string"}},
        "required": ["type", "params"],
        "additionalProperties": False,
    }


def partial_block_schema() -> dict[str, Any]:
    """A block entry without ``type`` (only in a file that ``extends`` another): it updates the
    parameters of the parent's block of that name, whose type the schema cannot know."""
    return {
        "type": "object",
        "description": "update of a parent block's parameters (files with 'extends' only)",
        "properties": {"params": {"type": "object"}, "every": {"type": "integer", "minimum": 1},
                       "doc": {"type": "string"}},
        "not": {"required": ["type"]},
        "additionalProperties": False,
    }


def diagram_schema(registry: Registry) -> dict[str, Any]:
    """The whole schema (draft 2020-12). Block entries are discriminated by ``type``; entries
    without one are allowed only in files that ``extends`` a parent."""
    types = list(registry)
    defs = {t: block_schema(t, registry.get(t)) for t in types}
    defs[_PARTIAL] = partial_block_schema()
    defs[SUBSYSTEM] = subsystem_schema()
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://blocks.invalid/diagram.schema.json",
        "title": "blocks diagram",
        "type": "object",
        "properties": {
            "name": {"type": "string"},
            "description": {"type": "string"},
            "extends": {"type": "string", "description": "parent diagram file, relative path"},
            "T": {"type": "number", "exclusiveMinimum": 0, "description": "base sample time [s]"},
            "duration": {"type": "number", "exclusiveMinimum": 0, "description": "run length [s]"},
            "seed": {"anyOf": [{"type": "integer", "minimum": 0},
                               {"type": "array", "items": {"type": "integer", "minimum": 0},
                                "minItems": 1}]},
            "batch": {"type": "integer", "minimum": 1},
            "solver": _SOLVER,
            "blocks": {"type": "object",
                       "propertyNames": {"pattern": r"^[A-Za-z_][A-Za-z0-9_]*$"},
                       "additionalProperties": {"oneOf": [{"$ref": f"#/$defs/{t}"}
                                                          for t in list(types) + [_PARTIAL, SUBSYSTEM]]}},
            "wires": {"type": "array", "items": _WIRE},
            "record": {"type": "array", "items": _SIGNAL},
            "limits": {"type": "object", "additionalProperties": {"type": "number", "exclusiveMinimum": 0}},
            "remove": {"type": "array", "items": {"type": "string"}},
            "params": {"type": "object", "description": "shared parameters (at the top level) or "
                       "the subsystem's parameters (in a subsystem file): NAME -> default value, "
                       "referenced by block parameters as $NAME",
                       "propertyNames": {"pattern": r"^[A-Za-z_][A-Za-z0-9_]*$"},
                       "additionalProperties": {"not": _REFERENCE}},
            "plugins": {"type": "array", "description": "installed modules whose import registers "
                        "block types (module names, never paths)",
                        "items": {"type": "string",
                                  "pattern": r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$"}},
            "sweep": {"type": "object", "description": "axes and metrics for `blocks sweep`",
                      "properties": {
                          "grid": {"type": "object", "description": "axes: NAME (block.param, seed, T) -> "
                                                                    "values or logspace/linspace/a:b"},
                          "chunk": {"type": "integer", "minimum": 1, "description": "configurations per batch"},
                          "window": {"type": "array", "items": _NUMBER, "minItems": 2, "maxItems": 2,
                                     "description": "[start, stop) of the metrics' sums [s] (default: "
                                                    "the second half of the run)"},
                          "metrics": {"type": "object",
                                      "description": "NAME -> 'a.port - b.port' (Σ‖a − b‖² over the "
                                                     "window) or 'a.port' (Σ‖a‖²)",
                                      "propertyNames": {"pattern": METRIC_NAME_PATTERN},
                                      "additionalProperties": {"type": "string", "pattern": METRIC_PATTERN}}},
                      "additionalProperties": False},
        },
        "additionalProperties": False,
        "dependentRequired": {"remove": ["extends"]},
        # without a parent every block entry needs its type
        "if": {"not": {"required": ["extends"]}},
        "then": {"properties": {"blocks": {"additionalProperties": {"required": ["type"]}}}},
        "$defs": defs,
    }
