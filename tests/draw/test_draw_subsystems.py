"""`blocks draw --depth N`: subsystems as closed boxes (depth 0, the default) or drawn open, their
contents inside their boxes and the wires crossing the border onto their Inport/Outport markers.

What each depth must show is worked out here from the diagram's subsystems and its wires as
written, by the rule the drawing follows (a name's level is its number of '/'), and read back
from the SVG."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from blocks.core import DiagramBuilder
from blocks.draw import drawing
from blocks.io import load_diagram
from blocks.library import Constant, Gain, Inport, Outport, Sum, UnitDelay
from svgread import NS, overlap, read, texts

ROOT = Path(__file__).resolve().parents[2]
LOOP = ROOT / "examples" / "subsystems" / "loop.yaml"
NESTED = ROOT / "tests" / "diagrams" / "subsystems" / "top.yaml"  # two levels, a plugin's block
PLUGIN_SRC = ROOT / "examples" / "plugin_package" / "src"  # the example plugin, not installed


@pytest.fixture
def nested(monkeypatch):
    monkeypatch.syspath_prepend(str(PLUGIN_SRC))
    return load_diagram(NESTED)


def parent(name: str) -> str:
    return name.rpartition("/")[0]


def expected(d, depth):
    """(block ids, port ids, wire ids) that the drawing of ``d`` at ``depth`` must have."""
    level = lambda name: name.count("/")  # noqa: E731
    opened = {s for s in d.subsystems if depth is None or level(s) < depth}
    shown = lambda name: parent(name) == "" or parent(name) in opened  # noqa: E731
    blocks, ports = set(), set()
    for name, blk in d.blocks.items():
        if shown(name):
            blocks.add(name)
            ports |= {f"in-{name}.{p}" for p in blk.inputs} | {f"out-{name}.{p}" for p in blk.output_ports}
    for path, sub in d.subsystems.items():
        if shown(path):
            blocks.add(path)
            ports |= {f"in-{path}.{p}" for p in sub.inports} | {f"out-{path}.{p}" for p in sub.outports}
        if path in opened:  # its ports' markers inside it
            blocks |= {f"{path}/{p}" for p in sub.inports + sub.outports}
            ports |= {f"out-{path}/{p}.y" for p in sub.inports} | {f"in-{path}/{p}.u" for p in sub.outports}
    wires = {f"wire-{w.src_block}.{w.src_port}--{w.dst_block}.{w.dst_port}" for w in d.written_wires
             if parent(w.src_block) == parent(w.dst_block) and shown(w.src_block)}
    return {f"block-{b}" for b in blocks}, ports, wires


def absolute_boxes(svg_text: str) -> dict[str, tuple[float, float, float, float]]:
    """Every block's rectangle in the SVG's own units (the nested sheets' translations added)."""
    import xml.etree.ElementTree as ET

    out = {}

    def walk(el, dx, dy):
        t = el.get("transform")
        if t:
            x, y = map(float, t[len("translate("):-1].split(","))
            dx, dy = dx + x, dy + y
        gid = el.get("id") or ""
        if gid.startswith("block-"):
            r = el.find(f"{NS}rect")
            out[gid] = (float(r.get("x")) + dx, float(r.get("y")) + dy, float(r.get("width")), float(r.get("height")))
        for child in el:
            if child.tag == f"{NS}g":
                walk(child, dx, dy)

    walk(ET.fromstring(svg_text), 0.0, 0.0)
    return out


def inside(a, b) -> bool:
    return b[0] < a[0] and a[0] + a[2] < b[0] + b[2] and b[1] < a[1] and a[1] + a[3] < b[1] + b[3]


@pytest.mark.parametrize("depth", [0, 1, 2, None])
def test_every_block_port_and_wire_of_the_depth_and_nothing_deeper(nested, depth):
    for d in (load_diagram(LOOP), nested):
        svg = drawing(d, depth).svg()
        shown = read(svg)  # parses
        blocks, ports, wires = expected(d, depth)
        assert {g for g in shown.groups if g.startswith("block-")} == blocks, (d.name, depth)
        assert {g for g in shown.groups if g.startswith(("in-", "out-"))} == ports, (d.name, depth)
        assert set(shown.wires) == wires, (d.name, depth)
        for gid in ports:  # each port shows its name
            assert texts(shown.groups[gid]) == [gid.rpartition(".")[2]], gid
        boxes = absolute_boxes(svg)
        for gid in blocks:  # a block's box lies inside its subsystem's, and a sheet is a group
            name = gid[len("block-"):]
            if parent(name):
                assert inside(boxes[gid], boxes[f"block-{parent(name)}"]), gid
                assert f"sheet-{parent(name)}" in shown.groups
            for other in blocks:
                o = other[len("block-"):]
                if other != gid and parent(o) == parent(name):
                    assert not overlap(boxes[gid], boxes[other]), (gid, other)


def test_depth_0_is_the_default_and_a_subsystem_box_names_its_file_and_state():
    d = load_diagram(LOOP)
    assert drawing(d).svg() == drawing(d, 0).svg() != drawing(d, 1).svg()
    shown = read(drawing(d).svg())
    ctl = shown.groups["block-ctl"]
    assert texts(ctl)[:3] == ["ctl", "Subsystem", "lib/controller.yaml"]
    assert "state [1]" in texts(ctl)  # its integrator's
    assert "stateful" in ctl.get("class").split()
    # the loop is closed at the plant (its y reads no input at the same tick), not at ctl.u
    feedback = {gid for gid, g in shown.groups.items() if "feedback" in (g.get("class") or "").split()}
    assert feedback == {"wire-plant.y--err.u2"}
    assert feedback == {gid for gid, g in read(drawing(d, 1).svg()).groups.items()
                        if "feedback" in (g.get("class") or "").split()}


def test_an_open_subsystems_wires_cross_its_border_straight_onto_its_markers(nested):
    svg = drawing(nested, None).svg()
    shown, boxes = read(svg), absolute_boxes(svg)
    # the offsets of the sheets: the crossing's points are in its subsystem's box's units
    offsets = {}
    for path in ("ctl", "ctl/pi"):
        sheet = shown.groups[f"sheet-{path}"]
        x, y = map(float, sheet.get("transform")[len("translate("):-1].split(","))
        offsets[path] = (x, y)
    outer = {"ctl": (0.0, 0.0), "ctl/pi": offsets["ctl"]}
    for path, inport, outport in (("ctl", "err", "u"), ("ctl/pi", "e", "y")):
        dx, dy = outer[path]
        box = boxes[f"block-{path}"]
        for gid, marker, side in ((f"in-{path}.{inport}", f"block-{path}/{inport}", "in"),
                                  (f"out-{path}.{outport}", f"block-{path}/{outport}", "out")):
            line = shown.groups[gid].find(f"{NS}polyline")
            (x0, y0), (x1, y1) = [tuple(map(float, p.split(","))) for p in line.get("points").split()]
            x0, x1, y0, y1 = x0 + dx, x1 + dx, y0 + dy, y1 + dy
            m = boxes[marker]
            # straight, level with the marker's one port (at its middle)
            assert y0 == pytest.approx(y1) == pytest.approx(m[1] + m[3] / 2, abs=0.02), gid
            if side == "in":  # from the box's left border to the Inport marker's left edge
                assert (x0, x1) == (pytest.approx(box[0], abs=0.02), pytest.approx(m[0], abs=0.02))
            else:
                assert (x0, x1) == (pytest.approx(m[0] + m[2], abs=0.02), pytest.approx(box[0] + box[2], abs=0.02))
    # and the wire outside arrives level with it
    pts = shown.wires["wire-e.y--ctl.err"]
    line = shown.groups["in-ctl.err"].find(f"{NS}polyline")
    assert pts[-1][1] == pytest.approx(float(line.get("points").split()[0].split(",")[1]))


def _with_delay():
    """A subsystem whose output is its UnitDelay's (no feedthrough) and holds a subsystem."""
    inner = DiagramBuilder(0.1, name="inner")
    inner.add("u", Inport())
    inner.add("g", Gain(K=2.0))
    inner.add("y", Outport())
    inner.connect("u.y", "g.u")
    inner.connect("g.y", "y.u")
    mid = DiagramBuilder(0.1, name="mid")
    mid.add("u", Inport())
    mid.add("k", inner.build())
    mid.add("z", UnitDelay())
    mid.add("y", Outport())
    mid.connect("u.y", "k.u")
    mid.connect("k.y", "z.u")
    mid.connect("z.y", "y.u")
    top = DiagramBuilder(0.1, name="top")
    top.add("r", Constant(value=[1.0]))
    top.add("s", Sum(signs="+-"))
    top.add("m", mid.build())
    top.connect("r.y", "s.u1")
    top.connect("s.y", "m.u")
    top.connect("m.y", "s.u2")
    return top.build()


def test_diagrams_built_in_python_keep_their_nesting_and_a_delayed_output_closes_the_loop():
    d = _with_delay()
    for depth in (0, 1, None):
        shown = read(drawing(d, depth).svg())
        blocks, ports, wires = expected(d, depth)
        assert {g for g in shown.groups if g.startswith("block-")} == blocks, depth
        assert set(shown.wires) == wires, depth
        # m.y is its UnitDelay's output: the wire back to the Sum is the loop's feedback
        feedback = {gid for gid, g in shown.groups.items() if "feedback" in (g.get("class") or "").split()}
        assert feedback == {"wire-m.y--s.u2"}, depth
    assert "block-m/k/g" in read(drawing(d, None).svg()).groups  # the included Diagram's own nesting


def test_a_wire_past_a_subsystems_ports_ends_on_its_box_at_a_port_named_by_the_inner_path():
    inner = DiagramBuilder(0.1, name="inner")
    inner.add("u", Inport())
    inner.add("g", Gain(K=2.0))
    inner.add("y", Outport())
    inner.connect("u.y", "g.u")
    inner.connect("g.y", "y.u")
    top = DiagramBuilder(0.1, name="top")
    top.add("r", Constant(value=[1.0]))
    top.add("m", inner.build())
    top.add("h", Gain(K=3.0))
    top.add("h2", Gain(K=3.0))
    top.connect("r.y", "m.u")
    top.connect("m.y", "h.u")
    top.connect("m/g.y", "h2.u")  # straight from the block inside
    d = top.build()
    for depth in (0, 1):
        shown = read(drawing(d, depth).svg())
        assert texts(shown.groups["out-m.g.y"]) == ["g.y"]
        assert shown.wires["wire-m.g.y--h2.u"][0][0] == pytest.approx(sum(shown.boxes["block-m"][::2]), abs=0.02)


def test_the_cli_draws_the_same_bytes_in_a_fresh_process_and_depth_0_by_default(tmp_path, capsys):
    from blocks.cli import main

    out = tmp_path / "loop1.svg"
    # another hash seed than this process's (random unless set): set and dict orders differ
    seed = "1" if os.environ.get("PYTHONHASHSEED") != "1" else "2"
    proc = subprocess.run([sys.executable, "-m", "blocks", "draw", str(LOOP), "--depth", "1", "-o", str(out)],
                          capture_output=True, text=True, env=dict(os.environ, PYTHONHASHSEED=seed), timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"wrote {out}"
    d = load_diagram(LOOP)
    assert out.read_text() == drawing(d, 1).svg()
    assert main(["draw", str(LOOP), "-o", str(tmp_path / "loop.svg")]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {tmp_path / 'loop.svg'}"
    default = (tmp_path / "loop.svg").read_text()
    assert default == drawing(d, 0).svg() != out.read_text()
    assert 'id="block-ctl/p"' in out.read_text() and 'id="block-ctl/p"' not in default


def test_the_drawing_guides_picture_is_the_loop_drawn_at_depth_1():
    picture = ROOT / "docs" / "images" / "pi_loop_depth1.svg"
    assert picture.read_text() == drawing(load_diagram(LOOP), 1).svg(), \
        "redraw it: blocks draw examples/subsystems/loop.yaml --depth 1 -o docs/images/pi_loop_depth1.svg"
    assert "../images/pi_loop_depth1.svg" in (ROOT / "docs" / "guide" / "drawing.md").read_text()


def test_the_loops_wires_at_depth_1_are_those_its_two_files_write():
    """Read off examples/subsystems/loop.yaml and lib/controller.yaml, not the diagram."""
    shown = read(drawing(load_diagram(LOOP), 1).svg())
    top = ["ref.y--err.u1", "plant.y--err.u2", "err.y--ctl.e", "ctl.u--plant.u"]
    inside = ["e.y--p.u", "e.y--ki.u", "ki.y--i.u", "p.y--s.u1", "i.y--s.u2", "s.y--u.u"]
    inside = ["--".join(f"ctl/{end}" for end in w.split("--")) for w in inside]
    assert set(shown.wires) == {f"wire-{w}" for w in top + inside}
    assert {g for g in shown.groups if g.startswith("block-")} == {
        f"block-{b}" for b in ("ref", "err", "ctl", "plant", "ctl/e", "ctl/p", "ctl/ki", "ctl/i", "ctl/s", "ctl/u")}
    assert [texts(shown.groups[f"block-ctl/{m}"])[:2] for m in ("e", "u")] == [["e", "Inport"], ["u", "Outport"]]
