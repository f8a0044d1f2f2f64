"""Which wires are drawn back, and the order of the tracks in a channel."""
from __future__ import annotations

from blocks.core.diagram import build
from blocks.draw.feedback import feedback_links
from blocks.draw.model import Box, Link, Pin, Sheet, from_diagram
from blocks.draw.tracks import GAP, JOG_CLEAR, NEAR, TRACK_PITCH, Trunk, order_tracks, untangle
from blocks.library import Constant, Sum, UnitDelay


def _box(name, inputs, outputs, direct=()):
    return Box(name, "T", tuple(Pin(p, 1) for p in inputs), tuple(Pin(p, 1) for p in outputs),
               direct=frozenset(direct))


def _acyclic(sheet, chosen) -> bool:
    succ = {b: {ln.dst for i, ln in enumerate(sheet.links) if ln.src == b and i not in chosen}
            for b in sheet.boxes}
    done, open_ = set(), set()

    def visit(b):
        if b in open_:
            return False
        if b in done:
            return True
        open_.add(b)
        ok = all(visit(n) for n in succ[b])
        open_.discard(b)
        done.add(b)
        return ok

    return all(visit(b) for b in sheet.boxes)


def test_an_accumulator_is_opened_at_its_delay():
    # declared delay first: a plain depth-first search would open the loop at s.y -> z.u
    d = build(0.1, {"z": UnitDelay(), "s": Sum(signs="++"), "c": Constant(value=[1.0])},
              ["c.y -> s.u1", "s.y -> z.u", "z.y -> s.u2"])
    sheet = from_diagram(d)
    chosen = feedback_links(sheet)
    assert [f"{sheet.links[i].source}->{sheet.links[i].target}" for i in chosen] == ["z.y->s.u2"]


def test_only_the_state_only_wires_a_loop_still_needs():
    # a -> b -> c -> a, where a's and b's outputs are state-only: opening the loop once is enough
    sheet = Sheet("s", {"a": _box("a", ["u"], ["y"]), "b": _box("b", ["u"], ["y"]),
                        "c": _box("c", ["u"], ["y"], direct=["y"])},
                  (Link("a", "y", "b", "u", 1), Link("b", "y", "c", "u", 1), Link("c", "y", "a", "u", 1)))
    chosen = feedback_links(sheet)
    assert chosen == {0} and _acyclic(sheet, chosen)


def test_a_loop_through_blocks_without_a_state_only_wire_is_still_opened():
    # a.y reads a.u2 only and b.y reads b.u, so a -> b -> a is a loop of blocks, not of ports
    sheet = Sheet("s", {"src": _box("src", [], ["y"]), "a": _box("a", ["u1", "u2"], ["y"], direct=["y"]),
                        "b": _box("b", ["u"], ["y"], direct=["y"])},
                  (Link("src", "y", "a", "u2", 1), Link("a", "y", "b", "u", 1), Link("b", "y", "a", "u1", 1)))
    chosen = feedback_links(sheet)
    assert len(chosen) == 1 and _acyclic(sheet, chosen)
    assert 0 not in chosen  # the source's wire is in no loop


def test_self_loop_is_feedback():
    sheet = Sheet("s", {"a": _box("a", ["u"], ["y"], direct=["y"])}, (Link("a", "y", "a", "u", 1),))
    assert feedback_links(sheet) == {0}


def test_tracks_are_ordered_so_two_downward_nets_do_not_cross():
    # both nets come in from the left and leave to the right lower down; the upper one must turn
    # further right, or each crosses the other's vertical
    upper = Trunk(("a", "y"), [(0.0, "L"), (40.0, "R")])
    lower = Trunk(("b", "y"), [(20.0, "L"), (60.0, "R")])
    order_tracks([upper, lower])
    assert upper.track > lower.track
    up_a = Trunk(("a", "y"), [(60.0, "L"), (20.0, "R")])  # and upward ones the other way round
    up_b = Trunk(("b", "y"), [(40.0, "L"), (0.0, "R")])
    order_tracks([up_a, up_b])
    assert up_a.track > up_b.track
    straight = Trunk(("c", "y"), [(5.0, "L"), (5.0, "R")])
    order_tracks([straight])
    assert straight.track is None  # a wire that does not turn needs no track


def _level_pairs(trunks):
    """(left-side trunk, right-side trunk) of different nets with a stub from the left of the
    first on one line with a stub to the right of the second."""
    return [(s, t) for s in trunks for t in trunks if s.net != t.net
            and any(abs(ys - yt) < NEAR for ys in s.ys("L") for yt in t.ys("R"))]


def test_an_output_level_with_another_nets_input_turns_a_gap_before_it():
    # as plant.qd (out at 10, back down to its lane) and plant.q -> wrist.q (in at 10)
    qd = Trunk(("plant", "qd"), [(10.0, "L"), (200.0, "L")])
    q = Trunk(("plant", "q"), [(0.0, "L"), (10.0, "R"), (190.0, "L")])
    assert untangle([qd, q]) == []
    assert qd.track < q.track  # the other way round, q's stub to wrist would run over qd's
    assert q.offset - qd.offset == GAP  # not TRACK_PITCH: a break that short reads as one wire


def test_two_nets_swapping_places_get_a_dogleg():
    # as a 2x2 cross-coupled controller: e1 leaves level with e2's input, e2 level with e1's
    e1 = Trunk(("e1", "y"), [(50.0, "L"), (0.3, "R"), (100.0, "R")])
    e2 = Trunk(("e2", "y"), [(0.0, "L"), (-50.0, "R"), (50.3, "R")])
    trunks = [e1, e2]
    legs = untangle(trunks)
    assert len(legs) == 1 and len(trunks) == 3
    leg = legs[0]
    owner = e1 if leg.net == e1.net else e2
    assert (leg.jog_y, "R") in owner.stubs and (leg.y, "R") not in owner.stubs
    assert leg.trunk.stubs == [(leg.jog_y, "L"), (leg.y, "R")]
    # every stub from the left turns GAP before another net's stub to the right on its line
    assert _level_pairs(trunks) and all(t.offset - s.offset >= GAP for s, t in _level_pairs(trunks))
    assert min(abs(leg.jog_y - y) for t in (e1, e2) for y, _ in t.stubs if y != leg.jog_y) >= JOG_CLEAR
    offsets = sorted(t.offset for t in trunks)
    assert all(b - a >= TRACK_PITCH for a, b in zip(offsets, offsets[1:]))
