"""What a drawing shows of a diagram: a tree of boxes, ports and wires, free of the scheduler.

A :class:`Sheet` is one level of a diagram: its :class:`Box` es (a block or a subsystem each)
and :class:`Link` s (a wire each). A subsystem is a box whose ports are its Inports and
Outports; expanded, it holds the sheet of its contents (:attr:`Box.inner`), drawn nested
inside it, with its Inports and Outports as the inner sheet's first and last columns (the
markers the wires cross the boundary through). :func:`from_diagram` expands subsystems down to
``depth`` levels from the diagram's written wires (``Diagram.written_wires``: the flat wires
the simulator runs have lost the boundaries).
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Pin:
    """A port: its name and width (number of signal elements)."""

    name: str
    width: int


@dataclass(frozen=True)
class Box:
    """One block or subsystem. ``state``: how many state values it keeps (0: none; a
    subsystem: those of every block inside); ``every``: it runs at every n-th base sample,
    ``period`` s apart; ``direct``: the outputs that read an input at the same tick (direct
    feedthrough), which a feedback wire may not leave; ``inner``: a subsystem's contents, when
    drawn expanded; ``source``: the file a subsystem came from."""

    name: str
    type: str
    inputs: tuple[Pin, ...]
    outputs: tuple[Pin, ...]
    state: int = 0
    every: int = 1
    period: float | None = None
    direct: frozenset[str] = frozenset()
    inner: "Sheet | None" = None
    source: str = ""


@dataclass(frozen=True)
class Link:
    """A wire from output ``src.src_port`` to input ``dst.dst_port``."""

    src: str
    src_port: str
    dst: str
    dst_port: str
    width: int

    @property
    def source(self) -> str:
        return f"{self.src}.{self.src_port}"

    @property
    def target(self) -> str:
        return f"{self.dst}.{self.dst_port}"


@dataclass(frozen=True)
class Sheet:
    """One level of a diagram: ``boxes`` by name (in declaration order) and ``links``;
    ``inports`` and ``outports``: the boxes that are a subsystem's ports (drawn in its first
    and last columns)."""

    name: str
    boxes: dict[str, Box]
    links: tuple[Link, ...]
    title: str = ""
    notes: tuple[str, ...] = field(default=())
    inports: tuple[str, ...] = ()
    outports: tuple[str, ...] = ()


def from_diagram(diagram, depth: int | None = 0) -> Sheet:
    """The drawable tree of a built :class:`~blocks.core.diagram.Diagram`.

    Parameters
    ----------
    diagram : Diagram
        The built diagram.
    depth : int or None
        How many levels of subsystems to draw expanded: 0 (the default, as Simulink opens a
        model) draws each top-level subsystem as one closed box with its Inports and Outports
        as ports; 1 draws their contents inside them, their own subsystems closed; None
        expands every level. A diagram without subsystems is drawn the same at every depth.

    Returns
    -------
    Sheet
        The top level, with the expanded subsystems' sheets inside their boxes.
    """
    if depth is not None and (isinstance(depth, bool) or not isinstance(depth, int) or depth < 0):
        raise ValueError(f"depth must be a non-negative integer or None, got {depth!r}")
    spec = getattr(diagram, "spec", None)
    description = getattr(spec, "description", "") if spec is not None else ""
    title = diagram.name + (f": {description}" if description else "")
    notes = (f"T = {diagram.T:g} s",)
    if not diagram.subsystems:
        return Sheet(diagram.name, leaf_boxes(diagram, list(diagram.blocks), ""),
                     tuple(_flat_link(diagram, w) for w in diagram.wires), title, notes)
    from .nesting import sheet_of

    return sheet_of(diagram, "", depth, diagram.name, title, notes)


def _flat_link(diagram, w) -> Link:
    return Link(w.src_block, w.src_port, w.dst_block, w.dst_port,
                diagram.widths[f"{w.src_block}.{w.src_port}"])


def leaf_boxes(diagram, names, prefix: str) -> dict[str, Box]:
    """The boxes of blocks ``names`` (their flat names), named without ``prefix`` (the path of
    the sheet they are drawn on, with its ``/``)."""
    boxes = {}
    widths = diagram.widths
    for name in names:
        blk = diagram.blocks[name]
        local = name[len(prefix):]
        boxes[local] = Box(
            name=local, type=blk.type_label(),
            inputs=tuple(Pin(p, widths[f"{name}.{p}"]) for p in blk.inputs),
            outputs=tuple(Pin(p, widths[f"{name}.{p}"]) for p in blk.output_ports),
            state=sum(widths[f"{name}.{s}"] for s in blk.states),
            every=blk.every, period=blk.sample_time,
            direct=frozenset(p for p, port in blk.output_ports.items() if port.depends_on))
    return boxes
