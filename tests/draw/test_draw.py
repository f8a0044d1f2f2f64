"""`blocks draw`: every diagram of diagrams/ drawn, and what the drawing must show."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from blocks.cli import main
from blocks.draw import drawing
from blocks.draw.model import Box, Link, Pin, Sheet, from_diagram
from blocks.io import diagram_from_text, load_diagram
from svgread import NS, overlap, read, segment_enters, texts

ROOT = Path(__file__).resolve().parents[2]
DIAGRAMS = ROOT / "diagrams"
LOOP = ROOT / "tests" / "diagrams" / "first_order_loop.yaml"
PAPER = [p for p in sorted(DIAGRAMS.glob("*.yaml")) if "type: FMU" not in p.read_text()]
# the same, as parameters: every shipped diagram but example_lqr is the study's
SHIPPED = [pytest.param(p, id=p.stem, marks=[] if p.name == "example_lqr.yaml" else [pytest.mark.study])
           for p in PAPER]


def every_diagram(shipped_fmu_sets):  # tests/conftest.py: FMUs built for the session
    out = [(p, []) for p in PAPER]
    out += [(DIAGRAMS / name, sets) for name, sets in sorted(shipped_fmu_sets.items())]
    return out


def test_draws_every_diagram_with_every_block_port_and_wire(tmp_path, shipped_fmu_sets, capsys):
    assert len(PAPER) >= 12  # the folder's files, less the FMU ones (drawn below with their FMUs)
    for path, sets in every_diagram(shipped_fmu_sets):
        out = tmp_path / f"{path.stem}.svg"
        argv = ["draw", str(path), "-o", str(out)] + [a for s in sets for a in ("--set", s)]
        assert main(argv) == 0, path
        assert capsys.readouterr().out.strip() == f"wrote {out}"
        shown = read(out.read_text())
        d = load_diagram(path, sets)
        assert set(shown.boxes) == {f"block-{b}" for b in d.blocks}, path
        for name, blk in d.blocks.items():
            g = shown.groups[f"block-{name}"]
            assert name in texts(g) and blk.type_label() in texts(g)
            for port in blk.inputs:
                assert texts(shown.groups[f"in-{name}.{port}"]) == [port]
            for port in blk.output_ports:
                assert texts(shown.groups[f"out-{name}.{port}"]) == [port]
        wanted = {f"wire-{w.src_block}.{w.src_port}--{w.dst_block}.{w.dst_port}" for w in d.wires}
        assert set(shown.wires) == wanted, path
        for w in d.wires:
            g = shown.groups[f"wire-{w.src_block}.{w.src_port}--{w.dst_block}.{w.dst_port}"]
            assert (g.get("data-src"), g.get("data-dst")) == (f"{w.src_block}.{w.src_port}",
                                                             f"{w.dst_block}.{w.dst_port}")


@pytest.mark.parametrize("path", SHIPPED)
def test_wires_run_port_to_port_and_never_through_a_box(path):
    shown = read(drawing(load_diagram(path)).svg())
    d = load_diagram(path)
    boxes = list(shown.boxes.items())
    for i, (a, ra) in enumerate(boxes):
        for b, rb in boxes[i + 1:]:
            assert not overlap(ra, rb), (a, b)
    for w in d.wires:
        pts = shown.wires[f"wire-{w.src_block}.{w.src_port}--{w.dst_block}.{w.dst_port}"]
        src, dst = shown.boxes[f"block-{w.src_block}"], shown.boxes[f"block-{w.dst_block}"]
        # from the source's right edge to the destination's left edge, at the ports' heights
        assert pts[0][0] == pytest.approx(src[0] + src[2], abs=0.02) and pts[-1][0] == pytest.approx(dst[0], abs=0.02)
        assert src[1] < pts[0][1] < src[1] + src[3] and dst[1] < pts[-1][1] < dst[1] + dst[3]
        for p, q in zip(pts, pts[1:]):
            assert p[0] == pytest.approx(q[0]) or p[1] == pytest.approx(q[1]), (w, p, q)  # orthogonal
            for name, box in shown.boxes.items():
                assert not segment_enters(p, q, box), (str(w), name)


@pytest.mark.study
def test_scheme_b_reads_like_figure_2():
    """Trajectory, then the error sums and the NN, the Sums adding φ to the desired
    trajectory, the computed-torque law, the plant; q, q̇ (and q̈ for ε̈) fed back from the
    plant to the controller and the error sums, routed back below the boxes. The plant's nine
    states are marked, as in the README's example."""
    d = load_diagram(DIAGRAMS / "scheme_b.yaml")
    shown = read(drawing(d).svg())
    x = {name[len("block-"):]: box[0] for name, box in shown.boxes.items()}
    assert x["traj"] < x["e_p"] == x["e_v"] == x["e_a"] < x["nn"] < x["r_p"] == x["r_v"] == x["r_a"] \
        < x["ct"] < x["plant"] < x["wrist"]
    lowest = max(box[1] + box[3] for box in shown.boxes.values())
    feedback = {gid for gid, g in shown.groups.items() if "feedback" in (g.get("class") or "")}
    assert feedback == {"wire-plant.q--ct.q", "wire-plant.q--e_p.u2", "wire-plant.qd--ct.qd",
                        "wire-plant.qd--e_v.u2", "wire-plant.qdd--e_a.u2"}
    for gid in feedback:
        ys = [y for _, y in shown.wires[gid]]
        assert max(ys) > lowest  # its lane is below every box
        assert shown.wires[gid][-1][0] < shown.wires[gid][0][0]  # it runs back, right to left
    # each lane is named by its signal
    for net in ("plant.q", "plant.qd", "plant.qdd"):
        assert net in texts(shown.groups[f"net-{net}"])
    assert "state [9]" in texts(shown.groups["block-plant"])  # the README's example


