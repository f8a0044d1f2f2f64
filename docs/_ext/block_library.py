"""``.. block-library::``: the block library page, generated from the registry (every type a
diagram file may name, with its parameters, ports and units), so it cannot fall behind the code."""
from __future__ import annotations

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective


def _cell(text) -> str:
    return " ".join(str(text).split()) or " "


def _table(title: str, header: list[str], rows: list[list[str]]) -> list[str]:
    lines = [f".. list-table:: {title}", "   :header-rows: 1", ""]
    for row in [header] + rows:
        lines.append("   * - " + "\n     - ".join(_cell(c) for c in row))
    return lines + [""]


def _literal(text: str) -> str:
    return f"``{text}``" if text else ""


def type_section(cls) -> list[str]:
    """The reST of one block type: summary, docstring, parameters, ports and states."""
    from blocks.describe import feedthrough, type_facts

    facts = type_facts(cls)
    lines = [facts.name, "-" * len(facts.name), ""]
    if facts.plugin:
        lines += [f"*From the plugin* ``{facts.plugin}``.", ""]
    lines += [".. code-block:: text", ""] + ["   " + l for l in facts.doc.splitlines()] + [""]
    lines += _table("Parameters", ["parameter", "type", "default", "unit", "meaning"],
                    [[_literal(n), kind, default, unit, doc]
                     for n, kind, default, unit, doc in facts.params])
    block = facts.block
    if block is None:
        return lines + ["Its ports depend on required parameters.", ""]
    if facts.example:
        given = ", ".join(f"{k}={v!r}" for k, v in facts.example.items())
        lines += [f"Ports with ``{given}``:", ""]
    ports = [[_literal(p.name), "input", p.width or "inherited", p.unit, p.doc]
             for p in block.inputs.values()]
    ports += [[_literal(p.name), f"output ({feedthrough(p)})", p.width or "inherited", p.unit, p.doc]
              for p in block.output_ports.values()]
    if ports:
        lines += _table("Ports", ["port", "side", "width", "unit", "meaning"], ports)
    if block.states:
        lines += _table("States", ["state", "width", "meaning"],
                        [[_literal(s.name), s.width or "inherited", s.doc]
                         for s in block.states.values()])
    return lines


class BlockLibrary(SphinxDirective):
    """Every registered block type: the toolkit's, then each plugin's, alphabetical."""

    def run(self):
        from blocks.catalog import plugin_of, registry

        reg = registry()
        names = sorted(reg, key=lambda n: (plugin_of(reg.get(n).__module__) or "", n))
        lines: list[str] = []
        for name in names:
            lines += type_section(reg.get(name))
        holder = nodes.section()
        self.state.nested_parse(StringList(lines, source="block-library"), self.content_offset,
                                holder, match_titles=True)
        return holder.children


def setup(app):
    app.add_directive("block-library", BlockLibrary)
    return {"parallel_read_safe": True, "version": "1"}
