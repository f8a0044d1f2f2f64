"""The drawing as primitives in drawing units (1 unit = 1 pt, y down), for the SVG writer and
the matplotlib renderer alike: what one shows, the other shows."""
from __future__ import annotations

from dataclasses import dataclass, field

INK = "#1f2328"
WIRE = "#2c3e50"
FEEDBACK = "#8e3b2f"
MUTED = "#57606a"
STATE_FILL = "#e8f0fb"
BOX_FILL = "#ffffff"
INNER_FILL = "#f6f8fa"


@dataclass(frozen=True)
class Rect:
    x: float
    y: float
    w: float
    h: float
    fill: str = BOX_FILL
    stroke: str = INK
    width: float = 1.0
    dash: bool = False


@dataclass(frozen=True)
class Text:
    """``anchor``: start, middle or end; ``y`` is the baseline."""

    x: float
    y: float
    text: str
    size: float
    anchor: str = "start"
    bold: bool = False
    italic: bool = False
    color: str = INK


@dataclass(frozen=True)
class Line:
    """An open polyline."""

    points: tuple[tuple[float, float], ...]
    color: str = WIRE
    width: float = 1.0


@dataclass(frozen=True)
class Arrow:
    """A filled arrowhead pointing right, its tip at (x, y)."""

    x: float
    y: float
    color: str = WIRE
    size: float = 6.0


@dataclass(frozen=True)
class Dot:
    """A junction where a wire branches."""

    x: float
    y: float
    color: str = WIRE
    radius: float = 2.2


@dataclass
class Group:
    """Items that belong together (a block, a port, a wire), with what identifies them in the
    SVG: ``id``, ``cls`` (its class), ``data`` (data-* attributes) and a hover ``title``."""

    id: str = ""
    cls: str = ""
    title: str = ""
    data: dict[str, str] = field(default_factory=dict)
    items: list = field(default_factory=list)
    offset: tuple[float, float] = (0.0, 0.0)  # a nested sheet's items are in its own units

    def add(self, *items) -> "Group":
        self.items.extend(items)
        return self


@dataclass
class Scene:
    """``ports``: where a subsystem's sheet meets its border, ('in'|'out', port) -> (x, y):
    the left edge of an Inport's marker, the right edge of an Outport's, level with its pin."""

    width: float
    height: float
    root: Group
    ports: dict[tuple[str, str], tuple[float, float]] = field(default_factory=dict)

    def walk(self):
        """``(primitive, dx, dy)`` for every primitive, depth first, in drawing order, with the
        offset of the groups it is in."""
        stack = [(iter(self.root.items), self.root.offset)]
        while stack:
            items, (dx, dy) = stack[-1]
            item = next(items, None)
            if item is None:
                stack.pop()
            elif isinstance(item, Group):
                stack.append((iter(item.items), (dx + item.offset[0], dy + item.offset[1])))
            else:
                yield item, dx, dy

    def groups(self):
        """Every group, depth first."""
        stack = [self.root]
        while stack:
            group = stack.pop()
            yield group
            stack.extend(reversed([g for g in group.items if isinstance(g, Group)]))
