"""Text descriptions of block types for `blocks list`."""
from __future__ import annotations

import inspect
from dataclasses import dataclass

from .catalog import plugin_of
from .core.registry import Registry
from .core.builder import DiagramBuilder
from .core.errors import DiagramError


def summary_lines(registry: Registry) -> list[str]:
    """One line per block type, sorted: its name, its summary and, for a plugin's type, which
    plugin it comes from (``(plugin jung_hsia)``)."""
    lines = []
    for name in registry:
        cls = registry.get(name)
        doc = cls.summary or (inspect.getdoc(cls) or "").splitlines()[0]
        plugin = plugin_of(cls.__module__)
        lines.append(f"{name:22s} {doc}" + (f" (plugin {plugin})" if plugin else ""))
    return lines


@dataclass
class TypeFacts:
    """What the documentation says of a block type: its plugin (None: the toolkit's or the
    user's own), docstring, parameters (name, type, default, unit, doc) and, where its
    ``example_params`` (or no parameters) build it, the block its ports and states are read from."""

    name: str
    plugin: str | None
    doc: str
    params: list[tuple[str, str, str, str, str]]
    example: dict
    block: object | None


def type_facts(cls) -> TypeFacts:
    """The facts of ``cls`` for `blocks list TYPE` and the documentation's block library."""
    params = []
    for name, p in cls.param_specs().items():
        if p.kind == "object":
            default = "(Python only)"
        else:
            default = "required" if p.required else f"default {_fmt(p.default)}"
        params.append((name, p.describe_type(), default, p.unit, p.doc))
    example = dict(getattr(cls, "example_params", {}))
    try:
        block = cls(**example)
        DiagramBuilder(1.0).add("x", block)
    except DiagramError:
        block = None
    return TypeFacts(cls.type_label(), plugin_of(cls.__module__), inspect.getdoc(cls) or "",
                     params, example, block)


def feedthrough(port) -> str:
    """An output port's direct feedthrough in words."""
    return "reads " + ", ".join(port.depends_on) if port.depends_on else "no feedthrough"


def describe_type(cls) -> str:
    """Docstring, parameters (type, default, unit, doc) and, if the defaults allow, the ports."""
    facts = type_facts(cls)
    out = [facts.name + (f" (plugin {facts.plugin})" if facts.plugin else ""), "", facts.doc, "",
           "parameters:"]
    for name, kind, default, unit, doc in facts.params:
        out.append(f"  {name:16s} {kind}, {default}{f' [{unit}]' if unit else ''}: {doc}")
    block = facts.block
    if block is None:
        out.append("\nports depend on required parameters")
        return "\n".join(out)
    example = facts.example
    label = " (with " + ", ".join(f"{k}={v}" for k, v in example.items()) + ")" if example else ""
    out.append(f"\ninputs{label}:")
    for p in block.inputs.values():
        out.append(f"  {p.name:16s} width {p.width or 'inherited'}{' [' + p.unit + ']' if p.unit else ''}: {p.doc}")
    out.append("outputs:")
    for p in block.output_ports.values():
        out.append(f"  {p.name:16s} width {p.width or 'inherited'}, {feedthrough(p)}"
                   f"{' [' + p.unit + ']' if p.unit else ''}: {p.doc}")
    if block.states:
        out.append("states:")
        for s in block.states.values():
            out.append(f"  {s.name:16s} width {s.width or 'inherited'}: {s.doc}")
    return "\n".join(out)


def _fmt(value) -> str:
    if hasattr(value, "tolist"):
        return str(value.tolist())
    return repr(value)
