"""The vertical tracks of one channel: which net turns where, so that no two nets share a line.

In a channel each net that turns has a vertical (a :class:`Trunk`) with horizontal stubs: from
the left ('L', from its source's port or a slot in the column before) or to the right ('R', to
an input or a slot in the column after). Two nets' stubs on one line (their ys less than
:data:`NEAR` apart) read as one wire unless the left one ends well before the right one
starts: a stub from the left must turn at least :data:`GAP` before another net's stub to the
right begins. So the tracks are ordered with such a pair a heavy cost the wrong way round
(they would overlap), then spaced so each such pair is :data:`GAP` apart. Where no order
serves every pair (two nets swapping places, as in a cross-coupled 2x2 controller), the stub
to the right is moved to a dogleg: a vertical of its own, right of the other net's, joined to
its trunk by a short horizontal (a jog) on a free line.
"""
from __future__ import annotations

from dataclasses import dataclass, field

EPS = 0.5          # pt: stubs closer than this are at one y
NEAR = 4.0         # pt: two nets' horizontals closer than this across are on one line
GAP = 24.0         # pt: the least break along a line between one net's corner and another's
TRACK_PITCH = 8.0  # pt between neighbouring tracks
JOG_CLEAR = 6.0    # pt: a jog's line from any stub of the channel
TOUCH = 3          # a horizontal passing the end of another net's vertical looks like a junction
OVERLAP = 1000     # two nets' stubs drawn over each other


@dataclass(eq=False)
class Trunk:
    """One net's vertical in one channel: the ys (pt) of its horizontal stubs, each going off to
    the left ('L') or right ('R'); ``track``: its place, left to right, among the channel's
    turning trunks (None: it does not turn); ``offset``: its x from the leftmost track (pt)."""

    net: tuple[str, str]
    stubs: list[tuple[float, str]] = field(default_factory=list)
    track: int | None = None
    offset: float = 0.0

    @property
    def lo(self) -> float:
        return min(y for y, _ in self.stubs)

    @property
    def hi(self) -> float:
        return max(y for y, _ in self.stubs)

    @property
    def straight(self) -> bool:
        return self.hi - self.lo < EPS

    def ys(self, side: str) -> list[float]:
        return [y for y, s in self.stubs if s == side]


@dataclass(eq=False)
class Dogleg:
    """Net ``net``'s stub at ``y`` to the right, moved off its trunk to a vertical of its own
    (``trunk``), which the jog at ``jog_y`` joins to the net's trunk."""

    net: tuple[str, str]
    y: float
    jog_y: float
    trunk: Trunk


def _meets(y: float, t: Trunk) -> int:
    """Cost of a horizontal at ``y`` passing ``t``'s vertical."""
    if t.straight:
        return 0
    if abs(y - t.lo) < NEAR or abs(y - t.hi) < NEAR:
        return TOUCH
    return 1 if t.lo < y < t.hi else 0


def _same_line(a: Trunk, b: Trunk) -> int:
    """How many of ``a``'s stubs to the right are on a line with ``b``'s stubs from the left."""
    return sum(1 for ya in a.ys("R") for yb in b.ys("L") if abs(ya - yb) < NEAR)


def pair_cost(a: Trunk, b: Trunk) -> int:
    """Cost of ``a`` on a track left of ``b``: a's stubs to the right and b's to the left that
    meet the other's vertical, and, heaviest, a's stubs to the right drawn over b's from the
    left (on one line, a's turning left of b's). Nothing between two trunks of one net."""
    if a.net == b.net:
        return 0
    cost = sum(_meets(y, b) for y in a.ys("R")) + sum(_meets(y, a) for y in b.ys("L"))
    return cost + OVERLAP * _same_line(a, b)


def _improve(order: list[Trunk]) -> list[Trunk]:
    """``order`` rearranged by moving one trunk at a time to the place that lowers the sum of
    :func:`pair_cost` most, until no move does (deterministic: first best move, in order)."""
    n = len(order)
    cost = {(id(a), id(b)): pair_cost(a, b) for a in order for b in order if a is not b}
    for _ in range(4 * n * n + 4):
        best = None
        for i, t in enumerate(order):
            rest = order[:i] + order[i + 1:]
            # t at place q: the trunks before it are left of it, the others right
            here = [0] * (len(rest) + 1)
            here[0] = sum(cost[(id(t), id(r))] for r in rest)
            for q, r in enumerate(rest):
                here[q + 1] = here[q] - cost[(id(t), id(r))] + cost[(id(r), id(t))]
            q = min(range(len(here)), key=lambda k: (here[k], k))
            gain = here[i] - here[q]
            if gain > 0 and (best is None or gain > best[0]):
                best = (gain, i, q)
        if best is None:
            break
        _, i, q = best
        t = order.pop(i)
        order.insert(q, t)
    return order


