"""Orthogonal wires between placed boxes (channel routing).

Between two columns of boxes runs a channel. A wire leaves its output port to the right,
turns up or down on a vertical track in the channel after its column, runs across the next
column at its port (or through its slot, for a wire spanning several columns), and so on to
the channel before its input port. A feedback wire turns down to a lane below the boxes, runs
back left along it and rises in the channel before its input. The wires of one output (a net)
share one track per channel, so fan-out shows as branches with a dot at each junction.

Tracks are ordered and spaced in each channel by :mod:`.tracks`: few crossings, and no two
nets on one line (a net whose stub cannot keep clear of another's gets a dogleg); lanes are
stacked shortest first, so short loops stay inside long ones. A label is put where no wire
crosses it.
"""
from __future__ import annotations

from dataclasses import dataclass

from .layout import Placement, SLOT
from .text import text_width
from .tracks import EPS, Trunk, untangle

CHANNEL_MARGIN = 14.0  # from a box's edge to the nearest track
MIN_CHANNEL = 30.0
LANE_GAP = 24.0        # from the lowest box to the first feedback lane
LANE_PITCH = 16.0
LABEL_FONT = 8.0


@dataclass
class Lane:
    """A feedback net's run below the boxes, from channel ``lo`` to channel ``hi``."""

    net: tuple[str, str]
    lo: int
    hi: int
    row: int = 0
    y: float = 0.0


@dataclass
class Routed:
    """Wire polylines (by link index), the links routed back along lanes (``returned``),
    junction dots and labels (x, y, text, anchor) by net, the columns' x ranges and the
    drawing's extent."""

    wires: dict[int, list[tuple[float, float]]]
    returned: frozenset[int]
    dots: dict[tuple[str, str], list[tuple[float, float]]]
    labels: dict[tuple[str, str], list[tuple[float, float, str, str]]]
    columns: list[tuple[float, float]]
    width: float
    height: float


def route(pl: Placement) -> Routed:
    """Route every wire of ``pl``; set every box's x."""
    sheet, boxes = pl.sheet, pl.boxes
    trunks: dict[tuple[int, tuple[str, str]], Trunk] = {}

    def trunk(channel: int, net) -> Trunk:
        return trunks.setdefault((channel, net), Trunk(net))

    # the ys a forward wire passes each column at: its port, then its slots, then the input
    paths: dict[int, list[float]] = {}
    lanes: dict[tuple[str, str], Lane] = {}
    back: dict[int, tuple[int, int]] = {}  # feedback link -> (trunk channel, riser channel)
    for i, ln in enumerate(sheet.links):
        src, dst = boxes[ln.src], boxes[ln.dst]
        net = (ln.src, ln.src_port)
        y0, y1 = src.out_y(ln.src_port), dst.in_y(ln.dst_port)
        if i not in pl.feedback or dst.rank == src.rank + 1:
            slots = pl.slots.get(i, {})
            ys = [y0] + [slots[r] for r in range(src.rank + 1, dst.rank)] + [y1]
            paths[i] = ys
            for k, c in enumerate(range(src.rank, dst.rank)):
                t = trunk(c, net)
                t.stubs += [(ys[k], "L"), (ys[k + 1], "R")]
            continue
        first, last = src.rank, dst.rank - 1
        back[i] = (first, last)
        lane = lanes.setdefault(net, Lane(net, min(first, last), max(first, last)))
        lane.lo, lane.hi = min(lane.lo, first, last), max(lane.hi, first, last)
    _stack_lanes(lanes, pl.bottom + LANE_GAP)
    for i, (first, last) in back.items():
        ln = sheet.links[i]
        net, lane = (ln.src, ln.src_port), lanes[(ln.src, ln.src_port)]
        toward = "L" if last < first else "R"
        trunk(first, net).stubs += [(boxes[ln.src].out_y(ln.src_port), "L"), (lane.y, toward)]
        trunk(last, net).stubs += [(lane.y, "L" if toward == "R" else "R"),
                                   (boxes[ln.dst].in_y(ln.dst_port), "R")]

    channels: dict[int, list[Trunk]] = {}
    for (c, _), t in trunks.items():
        channels.setdefault(c, []).append(t)
    doglegs = {}  # (channel, net) -> the net's doglegs there
    for c, ts in channels.items():
        passing = [lane.y for lane in lanes.values() if lane.lo < c < lane.hi]
        for leg in untangle(ts, passing):
            doglegs.setdefault((c, leg.net), []).append(leg)
    width_of, span = {}, {}
    for c in range(-1, pl.ranks):
        turning = [t for t in channels.get(c, []) if t.track is not None]
        span[c] = max([t.offset for t in turning] + [0.0])
        width_of[c] = max(MIN_CHANNEL, 2 * CHANNEL_MARGIN + span[c]) if turning else \
            (MIN_CHANNEL if 0 <= c < pl.ranks - 1 else CHANNEL_MARGIN)

    columns, x = [], width_of[-1]
    col_w = [max([p.w for p in boxes.values() if p.rank == r] + [SLOT]) for r in range(pl.ranks)]
    for r in range(pl.ranks):
        columns.append((x, x + col_w[r]))
        x += col_w[r] + width_of[r]
    for p in boxes.values():
        left, right = columns[p.rank]
        p.x = left + (right - left - p.w) / 2

    def trunk_x(c: int, t: Trunk) -> float:
        left = columns[c][1] if c >= 0 else 0.0
        if t.track is None:
            return left + width_of[c] / 2
        return left + (width_of[c] - span[c]) / 2 + t.offset

    def track_x(c: int, net) -> float:
        return trunk_x(c, trunks[(c, net)])

    def turn(c: int, net, y0: float, y1: float) -> list[tuple[float, float]]:
        """The corners of a wire of ``net`` in channel ``c``, from its trunk at ``y0`` to its
        stub to the right at ``y1`` (by its dogleg, if that stub has one)."""
        tx = track_x(c, net)
        for leg in doglegs.get((c, net), []):
            if abs(leg.y - y1) < EPS:
                lx = trunk_x(c, leg.trunk)
                return [(tx, y0), (tx, leg.jog_y), (lx, leg.jog_y), (lx, y1)]
        return [(tx, y0), (tx, y1)]

    wires: dict[int, list[tuple[float, float]]] = {}
    labels: dict[tuple[str, str], list[tuple[float, float, str, str]]] = {}
    for i, ys in paths.items():
        ln = sheet.links[i]
        src, dst = boxes[ln.src], boxes[ln.dst]
        pts = [(src.x + src.w, ys[0])]
        for k, c in enumerate(range(src.rank, dst.rank)):
            if abs(ys[k] - ys[k + 1]) > EPS:
                pts += turn(c, (ln.src, ln.src_port), ys[k], ys[k + 1])
        pts.append((dst.x, ys[-1]))
        wires[i] = pts
        if dst.rank - src.rank > 1:  # a long wire: name it where it passes its first column
            left, right = columns[src.rank + 1]
            text = ln.source
            spot = (left + 3, ys[1] - 3, text, "start")
            if text_width(text, LABEL_FONT) < right - left - 6 and spot not in labels.get((ln.src, ln.src_port), []):
                labels.setdefault((ln.src, ln.src_port), []).append(spot)
    for i, (first, last) in back.items():
        ln = sheet.links[i]
        net = (ln.src, ln.src_port)
        src, dst, y = boxes[ln.src], boxes[ln.dst], lanes[net].y
        x0 = track_x(first, net)
        y0, y1 = src.out_y(ln.src_port), dst.in_y(ln.dst_port)
        wires[i] = [(src.x + src.w, y0), (x0, y0), (x0, y)] + turn(last, net, y, y1) + [(dst.x, y1)]
    verticals = [(trunk_x(c, t), t.lo, t.hi, t.net) for c, ts in channels.items() for t in ts
                 if not t.straight]
    for net, lane in lanes.items():
        spot = _lane_label_spot(net, lane, trunks, verticals, track_x)
        if spot is not None:
            labels.setdefault(net, []).append(spot)

    dots = {}
    for (c, net), t in trunks.items():
        if t.straight:
            continue
        tx = track_x(c, net)
        ends = [y for y, _ in t.stubs]
        for y in sorted(set(round(v, 3) for v in ends)):
            at = [s for s in t.stubs if abs(s[0] - y) <= EPS]
            inside = t.lo + EPS < y < t.hi - EPS
            if inside or len({side for _, side in at}) > 1:
                dots.setdefault(net, []).append((tx, y))
    for net, lane in lanes.items():
        risers = sorted(_on_lane(net, lane, trunks, track_x))
        for rx in risers[1:-1]:
            dots.setdefault(net, []).append((rx, lane.y))
    bottom = max([lane.y for lane in lanes.values()] + [pl.bottom]) + LANE_PITCH
    return Routed(wires, frozenset(back), {k: _unique(v) for k, v in dots.items()}, labels, columns, x, bottom)


