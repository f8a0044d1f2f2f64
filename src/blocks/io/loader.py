"""Load diagram files into checked Diagrams (the one entry point the CLI and users need)."""
from __future__ import annotations

from pathlib import Path

from ..core.diagram import Diagram
from .spec import apply_overrides, build_diagram, load_spec, parse_text


def load_diagram(path: str | Path, overrides: list[str] | None = None) -> Diagram:
    """Read ``path`` (YAML, following ``extends``), apply ``key=value`` overrides, build and check.

    The Diagram carries the file's ``duration``, ``seed``, ``batch``, ``texts`` and
    ``overrides``, which :class:`blocks.Simulator` and :func:`blocks.simulate` default to.
    Raises :class:`blocks.DiagramError` naming block, port and file:line:column.
    """
    return build_diagram(apply_overrides(load_spec(path), overrides))


def diagram_from_text(text: str, overrides: list[str] | None = None, file: str = "<string>") -> Diagram:
    """Same as :func:`load_diagram` for YAML given as a string."""
    return build_diagram(apply_overrides(parse_text(text, file), overrides))