def order_tracks(trunks: list[Trunk]) -> list[Trunk]:
    """Give every trunk that turns a track of its own, in an order of few crossings and, if
    any order allows, no two nets drawn over each other; return the turning trunks in order."""
    turning = [t for t in trunks if not t.straight]
    turning.sort(key=lambda t: ((t.lo + t.hi) / 2, t.net, t.lo))
    turning = _improve(turning)
    for i, t in enumerate(turning):
        t.track = i
    return turning


def _jog_line(net_trunk: Trunk, y: float, taken: list[float]) -> float | None:
    """A free y for the jog from ``net_trunk`` (its stub at ``y`` being moved) to the dogleg:
    at least JOG_CLEAR from every line in ``taken``, as short a detour as may be (the dogleg's
    vertical plus the trunk's lengthening). None if the channel has no such line."""
    rest = [s for s, side in net_trunk.stubs if not (side == "R" and abs(s - y) < EPS)]
    lo, hi = min(rest), max(rest)
    lines = sorted(set(taken) | {y})
    bounds = [lines[0] - 4 * JOG_CLEAR] + lines + [lines[-1] + 4 * JOG_CLEAR]
    best = None
    for u, v in zip(bounds, bounds[1:]):
        a, b = u + JOG_CLEAR if u in lines else u, v - JOG_CLEAR if v in lines else v
        if a > b:
            continue
        # the detour is piecewise linear in the jog's y: its least is at one of these
        for c in {a, b, (a + b) / 2, min(max(y, a), b), min(max(lo, a), b), min(max(hi, a), b)}:
            detour = abs(c - y) + max(0.0, lo - c, c - hi)
            clear = min(abs(c - t) for t in lines)  # of equal detours, the one furthest from others
            key = (round(detour, 3), -round(clear, 3), c)
            if best is None or key < best:
                best = key
    return None if best is None else best[2]


def untangle(trunks: list[Trunk], passing: list[float] = ()) -> list[Dogleg]:
    """Order the channel's tracks (:func:`order_tracks`); where a net's stub to the right is
    still on one line with another net's stub from the left that turns right of it, move it to
    a dogleg right of that net's track; then space the tracks (:attr:`Trunk.offset`).
    ``passing``: the ys of horizontals crossing the channel that are no stub of it (feedback
    lanes), which a jog must keep clear of too. Return the doglegs (their trunks added to
    ``trunks``)."""
    order = order_tracks(trunks)
    doglegs: list[Dogleg] = []
    for i, a in enumerate(order):
        for b in order[:i]:
            if a.net == b.net or not _same_line(b, a):
                continue
            for y in [yb for yb in b.ys("R") if any(abs(yb - ya) < NEAR for ya in a.ys("L"))]:
                taken = [s for t in trunks for s, _ in t.stubs] + list(passing)
                jog = _jog_line(b, y, taken)
                if jog is None:
                    continue
                b.stubs = [s for s in b.stubs if not (s[1] == "R" and abs(s[0] - y) < EPS)]
                b.stubs.append((jog, "R"))
                leg = Trunk(b.net, [(jog, "L"), (y, "R")])
                trunks.append(leg)
                doglegs.append(Dogleg(b.net, y, jog, leg))
    if doglegs:
        for leg in doglegs:  # start the new search where no stub is drawn over another
            order.insert(order.index(_left_of(order, leg)) + 1, leg.trunk)
        order = _improve(order)
        for i, t in enumerate(order):
            t.track = i
    _space(order)
    return doglegs


def _left_of(order: list[Trunk], leg: Dogleg) -> Trunk:
    """The rightmost trunk of another net with a stub from the left on the dogleg's line."""
    return [t for t in order if t.net != leg.net and any(abs(y - leg.y) < NEAR for y in t.ys("L"))][-1]


def _space(order: list[Trunk]) -> None:
    """Offsets left to right: TRACK_PITCH apart, and GAP between a net's stub from the left and
    another net's stub to the right on one line (the left one turning first)."""
    for i, t in enumerate(order):
        x = order[i - 1].offset + TRACK_PITCH if i else 0.0
        for s in order[:i]:
            if s.net != t.net and _same_line(t, s):
                x = max(x, s.offset + GAP)
        t.offset = x