def test_fan_out_has_junction_dots_and_single_wires_none():
    shown = read(drawing(diagram_from_text(
        "T: 0.01\nblocks:\n  c: {type: Constant, params: {value: 1.0}}\n  a: {type: Gain, params: {K: 2.0}}\n"
        "  b: {type: Gain, params: {K: 3.0}}\n  z: {type: UnitDelay}\n  s: {type: Sum, params: {signs: '+++'}}\n"
        "wires:\n  - c.y -> a.u, b.u, z.u\n  - a.y -> s.u1\n  - b.y -> s.u2\n  - z.y -> s.u3\n")).svg())
    # c.y feeds a, b and z: its wires branch
    assert len(list(shown.groups["net-c.y"].iter(f"{NS}circle"))) >= 2
    # a.y has one wire: no junction anywhere on it
    assert "net-a.y" not in shown.groups or not list(shown.groups["net-a.y"].iter(f"{NS}circle"))


def test_state_and_rate_are_marked():
    d = load_diagram(LOOP, ["y.every=4"])
    shown = read(drawing(d).svg())
    for name, blk in d.blocks.items():
        g = shown.groups[f"block-{name}"]
        classes = g.get("class").split()
        size = sum(d.widths[f"{name}.{s}"] for s in blk.states)
        assert ("stateful" in classes) == (size > 0), name
        assert (f"state [{size}]" in texts(g)) == (size > 0), name
        assert ("multirate" in classes) == (name == "y"), name
    assert "state [2]" in texts(shown.groups["block-y"])  # the integral of a 2-wide signal
    integral = shown.groups["block-y"]
    assert "every 4, 0.04 s" in texts(integral)
    assert integral.find(f"{NS}rect").get("stroke-dasharray")


