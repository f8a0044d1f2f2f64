"""Diagram files: safe YAML with line numbers, ``extends``, overrides and the JSON Schema."""
from .loader import diagram_from_text, load_diagram
from .spec import DiagramSpec, apply_overrides, build_diagram, load_spec

__all__ = ["load_diagram", "diagram_from_text", "DiagramSpec", "apply_overrides", "build_diagram",
           "load_spec"]