def _unique(points):
    out = []
    for p in points:
        if all(abs(p[0] - q[0]) > EPS or abs(p[1] - q[1]) > EPS for q in out):
            out.append(p)
    return out


def _stack_lanes(lanes: dict, first_y: float) -> None:
    """Rows for the lanes, shortest first; lanes over disjoint channels share a row."""
    rows: list[list[Lane]] = []
    for lane in sorted(lanes.values(), key=lambda ln: (ln.hi - ln.lo, ln.hi, ln.net)):
        for r, row in enumerate(rows):
            if all(lane.hi < o.lo or o.hi < lane.lo for o in row):
                row.append(lane)
                lane.row = r
                break
        else:
            rows.append([lane])
            lane.row = len(rows) - 1
        lane.y = first_y + lane.row * LANE_PITCH


def _on_lane(net, lane: Lane, trunks, track_x) -> set[float]:
    """The xs where a net's verticals meet its lane (its trunk and its risers)."""
    return {track_x(c, n) for (c, n), t in trunks.items()
            if n == net and any(abs(y - lane.y) <= EPS for y, _ in t.stubs)}


def _lane_label_spot(net, lane: Lane, trunks, verticals, track_x):
    """The widest stretch of a lane between the verticals that cross its label's line (its own
    risers and other nets' verticals, doglegs included), for its signal's name above it."""
    own = _on_lane(net, lane, trunks, track_x)
    lo, hi = min(own), max(own)
    text = f"{net[0]}.{net[1]}"
    top, base = lane.y - 3 - 0.75 * LABEL_FONT, lane.y - 3 + 0.25 * LABEL_FONT  # the text's box
    cuts = sorted(own | {x for x, v0, v1, _ in verticals if lo < x < hi and v0 < base and v1 > top})
    gap = max(zip(cuts, cuts[1:]), key=lambda ab: (ab[1] - ab[0], -ab[0]))
    if text_width(text, LABEL_FONT) > gap[1] - gap[0] - 6:
        return None
    return ((gap[0] + gap[1]) / 2, lane.y - 3, text, "middle")