def test_two_runs_in_fresh_processes_write_the_same_bytes(tmp_path):
    files = []
    for seed in ("1", "2"):
        out = tmp_path / f"b{seed}.svg"
        env = dict(os.environ, PYTHONHASHSEED=seed)
        proc = subprocess.run([sys.executable, "-m", "blocks", "draw", str(DIAGRAMS / "example_lqr.yaml"),
                               "-o", str(out)], capture_output=True, text=True, env=env, timeout=120)
        assert proc.returncode == 0, proc.stderr
        files.append(out.read_bytes())
    assert files[0] == files[1]


def test_png_and_pdf_show_the_same_drawing(tmp_path):
    """matplotlib draws the scene the SVG is written from: the PNG is the SVG's size at 2 px
    per pt, with a box's border dark where the SVG puts it."""
    import numpy as np
    from PIL import Image

    dr = drawing(load_diagram(DIAGRAMS / "example_lqr.yaml"))
    png, pdf = dr.save(tmp_path / "d.png"), dr.save(tmp_path / "d.pdf")
    assert pdf.read_bytes().startswith(b"%PDF")
    image = np.asarray(Image.open(png).convert("L"), dtype=float)
    w, h = dr.size
    assert image.shape == (round(2 * h), round(2 * w))
    for gid, (x, y, bw, bh) in read(dr.svg()).boxes.items():
        top = image[round(2 * y) - 1:round(2 * y) + 2, round(2 * (x + bw / 2))]
        inside = image[round(2 * (y + 4)), round(2 * (x + 4))]
        assert top.min() < 100 and inside > 200, gid


def test_a_nested_sheet_is_drawn_inside_its_box():
    inner = Sheet("inner", {"g": Box("g", "Gain", (Pin("u", 1),), (Pin("y", 1),)),
                            "h": Box("h", "Gain", (Pin("u", 1),), (Pin("y", 1),))},
                  (Link("g", "y", "h", "u", 1),))
    outer = Sheet("outer", {"src": Box("src", "Constant", (), (Pin("y", 1),)),
                            "sub": Box("sub", "Subsystem", (Pin("u", 1),), (Pin("y", 1),), inner=inner),
                            "dst": Box("dst", "Gain", (Pin("u", 1),), (Pin("y", 1),))},
                  (Link("src", "y", "sub", "u", 1), Link("sub", "y", "dst", "u", 1)))
    shown = read(drawing(outer).svg())
    assert {"block-src", "block-sub", "block-dst", "block-sub/g", "block-sub/h",
            "wire-sub/g.y--sub/h.u"} <= set(shown.groups)
    sheet = shown.groups["sheet-sub"]
    dx, dy = map(float, sheet.get("transform")[len("translate("):-1].split(","))
    sx, sy, sw, sh = shown.boxes["block-sub"]
    for name in ("block-sub/g", "block-sub/h"):
        x, y, w, h = shown.boxes[name]
        assert sx < x + dx and x + dx + w < sx + sw and sy < y + dy and y + dy + h < sy + sh
    assert not overlap(shown.boxes["block-sub"], shown.boxes["block-src"])


def test_depth_is_checked_and_accepted():
    d = load_diagram(DIAGRAMS / "example_lqr.yaml")
    # no subsystems: the same sheet at every depth (tests/draw/test_draw_subsystems.py has them)
    assert from_diagram(d, 0) == from_diagram(d) == from_diagram(d, 3) == from_diagram(d, None)
    with pytest.raises(ValueError, match="depth"):
        from_diagram(d, -1)


@pytest.mark.study
def test_reproduction_figures_1_to_3_are_the_schemes_drawn(tmp_path):
    from blocks.jung_hsia.experiments.figures import block_diagrams

    paths = block_diagrams(DIAGRAMS, tmp_path)
    assert [p.name for p in paths] == ["fig1.svg", "fig2.svg", "fig3.svg"]
    for path, scheme in zip(paths, ("scheme_a", "scheme_b", "scheme_c")):
        assert path.read_text() == drawing(load_diagram(DIAGRAMS / f"{scheme}.yaml")).svg()
