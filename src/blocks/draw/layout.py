"""Where the boxes go: layers left to right along the signal flow, from grandalf.

grandalf's Sugiyama layout (ranks by longest path, crossing reduction by medians, Brandes–Köpf
coordinates) runs on the sheet with its feedback wires (:mod:`.feedback`) left out, laid on its
side: grandalf's layers are our columns, its x our y. A wire that spans several columns gets
a dummy vertex in each column between, a slot the router (:mod:`.route`) draws it through.
Each connected part of the sheet is laid out alone and the parts are stacked top to bottom.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .feedback import feedback_links
from .model import Box, Sheet
from .text import text_width

PORT_PITCH = 16.0     # between the ports on one side of a box
PORT_FONT = 8.5
NAME_FONT = 10.5
TYPE_FONT = 9.0
BADGE_FONT = 8.0
LINE = 1.3            # line height, in font sizes
PAD = 6.0             # inside a box, from its border to a port label
GAP = 10.0            # between port labels and the text in the middle
BOX_GAP = 18.0        # between boxes (and wire slots) in a column
SLOT = 14.0           # height of the slot a long wire passes a column through
MIN_W, MIN_H = 56.0, 34.0
INNER_PAD = 8.0       # around a nested sheet inside its box


@dataclass
class Placed:
    """A box placed: ``rank`` (its column), top-left ``y`` and size; ``x`` is set once the
    router knows how wide the channels between columns are. ``lines``: the text in its middle,
    as (text, size, bold, italic). ``inner``: the laid-out nested sheet, if any."""

    box: Box
    rank: int
    w: float
    h: float
    lines: list[tuple[str, float, bool, bool]]
    label_w: tuple[float, float]
    y: float = 0.0
    x: float = 0.0
    inner: object = None
    port_dy: dict[tuple[str, str], float] = field(default_factory=dict)  # expanded: from top

    def in_y(self, port: str) -> float:
        if ("in", port) in self.port_dy:
            return self.y + self.port_dy[("in", port)]
        return self._port_y([p.name for p in self.box.inputs], port)

    def out_y(self, port: str) -> float:
        if ("out", port) in self.port_dy:
            return self.y + self.port_dy[("out", port)]
        return self._port_y([p.name for p in self.box.outputs], port)

    def _port_y(self, names: list[str], port: str) -> float:
        i = names.index(port)
        return self.y + self.h / 2 + (i - (len(names) - 1) / 2) * PORT_PITCH


@dataclass
class Placement:
    """The boxes of one sheet placed in columns; ``slots``: for each forward wire (index into
    the sheet's links) the y of its slot in every column it passes (rank -> y)."""

    sheet: Sheet
    boxes: dict[str, Placed]
    ranks: int
    feedback: frozenset[int]
    slots: dict[int, dict[int, float]] = field(default_factory=dict)

    @property
    def bottom(self) -> float:
        ys = [p.y + p.h for p in self.boxes.values()]
        ys += [y + SLOT / 2 for slots in self.slots.values() for y in slots.values()]
        return max(ys)


def badges(box: Box) -> list[str]:
    """The marks under a box's type: a subsystem's file, its state size and, for multirate
    blocks, its rate."""
    out = [box.source] if box.source else []
    if box.state:
        out.append(f"state [{box.state}]")
    if box.every > 1:
        period = f", {box.period:g} s" if box.period is not None else ""
        out.append(f"every {box.every}{period}")
    return out


def size_box(box: Box, inner_size: tuple[float, float] | None = None,
             inner_ports: dict[tuple[str, str], float] | None = None) -> Placed:
    """A box's size from its texts, ports and nested sheet (``inner_size``: w, h, in pt).

    ``inner_ports``: the y (pt, from the nested sheet's top) of the nested sheet's Inport
    ('in', name) and Outport ('out', name) markers; the box's ports are put level with them,
    so a wire crosses the border straight. Its other ports (wires past its ports) go in a row
    below the nested sheet."""
    lines = [(box.name, NAME_FONT, True, False), (box.type, TYPE_FONT, False, False)]
    lines += [(b, BADGE_FONT, False, True) for b in badges(box)]
    middle_w = max(text_width(t, s, b, i) for t, s, b, i in lines)
    middle_h = sum(s * LINE for _, s, _, _ in lines)
    left = max([text_width(p.name, PORT_FONT) for p in box.inputs] + [0.0])
    right = max([text_width(p.name, PORT_FONT) for p in box.outputs] + [0.0])
    port_dy = {}
    if inner_size is not None:
        middle_w = max(middle_w, inner_size[0] + 2 * INNER_PAD)
        top = middle_h + 2 * INNER_PAD  # where _block puts the nested sheet
        middle_h += inner_size[1] + 2 * INNER_PAD
        port_dy = {key: top + y for key, y in (inner_ports or {}).items()}
        for side, pins in (("in", box.inputs), ("out", box.outputs)):
            loose = [p.name for p in pins if (side, p.name) not in port_dy]
            for i, name in enumerate(loose):
                port_dy[(side, name)] = middle_h + (i + 1) * PORT_PITCH
        rows = max(sum((s, p.name) not in (inner_ports or {}) for p in pins)
                   for s, pins in (("in", box.inputs), ("out", box.outputs)))
        middle_h += rows * PORT_PITCH
    w = PAD + left + (GAP if left else 0) + middle_w + (GAP if right else 0) + right + PAD
    h = max(max(len(box.inputs), len(box.outputs)) * PORT_PITCH + 6, middle_h + 12)
    if port_dy:
        h = max(middle_h + 12, max(port_dy.values()) + PORT_PITCH / 2)
    return Placed(box, 0, max(w, MIN_W), max(h, MIN_H), lines, (left, right), port_dy=port_dy)


def ranks_of(sheet: Sheet, feedback: frozenset[int]) -> dict[str, int]:
    """Each box's column: the longest path to it from a box no forward wire enters (what
    grandalf's ranking gives; needed before it, to lay the nets' chains)."""
    preds: dict[str, list[str]] = {name: [] for name in sheet.boxes}
    for i, ln in enumerate(sheet.links):
        if i not in feedback:
            preds[ln.dst].append(ln.src)
    rank: dict[str, int] = {}

    def visit(name: str) -> int:  # iterative: a long chain of blocks must not hit the recursion limit
        stack = [name]
        while stack:
            top = stack[-1]
            todo = [p for p in preds[top] if p not in rank]
            if todo:
                stack.extend(todo)
                continue
            stack.pop()
            rank[top] = max([rank[p] + 1 for p in preds[top]] + [0])
        return rank[name]

    for name in sheet.boxes:
        visit(name)
    if sheet.outports:  # a subsystem's Outports: its last column, where its border is
        last = max([rank[n] for n in sheet.boxes if n not in sheet.outports] + [-1]) + 1
        for name in sheet.outports:
            rank[name] = max(rank[name], last)
    return rank


def place(sheet: Sheet, sizes: dict[str, Placed]) -> Placement:
    """Rank and order the boxes with grandalf; set every box's rank and y.

    A net (one output's wires) that reaches past the next column is given a chain of thin
    vertices, one per column it passes, and its wires branch off that chain: so grandalf
    makes room for one wire per net, not one per wire, and orders the chain with the boxes."""
    from grandalf.graphs import Edge, Graph, Vertex
    from grandalf.layouts import DummyVertex, SugiyamaLayout

    feedback = feedback_links(sheet)
    rank = ranks_of(sheet, feedback)

    class _View:  # what grandalf reads of a vertex: its size across (w) and along (h) a layer
        def __init__(self, across: float, along: float):
            self.w, self.h, self.xy = across, along, (0.0, 0.0)

    vertices = {}
    for name, placed in sizes.items():
        vertices[name] = Vertex(name)
        vertices[name].view = _View(placed.h, placed.w)
    chains: dict[tuple[str, str], dict[int, Vertex]] = {}
    edges = []

    def link(a, b, i: int) -> None:
        e = Edge(a, b)
        e.link = i
        edges.append(e)

    for i, ln in enumerate(sheet.links):
        if i in feedback:
            continue
        net, r0, r1 = (ln.src, ln.src_port), rank[ln.src], rank[ln.dst]
        chain = chains.setdefault(net, {})
        prev = vertices[ln.src]
        for r in range(r0 + 1, r1):
            if r not in chain:
                chain[r] = Vertex(("chain", net, r))
                chain[r].view = _View(SLOT, SLOT)
                link(prev, chain[r], -1)
            prev = chain[r]
        link(prev, vertices[ln.dst], i)
    graph = Graph(list(vertices.values()) + [v for c in chains.values() for v in c.values()], edges)
    slots: dict[int, dict[int, float]] = {}
    top, ranks = 0.0, 1
    for part in graph.C:
        sug = SugiyamaLayout(part)
        sug.xspace, sug.yspace = BOX_GAP, BOX_GAP
        sug.init_all()
        for layer in sug.layers:
            for v in layer:
                if isinstance(v, DummyVertex):
                    v.view.w = SLOT
        sug.draw(3)
        lows = [v.view.xy[0] - v.view.w / 2 for layer in sug.layers for v in layer]
        shift = top - min(lows)
        for v in part.sV:
            if v.data in sizes:
                placed = sizes[v.data]
                placed.rank = sug.grx[v].rank
                placed.y = v.view.xy[0] - placed.h / 2 + shift
        for e in part.sE:  # wires grandalf still gave dummies (if its ranks differ from ours)
            if e in sug.ctrls and e.link >= 0:
                slots[e.link] = {r: d.view.xy[0] + shift for r, d in sug.ctrls[e].items()
                                 if isinstance(d, DummyVertex)}
        for i, ln in enumerate(sheet.links):
            chain = chains.get((ln.src, ln.src_port), {})
            if i not in feedback and chain and chain[min(chain)] in part.sV:
                for r in range(rank[ln.src] + 1, rank[ln.dst]):
                    slots.setdefault(i, {})[sug.grx[chain[r]].rank] = chain[r].view.xy[0] + shift
        ranks = max(ranks, len(sug.layers))
        top = max(v.view.xy[0] + v.view.w / 2 for layer in sug.layers for v in layer) + shift + 2 * BOX_GAP
    return Placement(sheet, sizes, ranks, feedback, slots)
