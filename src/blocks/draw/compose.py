"""A sheet laid out and routed, as a :class:`~blocks.draw.scene.Scene` of boxes, port labels,
wires, junctions and wire labels; a box holding a sheet gets that sheet drawn inside it."""
from __future__ import annotations

from . import scene as sc
from .layout import (BADGE_FONT, GAP, INNER_PAD, LINE, PAD, PORT_FONT, Placed, place, size_box)
from .model import Sheet
from .route import LABEL_FONT, route
from .text import text_width

MARGIN = 12.0
TITLE_FONT = 11.0
NOTE_FONT = 8.5
LEGEND = "shaded: keeps state [values]; dashed: multirate; red wires: feedback, returned below"


def compose(sheet: Sheet, prefix: str = "", titled: bool = True) -> sc.Scene:
    """The scene of ``sheet``; ids of nested sheets' items start with their box's path
    (``prefix``, e.g. ``"outer/"``). ``titled``: draw the sheet's title and notes on top."""
    inner = {name: compose(box.inner, f"{prefix}{name}/", titled=False)
             for name, box in sheet.boxes.items() if box.inner is not None}
    sizes = {name: size_box(box, (inner[name].width, inner[name].height) if name in inner else None,
                            {k: y for k, (_, y) in inner[name].ports.items()} if name in inner else None)
             for name, box in sheet.boxes.items()}
    pl = place(sheet, sizes)
    head = []
    if titled:
        head.append(sc.Text(MARGIN, MARGIN + TITLE_FONT, sheet.title or sheet.name, TITLE_FONT, bold=True))
        notes = "; ".join(list(sheet.notes) + [LEGEND])
        head.append(sc.Text(MARGIN, MARGIN + TITLE_FONT + NOTE_FONT * LINE + 2, notes, NOTE_FONT,
                            color=sc.MUTED))
    top = MARGIN + (TITLE_FONT + NOTE_FONT) * LINE + 2 * MARGIN if titled else INNER_PAD
    for p in pl.boxes.values():
        p.y += top
    for slots in pl.slots.values():
        for r in slots:
            slots[r] += top
    routed = route(pl)

    root = sc.Group(id=f"sheet-{prefix}{sheet.name}" if not prefix else f"sheet-{prefix.rstrip('/')}",
                    cls="sheet")
    root.add(*head)
    for name, p in pl.boxes.items():
        root.add(_block(p, prefix, inner.get(name)))
    for i, ln in enumerate(sheet.links):
        feedback = i in routed.returned
        color = sc.FEEDBACK if feedback else sc.WIRE
        pts = tuple(routed.wires[i])
        root.add(sc.Group(id=f"wire-{prefix}{ln.source}--{prefix}{ln.target}",
                          cls="wire feedback" if feedback else "wire",
                          title=f"{ln.source} -> {ln.target} [{ln.width}]",
                          data={"src": f"{prefix}{ln.source}", "dst": f"{prefix}{ln.target}"},
                          items=[sc.Line(pts, color), sc.Arrow(pts[-1][0], pts[-1][1], color)]))
    nets = sorted(set(routed.dots) | set(routed.labels))
    for net in nets:
        feedback = any(i in routed.returned and (ln.src, ln.src_port) == net
                       for i, ln in enumerate(sheet.links))
        color = sc.FEEDBACK if feedback else sc.WIRE
        group = sc.Group(id=f"net-{prefix}{net[0]}.{net[1]}", cls="net")
        group.add(*(sc.Dot(x, y, color) for x, y in routed.dots.get(net, [])))
        group.add(*(sc.Text(x, y, text, LABEL_FONT, anchor, color=color)
                    for x, y, text, anchor in routed.labels.get(net, [])))
        root.add(group)
    width = max([routed.width] + [MARGIN + text_width(t.text, t.size, t.bold) + MARGIN for t in head])
    ports = {("in", n): (pl.boxes[n].x, pl.boxes[n].out_y("y")) for n in sheet.inports}
    ports.update({("out", n): (pl.boxes[n].x + pl.boxes[n].w, pl.boxes[n].in_y("u")) for n in sheet.outports})
    return sc.Scene(width, routed.height, root, ports)


def _block(p: Placed, prefix: str, inner: sc.Scene | None) -> sc.Group:
    box = p.box
    classes = ["block"] + (["stateful"] if box.state else []) + (["multirate"] if box.every > 1 else [])
    title = f"{box.name}: {box.type}" + "".join(f"; {b}" for b in _badges(p))
    g = sc.Group(id=f"block-{prefix}{box.name}", cls=" ".join(classes), title=title,
                 data={"type": box.type})
    g.add(sc.Rect(p.x, p.y, p.w, p.h, fill=sc.STATE_FILL if box.state else sc.BOX_FILL,
                  dash=box.every > 1))
    left_w, right_w = p.label_w
    mid_left = p.x + PAD + left_w + (GAP if left_w else 0)
    mid_right = p.x + p.w - PAD - right_w - (GAP if right_w else 0)
    cx = (mid_left + mid_right) / 2
    block_h = sum(size * LINE for _, size, _, _ in p.lines)
    y = p.y + (p.h - block_h) / 2 if inner is None else p.y + INNER_PAD
    for text, size, bold, italic in p.lines:
        y += size * LINE
        g.add(sc.Text(cx, y - size * (LINE - 1) - 1, text, size, "middle", bold, italic,
                      sc.MUTED if italic else sc.INK))
    crossings = {}
    if inner is not None:
        x0 = cx - inner.width / 2
        y0 = y + INNER_PAD
        g.add(sc.Rect(x0, y0, inner.width, inner.height, fill=sc.INNER_FILL, stroke=sc.MUTED, width=0.6))
        nested = inner.root
        nested.offset = (x0, y0)
        g.add(nested)
        crossings = {key: x0 + x for key, (x, _) in inner.ports.items()}
    # a port of an expanded subsystem: its name above the wire that crosses on to its marker
    lift = PORT_FONT * 0.35 if inner is None else -3.0
    for pin in box.inputs:
        yy = p.in_y(pin.name)
        items = [sc.Text(p.x + PAD, yy + lift, pin.name, PORT_FONT, color=sc.MUTED)]
        if ("in", pin.name) in crossings:
            end = crossings[("in", pin.name)]
            items += [sc.Line(((p.x, yy), (end, yy))), sc.Arrow(end, yy)]
        g.add(sc.Group(id=f"in-{prefix}{box.name}.{pin.name}", cls="port in",
                       title=f"input {box.name}.{pin.name} [{pin.width}]", items=items))
    for pin in box.outputs:
        yy = p.out_y(pin.name)
        items = [sc.Text(p.x + p.w - PAD, yy + lift, pin.name, PORT_FONT, "end", color=sc.MUTED)]
        if ("out", pin.name) in crossings:
            items.append(sc.Line(((crossings[("out", pin.name)], yy), (p.x + p.w, yy))))
        g.add(sc.Group(id=f"out-{prefix}{box.name}.{pin.name}", cls="port out",
                       title=f"output {box.name}.{pin.name} [{pin.width}]", items=items))
    return g


def _badges(p: Placed) -> list[str]:
    return [text for text, size, _, italic in p.lines if italic and size == BADGE_FONT]
