"""`--subsystem PATH`: one subsystem of a diagram cut out (blocks.core.cut) and exported alone,
as C (a small C main feeding it inputs) and as an FMU, against the run of the diagram that
includes it, driven by the same inputs."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

import blocks
from blocks.codegen.build import compiler
from blocks.codegen.export_c import C_FLAGS, c_program
from blocks.core import DiagramError, Simulator
from blocks.core.cut import cut_subsystem

ROOT = Path(__file__).resolve().parents[2]
LOOP = ROOT / "examples" / "subsystems" / "loop.yaml"  # a PI controller `ctl` (input e, output u)

# a subsystem inside a subsystem, and two inputs of one subsystem driven by one signal
INNER = """params: {K: 1.0}
blocks:
  a: {type: Inport, params: {width: 2}}
  b: {type: Inport, params: {width: 2}}
  d: {type: Sum, params: {signs: "+-"}}
  g: {type: Gain, params: {K: $K}}
  i: {type: Integrator, params: {width: 2}}
  y: {type: Outport}
  z: {type: Outport}
wires: [a.y -> d.u1, b.y -> d.u2, d.y -> g.u, g.y -> i.u, i.y -> y.u, b.y -> z.u]
"""
OUTER = """params: {K: 1.0}
blocks:
  e: {type: Inport, params: {width: 2}}
  in: {type: Subsystem, params: {diagram: inner.yaml, K: $K}}
  y: {type: Outport}
  z: {type: Outport}
wires: [e.y -> in.a, in.y -> in.b, in.y -> y.u, in.z -> z.u]
"""
TOP = """name: nested
T: 0.01
duration: 1.0
blocks:
  r: {type: Step, params: {time: 0.05, after: [1.0, -2.0]}}
  c: {type: Constant, params: {value: [0.5, 0.25]}}
  s: {type: Sum, params: {signs: "++"}}
  out: {type: Subsystem, params: {diagram: outer.yaml, K: 3.0}}
  two: {type: Subsystem, params: {diagram: inner.yaml, K: 2.0}}
wires: [r.y -> s.u1, c.y -> s.u2, s.y -> out.e, c.y -> two.a, c.y -> two.b]
record: [s.y, out.y, out.z, out/in.y, c.y, two.y, two.z]
"""


@pytest.fixture()
def nested(tmp_path):
    for name, text in (("inner.yaml", INNER), ("outer.yaml", OUTER), ("top.yaml", TOP)):
        (tmp_path / name).write_text(text)
    return blocks.load_diagram(tmp_path / "top.yaml")


def _drive(diagram, inputs: dict[str, np.ndarray], outputs) -> dict[str, np.ndarray]:
    """The diagram's Python run (compiled engine) with its Inports set at every tick."""
    sim = Simulator(diagram, engine="compiled")
    steps = len(next(iter(inputs.values())))
    for k in range(steps):
        for name, values in inputs.items():
            sim.set_input(name, values[k])
        sim.step()
    res = sim.results()
    return {name: res[name][:, 0] for name in outputs}


def _includer(path: Path, tmp_path: Path, record: list[str]):
    """The including diagram's run with ``record`` added (extends: its record is kept)."""
    (tmp_path / "with_record.yaml").write_text(f"extends: {path}\nrecord: [{', '.join(record)}]\n")
    diagram = blocks.load_diagram(tmp_path / "with_record.yaml")
    return Simulator(diagram, engine="compiled").run(progress=False)


def _main_with_inputs(program) -> str:
    """A C main reading each tick's inputs from stdin, printing each tick's outputs."""
    p = program.name
    reads = "\n".join(f"        for (c = 0; c < {i.width}; ++c) if (scanf(\"%lf\", &m.signals[{i.offset} + c]) != 1) return 1;"
                      for i in program.inputs)
    prints = "\n".join(f"        for (c = 0; c < {o.width}; ++c) printf(\" %.17g\", m.signals[{o.offset} + c]);"
                       for o in program.outputs)
    return f"""#include <stdio.h>
#include "{p}.h"

int main(int argc, char **argv)
{{
    static {p}_model m;
    long k, c, steps = 0;
    {p}_init(&m);
    if (argc > 1) sscanf(argv[1], "%ld", &steps);
    for (k = 0; k < steps; ++k) {{
{reads}
        if ({p}_outputs(&m)) return 2;
{prints}
        printf("\\n");
        if ({p}_step(&m)) return 2;
    }}
    {p}_terminate(&m);
    return 0;
}}
"""


def test_the_c_of_a_subsystem_fed_its_inputs_equals_the_including_run_bit_for_bit(tmp_path):
    run = _includer(LOOP, tmp_path, ["err.y"])
    program = c_program(blocks.load_diagram(LOOP), subsystem="ctl")
    assert program.name == "ctl"
    assert [(i.name, i.width) for i in program.inputs] == [("e", 1)]
    assert [(o.name, o.width) for o in program.outputs] == [("u", 1)]
    folder = tmp_path / "c"
    program.write(folder)
    (folder / "main.c").write_text(_main_with_inputs(program))
    cmd = [*compiler(), *C_FLAGS, "-O2", "-ffp-contract=off", "-o", "run", "main.c", *program.units, "-lm"]
    built = subprocess.run(cmd, cwd=folder, capture_output=True, text=True)
    assert built.returncode == 0, built.stderr[:3000]
    e = run["err.y"][:, 0]
    feed = "\n".join(" ".join(repr(float(v)) for v in row) for row in e)
    out = subprocess.run([str(folder / "run"), str(len(e))], input=feed, capture_output=True,
                         text=True, check=True).stdout
    u = np.array([[float(v) for v in line.split()] for line in out.splitlines()])
    assert u.shape == (200, 1)
    np.testing.assert_array_equal(u, run["ctl/s.y"][:, 0])  # ctl.u is the Sum s inside
    assert np.abs(u).max() > 0.5  # the controller acted


