"""Text descriptions of block types for `blocks list`."""
from __future__ import annotations

import inspect

from .catalog import plugin_of
from .core.block import Registry
from .core.diagram import DiagramBuilder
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


def describe_type(cls) -> str:
    """Docstring, parameters (type, default, unit, doc) and, if the defaults allow, the ports."""
    plugin = plugin_of(cls.__module__)
    out = [cls.type_label() + (f" (plugin {plugin})" if plugin else ""), "", inspect.getdoc(cls) or "", "",
           "parameters:"]
    for name, p in cls.param_specs().items():
        if p.kind == "object":
            default = "(Python only)"
        else:
            default = "required" if p.required else f"default {_fmt(p.default)}"
        unit = f" [{p.unit}]" if p.unit else ""
        out.append(f"  {name:16s} {p.describe_type()}, {default}{unit}: {p.doc}")
    example = getattr(cls, "example_params", {})
    try:
        block = cls(**example)
        DiagramBuilder(1.0).add("x", block)
    except DiagramError:
        out.append("\nports depend on required parameters")
        return "\n".join(out)
    label = " (with " + ", ".join(f"{k}={v}" for k, v in example.items()) + ")" if example else ""
    out.append(f"\ninputs{label}:")
    for p in block.inputs.values():
        out.append(f"  {p.name:16s} width {p.width or 'inherited'}{' [' + p.unit + ']' if p.unit else ''}: {p.doc}")
    out.append("outputs:")
    for p in block.output_ports.values():
        feed = ", reads " + ", ".join(p.depends_on) if p.depends_on else ", no feedthrough"
        out.append(f"  {p.name:16s} width {p.width or 'inherited'}{feed}"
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
