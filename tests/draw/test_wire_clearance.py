"""Wires that read as what they are: no two nets drawn on one line, no label crossed by a wire.

Two pieces of different nets on one line (less than WITHIN apart across it) that overlap, or
whose ends are less than GAP apart along it, read as one wire from the first net's source to
the second net's input (Figure 2 once drew nn.phi_a on top of traj.qd_d -> r_v.u1). Read back
from the SVG of every diagram in diagrams/, the subsystem examples drawn open, and a 2x2
cross-coupled controller whose two error nets swap places in one channel
(tests/diagrams/cross_coupled_2x2.yaml)."""
from __future__ import annotations

from pathlib import Path

import pytest

from blocks.draw import drawing
from blocks.draw.model import Box, Link, Pin, Sheet
from blocks.io import load_diagram
from svgread import collinear_clashes, net_labels, segment_enters, wire_segments

ROOT = Path(__file__).resolve().parents[2]
DIAGRAMS = ROOT / "diagrams"
WITHIN = 2.0   # pt across the line: closer than this, two parallel pieces are one line
GAP = 12.0     # pt along it: a shorter break between two nets' pieces reads as one wire

SHIPPED = [pytest.param(p, id=p.stem, marks=[] if p.name == "example_lqr.yaml" else [pytest.mark.study])
           for p in sorted(DIAGRAMS.glob("*.yaml")) if "type: FMU" not in p.read_text()]
OTHERS = [pytest.param(ROOT / "tests" / "diagrams" / "cross_coupled_2x2.yaml", 0, id="cross_coupled_2x2"),
          pytest.param(ROOT / "examples" / "subsystems" / "loop.yaml", 1, id="loop-depth1"),
          pytest.param(ROOT / "tests" / "diagrams" / "subsystems" / "top.yaml", None, id="nested-open")]


def problems(svg: str) -> list[str]:
    segments = wire_segments(svg)
    found = collinear_clashes(segments, WITHIN, GAP)
    for net, text, box in net_labels(svg):
        for s in segments:
            ends = ((s.lo, s.at), (s.hi, s.at)) if s.horizontal else ((s.at, s.lo), (s.at, s.hi))
            if segment_enters(*ends, box, inset=0.0):
                found.append(f"label {text!r} ({net}) crossed by {s.wire}")
    return found


@pytest.mark.parametrize("path", SHIPPED)
def test_the_shipped_diagrams_wires_are_apart_and_clear_of_labels(path):
    assert problems(drawing(load_diagram(path)).svg()) == []


@pytest.mark.study
def test_the_fmu_schemes_too(shipped_fmu_sets):  # tests/conftest.py: FMUs built for the session
    for name, sets in sorted(shipped_fmu_sets.items()):
        assert problems(drawing(load_diagram(DIAGRAMS / name, sets)).svg()) == [], name


@pytest.mark.parametrize("path, depth", OTHERS)
def test_cross_coupled_and_nested_drawings_too(path, depth, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "examples" / "plugin_package" / "src"))  # top.yaml's plugin
    assert problems(drawing(load_diagram(path), depth).svg()) == []


def test_a_lanes_label_is_not_put_on_its_own_riser():
    """p.y returns to a and to b, which stand as far from p's trunk as from each other: the
    middle of the lane, where its name would go, is b's riser."""
    def box(name, ins, outs, direct=("y",)):
        return Box(name, "T", tuple(Pin(n, 1) for n in ins), tuple(Pin(n, 1) for n in outs),
                   direct=frozenset(direct))

    sheet = Sheet("s", {"src": box("src", [], ["y"]), "a": box("a", ["u1", "u2"], ["y"]),
                        "m": box("m", ["u"], ["y"]), "b": box("b", ["u1", "u2"], ["y"]),
                        "p": box("p", ["u"], ["y"], direct=())},
                  (Link("src", "y", "a", "u1", 1), Link("a", "y", "m", "u", 1), Link("m", "y", "b", "u1", 1),
                   Link("b", "y", "p", "u", 1), Link("p", "y", "a", "u2", 1), Link("p", "y", "b", "u2", 1)))
    svg = drawing(sheet).svg()
    assert [text for _, text, _ in net_labels(svg)] == ["p.y"]
    assert problems(svg) == []


def test_the_check_sees_a_clash_and_a_crossed_label():
    """The checks themselves, on a hand-made SVG: two nets on y=10 with a 5 pt break, a third
    net's wire through a label."""
    svg = ('<svg xmlns="http://www.w3.org/2000/svg">'
           '<g id="wire-a" data-src="a.y"><polyline points="0,10 20,10 20,40"/></g>'
           '<g id="wire-b" data-src="b.y"><polyline points="25,40 25,10.5 60,10.5"/></g>'
           '<g id="wire-c" data-src="c.y"><polyline points="100,0 100,100"/></g>'
           '<g id="net-d.y"><text x="100" y="50" font-size="8" text-anchor="middle">d.y</text></g>'
           '</svg>')
    assert problems(svg) == ["wire-a / wire-b: 5.0 pt gap on y=10.00",
                             "label 'd.y' (net-d.y) crossed by wire-c"]
