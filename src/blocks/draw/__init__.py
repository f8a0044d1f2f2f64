"""Block diagrams drawn: boxes in columns along the signal flow, orthogonal wires port to port.

>>> from blocks.draw import draw                                   # doctest: +SKIP
>>> draw(blocks.load_diagram("diagrams/scheme_b.yaml"), "fig2.svg")   # doctest: +SKIP

The parts have one job each: :mod:`.model` (what is drawn: a tree of boxes and wires),
:mod:`.nesting` (the sheets of subsystems), :mod:`.feedback` (which wires are drawn back),
:mod:`.layout` (columns and order, from grandalf), :mod:`.route` (the wires), :mod:`.compose`
(the primitives), :mod:`.svg` and :mod:`.raster` (SVG; PNG and PDF through matplotlib).
"""
from __future__ import annotations

from pathlib import Path

from ..core.errors import DiagramError
from .model import Sheet, from_diagram

FORMATS = (".svg", ".png", ".pdf")


class Drawing:
    """A diagram laid out: :meth:`svg` is its SVG text, :meth:`save` writes SVG, PNG or PDF;
    Jupyter shows it inline."""

    def __init__(self, scene):
        self.scene = scene

    @property
    def size(self) -> tuple[float, float]:
        """Width and height in pt."""
        return self.scene.width, self.scene.height

    def svg(self) -> str:
        from .svg import to_svg

        return to_svg(self.scene)

    def save(self, path: str | Path) -> Path:
        """Write the drawing; the suffix of ``path`` (.svg, .png or .pdf) says how."""
        path = check_path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix.lower() == ".svg":
            path.write_text(self.svg(), encoding="utf-8")
            return path
        from .raster import save

        return save(self.scene, path)

    def _repr_svg_(self) -> str:
        return self.svg()


def check_path(path: str | Path) -> Path:
    """``path`` as a Path, or a DiagramError if its suffix is not one the drawing writes."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise DiagramError(f"cannot draw to '{path}': the file name must end in "
                           f"{', '.join(FORMATS[:-1])} or {FORMATS[-1]}")
    return path


def drawing(diagram, depth: int | None = 0) -> Drawing:
    """The :class:`Drawing` of a built Diagram (or a :class:`~blocks.draw.model.Sheet`).

    Parameters
    ----------
    diagram : Diagram or Sheet
        What to draw.
    depth : int or None
        Levels of subsystems drawn expanded, their contents inside their boxes: 0 (default)
        draws each subsystem as one closed box, N draws N levels open, None all of them.

    Returns
    -------
    Drawing
    """
    from .compose import compose

    sheet = diagram if isinstance(diagram, Sheet) else from_diagram(diagram, depth)
    return Drawing(compose(sheet))


def draw(diagram, path: str | Path, depth: int | None = 0) -> Path:
    """Draw ``diagram`` into ``path`` (.svg, .png or .pdf), subsystems expanded ``depth``
    levels (see :func:`drawing`); return the path."""
    check_path(path)
    return drawing(diagram, depth).save(path)


__all__ = ["Drawing", "draw", "drawing", "check_path", "FORMATS", "Sheet", "from_diagram"]