def test_a_cut_runs_as_the_subsystem_inside_the_diagram(nested):
    """Nested (out/in, with the parameter K = 3 its includer gives) and a subsystem two whose
    inputs a and b one signal drives: the cut keeps them apart."""
    ran = Simulator(nested, engine="compiled").run(progress=False)

    def run(name):  # a recorded signal, by its subsystem port's name too ('out.y')
        return ran[nested.aliases.get(name, name)]

    outer = cut_subsystem(nested, "out")
    got = _drive(outer, {"e": run("s.y")[:, 0]}, ["y.y", "z.y"])
    np.testing.assert_array_equal(got["y.y"], run("out.y")[:, 0])
    np.testing.assert_array_equal(got["z.y"], run("out.z")[:, 0])
    inner = cut_subsystem(nested, "out/in")
    assert list(inner.blocks)[:2] == ["a", "b"] and inner.blocks["out/in/g"].K == 3.0
    got = _drive(inner, {"a": run("s.y")[:, 0], "b": run("out/in.y")[:, 0]}, ["y.y"])
    np.testing.assert_array_equal(got["y.y"], run("out/in.y")[:, 0])
    two = cut_subsystem(nested, "two/")
    steps = 40
    a, b = np.full((steps, 2), 1.0), np.full((steps, 2), 0.25)  # a − b ≠ 0, unlike in the diagram
    got = _drive(two, {"a": a, "b": b}, ["y.y", "z.y"])
    np.testing.assert_allclose(got["y.y"][-1], 2.0 * 0.75 * 0.01 * (steps - 1), rtol=1e-12)
    np.testing.assert_array_equal(got["z.y"], b)
    assert np.abs(run("two.y")).max() == 0.0  # in the diagram a = b: nothing integrates


def test_a_wrong_path_is_one_line_naming_the_subsystems(nested, tmp_path, capsys):
    from blocks.cli import main

    with pytest.raises(DiagramError, match=r"no subsystem 'out/x' in the diagram 'nested'; its "
                                           r"subsystems: out, out/in, two$"):
        cut_subsystem(nested, "out/x")
    with pytest.raises(DiagramError, match="the diagram 'first_order_loop' has no subsystems"):
        c_program(blocks.load_diagram(ROOT / "tests" / "diagrams" / "first_order_loop.yaml"),
                  subsystem="ctl")
    assert main(["export-c", str(LOOP), "--subsystem", "plant", "-o", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("blocks: error: --subsystem plant: no subsystem 'plant' in the diagram 'pi_loop'; "
                   "its subsystems: ctl")
    assert main(["export-fmu", "diagram", str(LOOP), "--subsystem", "nope", "-o",
                 str(tmp_path / "x.fmu")]) == 2
    assert "its subsystems: ctl" in capsys.readouterr().err and not (tmp_path / "x.fmu").exists()


def test_the_command_writes_the_subsystems_program(tmp_path, capsys):
    from blocks.cli import main

    assert main(["export-c", str(LOOP), "--subsystem", "ctl", "-o", str(tmp_path / "c")]) == 0
    header = (tmp_path / "c" / "ctl.h").read_text()
    assert "input e, 1 value" in header and "output u, 1 value" in header
    assert "ctl/p: Gain; K = 2." in header  # the includer's value of K ($gain)


def test_a_subsystem_of_a_diagram_built_in_python_is_cut_as_one_from_files():
    """Diagrams included as built Diagrams (DiagramBuilder.add): the cut of `s/k`, a subsystem
    flattened when `s` was built, still tells its inputs a and b apart (one signal drives both)."""
    from blocks.core import DiagramBuilder
    from blocks.library import Constant, Inport, Outport, Sum

    k = DiagramBuilder(T=0.01)
    for name, blk in (("a", Inport(width=1)), ("b", Inport(width=1)), ("d", Sum(signs="+-")),
                      ("y", Outport())):
        k.add(name, blk)
    for src, dst in (("a.y", "d.u1"), ("b.y", "d.u2"), ("d.y", "y.u")):
        k.connect(src, dst)
    s = DiagramBuilder(T=0.01)
    s.add("e", Inport(width=1))
    s.add("k", k.build())
    s.add("y", Outport())
    for src, dst in (("e.y", "k.a"), ("e.y", "k.b"), ("k.y", "y.u")):
        s.connect(src, dst)
    top = DiagramBuilder(T=0.01, name="top")
    top.add("c", Constant(value=[2.0]))
    top.add("s", s.build())
    top.connect("c.y", "s.e")
    diagram = top.build()
    cut = cut_subsystem(diagram, "s/k")
    got = _drive(cut, {"a": np.full((3, 1), 5.0), "b": np.full((3, 1), 1.5)}, ["y.y"])
    np.testing.assert_array_equal(got["y.y"], np.full((3, 1), 3.5))
