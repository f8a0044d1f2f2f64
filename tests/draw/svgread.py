"""Read back what a drawing's SVG shows: boxes, port labels, wires, as geometry to check."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

NS = "{http://www.w3.org/2000/svg}"


@dataclass
class Shown:
    root: ET.Element
    boxes: dict[str, tuple[float, float, float, float]]   # block id -> x, y, w, h
    groups: dict[str, ET.Element]                          # every g with an id
    wires: dict[str, list[tuple[float, float]]]            # wire id -> polyline points


def read(svg_text: str) -> Shown:
    root = ET.fromstring(svg_text)
    groups = {g.get("id"): g for g in root.iter(f"{NS}g") if g.get("id")}
    boxes, wires = {}, {}
    for gid, g in groups.items():
        if gid.startswith("block-"):
            r = g.find(f"{NS}rect")
            boxes[gid] = tuple(float(r.get(k)) for k in ("x", "y", "width", "height"))
        elif gid.startswith("wire-"):
            line = g.find(f"{NS}polyline")
            wires[gid] = [tuple(map(float, p.split(","))) for p in line.get("points").split()]
    return Shown(root, boxes, groups, wires)


def texts(group: ET.Element) -> list[str]:
    return [t.text for t in group.iter(f"{NS}text")]


def overlap(a, b) -> bool:
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


def segment_enters(p, q, box, inset: float = 1.0) -> bool:
    """Whether the axis-parallel segment p-q passes through the inside of ``box``."""
    x, y, w, h = box[0] + inset, box[1] + inset, box[2] - 2 * inset, box[3] - 2 * inset
    (x0, y0), (x1, y1) = p, q
    if abs(y0 - y1) < 1e-6:
        return y < y0 < y + h and min(x0, x1) < x + w and max(x0, x1) > x
    return x < x0 < x + w and min(y0, y1) < y + h and max(y0, y1) > y


@dataclass(frozen=True)
class Segment:
    """A straight piece of a wire, in the drawing's absolute units: ``net`` (the output it
    carries, ``data-src``), ``wire`` (its group id), ``horizontal``, ``at`` (its y if
    horizontal, else its x) and its extent ``lo`` < ``hi`` along that line."""

    net: str
    wire: str
    horizontal: bool
    at: float
    lo: float
    hi: float


def _offset(g: ET.Element) -> tuple[float, float]:
    t = g.get("transform") or ""
    if not t.startswith("translate("):
        return 0.0, 0.0
    x, y = t[len("translate("):-1].split(",")
    return float(x), float(y)


def _walk(el: ET.Element, dx: float = 0.0, dy: float = 0.0):
    """Every ``g`` under ``el`` with the absolute offset of its items."""
    for g in el.findall(f"{NS}g"):
        ox, oy = _offset(g)
        yield g, dx + ox, dy + oy
        yield from _walk(g, dx + ox, dy + oy)


def wire_segments(svg_text: str) -> list[Segment]:
    """The axis-parallel pieces of every wire, nested sheets included (their offsets added)."""
    out = []
    for g, dx, dy in _walk(ET.fromstring(svg_text)):
        if not (g.get("id") or "").startswith("wire-"):
            continue
        pts = [tuple(map(float, p.split(","))) for p in g.find(f"{NS}polyline").get("points").split()]
        pts = [(x + dx, y + dy) for x, y in pts]
        for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
            if abs(y0 - y1) < 1e-6 and abs(x0 - x1) > 1e-6:
                out.append(Segment(g.get("data-src"), g.get("id"), True, y0, min(x0, x1), max(x0, x1)))
            elif abs(x0 - x1) < 1e-6 and abs(y0 - y1) > 1e-6:
                out.append(Segment(g.get("data-src"), g.get("id"), False, x0, min(y0, y1), max(y0, y1)))
    return out


def collinear_clashes(segments: list[Segment], within: float, gap: float) -> list[str]:
    """Pairs of pieces of different nets that lie on one line (``at`` less than ``within``
    apart) and overlap or leave less than ``gap`` between their ends: what reads as one wire."""
    out = []
    for i, a in enumerate(segments):
        for b in segments[i + 1:]:
            if a.net == b.net or a.horizontal != b.horizontal or abs(a.at - b.at) >= within:
                continue
            between = max(a.lo, b.lo) - min(a.hi, b.hi)  # < 0: they overlap
            if between < gap:
                kind = "overlap" if between < 0 else f"{between:.1f} pt gap"
                line = "y" if a.horizontal else "x"
                out.append(f"{a.wire} / {b.wire}: {kind} on {line}={a.at:.2f}")
    return out


def net_labels(svg_text: str) -> list[tuple[str, str, tuple[float, float, float, float]]]:
    """(net group id, text, box x, y, w, h) of every wire label, boxed as the layout measures
    its text: the font's advance width, from 0.75 of its size above the baseline to 0.25 below."""
    from blocks.draw.text import text_width

    out = []
    for g, dx, dy in _walk(ET.fromstring(svg_text)):
        if not (g.get("id") or "").startswith("net-"):
            continue
        for t in g.findall(f"{NS}text"):
            size = float(t.get("font-size"))
            w = text_width(t.text, size)
            x = float(t.get("x")) + dx
            x0 = {"start": x, "middle": x - w / 2, "end": x - w}[t.get("text-anchor") or "start"]
            out.append((g.get("id"), t.text, (x0, float(t.get("y")) + dy - 0.75 * size, w, size)))
    return out
