"""A diagram's ``plugins:`` list: the installed modules whose block types it names."""
from __future__ import annotations

from ..core.errors import DiagramError, SourceLocation
from ..core.params import brief_repr


def parse_plugins(value, where) -> list[tuple[str, SourceLocation | None]]:
    """``plugins: [my_blocks, pkg.blocks]``: (module name, location) pairs, checked when the
    diagram is built (:func:`load_plugins`)."""
    if not isinstance(value, list):
        raise DiagramError(f"'plugins' must be a list of module names, got {brief_repr(value)}",
                           location=where)
    out = []
    for i, name in enumerate(value):
        if not isinstance(name, str):
            raise DiagramError(f"a plugin is a module name, got {brief_repr(name)}",
                               location=value.loc(i))
        out.append((name, value.loc(i)))
    return out


def load_plugins(plugins) -> None:
    """Import each module of a diagram's ``plugins:`` list (installed modules only, see
    :func:`blocks.catalog.load_module`)."""
    from .. import catalog

    for name, where in plugins:
        catalog.load_module(name, "named by the diagram's plugins:", installed_only=True,
                            location=where)
