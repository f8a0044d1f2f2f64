"""`blocks export-c`: a compiled diagram as a standalone C program (libc and libm only), built
with -std=c99 -pedantic and every warning an error, run from a small C main and compared with
the Python run of the same diagram (the compiled engine's)."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

import blocks
from blocks.codegen.build import compiler
from blocks.codegen.export_c import C_FLAGS, c_program, export_c
from blocks.core import DiagramError, DivergenceError, Simulator

ROOT = Path(__file__).resolve().parents[2]
LOOP = ROOT / "tests" / "diagrams" / "first_order_loop.yaml"  # library blocks only


def _main(program) -> str:
    """A C main printing every output at every tick (the diverging tick's too, as blocks
    records it), then how the run ended."""
    p = program.name
    prints = "\n".join(
        f'        for (c = 0; c < {o.width}; ++c) printf(" %.17g", m.signals[{o.offset} + c]);'
        for o in program.outputs)
    return f"""#include <stdio.h>
#include "{p}.h"

int main(int argc, char **argv)
{{
    static {p}_model m;
    long k, c, steps = 0;
    int bad = {p}_init(&m);
    if (argc > 1) sscanf(argv[1], "%ld", &steps);
    for (k = 0; k < steps; ++k) {{
        printf("%ld", m.tick);
{prints}
        printf("\\n");
        if (bad || k + 1 == steps) break;
        bad = {p}_step(&m);
    }}
    if (bad) printf("diverged %ld %s\\n", m.tick, {p}_signal_at(m.diverged));
    {p}_terminate(&m);
    return 0;
}}
"""


def build_and_run(program, folder: Path, steps: int) -> tuple[np.ndarray, str | None]:
    """Compile ``program`` with the test's main (C_FLAGS: pedantic C99, warnings are errors) and
    run it for ``steps`` ticks: (ticks × every output value, the divergence line or None)."""
    program.write(folder)
    (folder / "main.c").write_text(_main(program))
    exe = folder / "run"
    cmd = [*compiler(), *C_FLAGS, "-O2", "-ffp-contract=off", "-o", str(exe), "main.c",
           *program.units, "-lm"]
    proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[:3000]
    out = subprocess.run([str(exe), str(steps)], capture_output=True, text=True, check=True).stdout
    lines = out.splitlines()
    ended = lines.pop() if lines and lines[-1].startswith("diverged") else None
    rows = [[float(v) for v in line.split()] for line in lines]
    assert all(row[0] == k for k, row in enumerate(rows))  # the ticks in order
    return np.array([row[1:] for row in rows]), ended


def _python(diagram, steps: int) -> tuple[np.ndarray, str | None]:
    """The same outputs from the compiled engine's run, and its divergence message or None."""
    sim = Simulator(diagram, engine="compiled")
    try:
        res, error = sim.run(steps=steps, progress=False), None
    except DivergenceError as exc:
        res, error = exc.results, str(exc)
    names = [s for s in diagram.recorded]
    return np.hstack([res[n][:, 0, :] for n in names]), error


def test_toolkit_loop_equals_the_python_run_bit_for_bit(tmp_path):
    diagram = blocks.load_diagram(LOOP)
    program = c_program(diagram)
    assert program.units[0] == "first_order_loop.c" and "blocks_native_kernels.c" in program.units
    steps = program.steps
    assert steps == 200
    c_values, ended = build_and_run(program, tmp_path, steps)
    python, error = _python(diagram, steps)
    assert ended is None and error is None
    assert c_values.shape == python.shape == (200, 4)
    np.testing.assert_array_equal(c_values, python)


def test_a_multirate_loop_switches_phases_as_the_python_run(tmp_path):
    diagram = blocks.load_diagram(LOOP, overrides=["y.every=2", "k.every=3"])  # a cycle of 6 ticks
    program = c_program(diagram)
    assert "switch (m->tick % 6)" in program.files["first_order_loop.c"]
    c_values, ended = build_and_run(program, tmp_path, 200)
    python, error = _python(diagram, 200)
    assert ended is None and error is None
    np.testing.assert_array_equal(c_values, python)


def test_divergence_stops_at_the_same_tick_naming_the_signal(tmp_path):
    diagram = blocks.load_diagram(LOOP, overrides=["k.K=300.0"])
    c_values, ended = build_and_run(c_program(diagram), tmp_path, 50)
    python, error = _python(diagram, 50)
    assert error is not None and "e.y" in error
    assert len(c_values) == len(python) == 8  # e.y leaves its limit at tick 7
    np.testing.assert_array_equal(c_values, python)
    assert ended == "diverged 7 e.y"


def test_constants_are_static_data_and_the_header_documents_the_ports(tmp_path):
    program = c_program(blocks.load_diagram(LOOP))
    body, header = program.files["first_order_loop.c"], program.files["first_order_loop.h"]
    assert "static const long e_signs[2] = {\n    1, -1\n};" in body  # Sum's signs, read only
    assert "static const double k_k[1]" in body                    # the gain
    assert "FIRST_ORDER_LOOP_E_Y = 0: output e.y, 2 values" in header
    assert "#define FIRST_ORDER_LOOP_Y_X 8" in header              # a state's column
    assert "e.y: |value| <= 100" in header                          # the limit
    assert "k: Gain; K = 5." in header                              # a parameter


def test_a_block_without_c_is_one_error_naming_every_such_block():
    diagram = blocks.load_diagram(ROOT / "diagrams" / "example_lqr.yaml")  # Step, LTISystem
    with pytest.raises(DiagramError) as err:
        c_program(diagram)
    message = str(err.value)
    assert "\n" not in message
    assert "ref (Step)" in message and "plant (LTISystem)" in message
    assert "err" not in message.replace("error", "")  # the Sum has C


def test_export_c_writes_every_file(tmp_path):
    program = export_c(blocks.load_diagram(LOOP), tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(program.files)


@pytest.mark.study
def test_scheme_b_equals_the_python_run(tmp_path):
    diagram = blocks.load_diagram(ROOT / "diagrams" / "scheme_b.yaml")
    program = c_program(diagram)
    assert {"puma_batch.c", "nn_batch.c", "puma_dynamics.c"} <= set(program.units)
    steps = program.steps  # the whole run: 8 s at 5 ms
    c_values, ended = build_and_run(program, tmp_path, steps)
    python, error = _python(diagram, steps)
    assert ended is None and error is None and c_values.shape == python.shape
    np.testing.assert_allclose(c_values, python, rtol=0, atol=1e-12)
    # the NN's weights, drawn from the seed, are the state the program starts from
    start = program.start
    a, w = program.signals["nn.W1"]
    sim = Simulator(diagram, engine="compiled")
    np.testing.assert_array_equal(start[a:a + w], sim.view("nn.W1")[0])
    assert np.any(start[a:a + w] != 0)


def test_cli_writes_the_program_and_turns_errors_into_one_line(tmp_path, capsys):
    from blocks.cli import main

    assert main(["export-c", str(LOOP), "-o", str(tmp_path / "c")]) == 0
    assert (tmp_path / "c" / "first_order_loop.h").exists()
    assert main(["export-c", str(ROOT / "diagrams" / "example_lqr.yaml"), "-o",
                 str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("blocks: error: export-c: no C form for blocks ref (Step)")
    assert "\n" not in err


def test_an_inport_is_an_input_its_header_names(tmp_path):
    program = c_program(blocks.load_diagram(ROOT / "tests" / "diagrams" / "inport_loop.yaml"))
    (port,) = program.inputs
    assert (port.name, port.width) == ("r", 2)
    header = program.files["inport_loop.h"]
    assert f"INPORT_LOOP_R = {port.offset}: input r, 2 values" in header
    assert f"#define INPORT_LOOP_R {port.offset}" in header
    np.testing.assert_array_equal(program.start[port.offset:port.offset + 2], [0.5, 0.0])


def test_blocks_named_as_c_keywords_get_identifiers_of_their_own(tmp_path):
    from blocks.core import DiagramBuilder
    from blocks.library import Constant, Gain, Integrator, Sum

    b = DiagramBuilder(T=0.01)
    b.add("int", Constant(value=[1.0, 2.0]))
    b.add("for", Sum(signs="+-"))
    b.add("m", Gain(K=3.0))
    b.add("signals", Integrator(width=2))
    for wire in ("int.y -> for.u1", "signals.y -> for.u2", "for.y -> m.u", "m.y -> signals.u"):
        b.connect(*wire.split(" -> "))
    b.record("signals.y")
    diagram = b.build()
    program = c_program(diagram, "keywords")
    assert "m->jobs.for_." in program.files["keywords.c"]
    c_values, ended = build_and_run(program, tmp_path, 30)
    python, _ = _python(diagram, 30)
    np.testing.assert_array_equal(c_values, python)


def _described_configurations():
    """(name, block type, parameters) of every toolkit block type that describes its tick with
    operations, with its example parameters and the other configurations the agreement test
    drives (tests/core/test_implementations_agree.py), but those with one value per row."""
    import importlib.util

    from blocks import catalog
    from blocks.core import Block

    spec = importlib.util.spec_from_file_location(
        "implementations_agree", ROOT / "tests" / "core" / "test_implementations_agree.py")
    agree = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(agree)
    CONFIGURATIONS = agree.CONFIGURATIONS

    registry = catalog.registry()
    found = []
    for name in registry:
        cls = registry.get(name)
        if cls.tick_ops is Block.tick_ops or cls.__module__.startswith("blocks.jung_hsia."):
            continue
        for j, params in enumerate([{}, *CONFIGURATIONS.get(name, [])]):
            if "per_row" not in repr(params):
                found.append((f"{name}_{j}", cls, {**cls.example_params, **params}))
    return found


def test_every_block_with_operations_exports_and_runs_as_numpy_bit_for_bit(tmp_path):
    """All of them in one diagram, each block driven by Inports of random values every tick;
    the program's outputs and states after each tick against the Python run's."""
    from blocks.codegen.runner import _natives_of
    from blocks.core import DiagramBuilder
    from blocks.library import Inport

    b = DiagramBuilder(0.005)
    included, inputs = [], []
    for name, cls, params in _described_configurations():
        alone = DiagramBuilder(0.005)
        blk = alone.add("x", cls(**params))
        for port, spec in blk.inputs.items():
            alone.add(f"in_{port}", Inport(width=spec.width or 3))
            alone.connect(f"in_{port}.y", f"x.{port}")
        if _natives_of(Simulator(alone.build(), batch=1, engine="compiled").plan) is None:
            continue  # a configuration its operations do not cover
        blk = b.add(name, cls(**params))
        for port, spec in blk.inputs.items():
            b.add(f"{name}_in_{port}", Inport(width=spec.width or 3))
            b.connect(f"{name}_in_{port}.y", f"{name}.{port}")
            inputs.append(f"{name}_in_{port}")
        included.append(name)
    assert {n.rsplit("_", 1)[0] for n in included} >= {
        "Sum", "Gain", "UnitDelay", "Differencer", "Integrator", "Mux", "Saturation", "Product",
        "MinMax", "Abs", "Switch", "DeadZone", "Quantizer", "RateLimiter", "Lookup1D", "Clock",
        "Ramp", "Pulse", "SquareWave", "Table", "TransportDelay"}
    diagram = b.build()
    program = c_program(diagram, "every_block")
    sim = Simulator(diagram, engine="compiled")
    watched = [s for n in included for s in (*(f"{n}.{p}" for p in diagram.blocks[n].output_ports),
                                             *(f"{n}.{x}" for x in diagram.blocks[n].states))]
    rng = np.random.default_rng(3)
    ticks = 40
    values = {i: 0.5 * rng.standard_normal((ticks, sim.view(f"{i}.y").shape[1])) for i in inputs}
    python = []
    for k in range(ticks):
        for i in inputs:
            sim.set_input(i, values[i][k])
        sim.step()
        python.append(np.concatenate([sim.signal(s)[0] for s in watched]))
    ports = {p.name: p for p in program.inputs}
    tables = "\n".join(f"static const double in_{i}[{ticks}][{values[i].shape[1]}] = {{"
                       + ", ".join("{" + ", ".join(repr(float(v)) for v in row) + "}"
                                   for row in values[i]) + "};" for i in inputs)
    sets = "\n".join(f"        memcpy(m.signals + {ports[i].offset}, in_{i}[k], sizeof in_{i}[k]);"
                     for i in inputs)
    prints = "\n".join(f'        for (c = 0; c < {program.signals[s][1]}; ++c) printf(" %.17g", '
                       f'm.signals[{program.signals[s][0]} + c]);' for s in watched)
    (tmp_path / "main.c").write_text(f"""#include <stdio.h>
#include <string.h>
#include "every_block.h"
{tables}
int main(void)
{{
    static every_block_model m;
    long k, c;
    every_block_init(&m);
    for (k = 0; k < {ticks}; ++k) {{
{sets}
        every_block_outputs(&m);
        every_block_update(&m);
{prints}
        printf("\\n");
    }}
    return 0;
}}
""")
    program.write(tmp_path)
    cmd = [*compiler(), *C_FLAGS, "-O2", "-ffp-contract=off", "-o", "run", "main.c", *program.units, "-lm"]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[:3000]
    out = subprocess.run([str(tmp_path / "run")], capture_output=True, text=True, check=True).stdout
    got = np.array([[float(v) for v in line.split()] for line in out.splitlines()])
    np.testing.assert_array_equal(got, np.array(python))


CONTROLLER_YAML = """\
blocks:
  e: {type: Inport, params: {width: 1}}
  i: {type: Integrator}
  u: {type: Outport}
wires: [e.y -> i.u, i.y -> u.u]
"""

COLLIDING_YAML = """\
name: pi_loop
T: 0.01
blocks:
  ref:   {type: Constant, params: {value: [1.0]}}
  ctl:   {type: Subsystem, params: {diagram: controller.yaml}}
  ctl_i: {type: Gain, params: {K: 1.0}}
  plant: {type: UnitDelay}
wires: [ref.y -> ctl.e, ctl.u -> plant.u, plant.y -> ctl_i.u]
record: [plant.y, ctl/i.y, ctl_i.y]
"""


def colliding_diagram(folder: Path) -> Path:
    """A diagram whose signals ctl/i.y (in a subsystem) and ctl_i.y have one C name."""
    (folder / "controller.yaml").write_text(CONTROLLER_YAML)
    (folder / "top.yaml").write_text(COLLIDING_YAML)
    return folder / "top.yaml"


def test_two_signals_with_one_c_macro_are_refused_naming_both(tmp_path, capsys):
    from blocks.cli import main

    with pytest.raises(DiagramError, match=r"'ctl/i\.y' and 'ctl_i\.y'.*PI_LOOP_CTL_I_Y"):
        c_program(blocks.load_diagram(colliding_diagram(tmp_path)))
    assert main(["export-c", str(tmp_path / "top.yaml"), "-o", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip()
    assert "'ctl/i.y' and 'ctl_i.y'" in err and "\n" not in err
    assert not (tmp_path / "c").exists()


CONTINUOUS_YAML = """\
T: 0.01
blocks:
  u: {type: Inport, params: {width: 1}}
  p: {type: LTISystem, params: {num: [0.5], den: [0.1, 1.0], method: continuous}}
wires: [u.y -> p.u]
record: [p.y]
"""


@pytest.mark.parametrize("command", [["export-c"], ["export-fmu", "diagram"]])
def test_an_export_of_continuous_states_integrated_adaptively_says_why_not(tmp_path, capsys, command):
    from blocks.cli import main

    (tmp_path / "ct.yaml").write_text(CONTINUOUS_YAML)  # the default solver: RK45
    assert main([*command, str(tmp_path / "ct.yaml"), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "continuous states of p have no C form" in err and "block 'p'" in err
    assert "its solver is RK45" in err and "solver.method=rk4" in err and "\n" not in err
    assert not (tmp_path / "out").exists()
    out = tmp_path / ("ct.fmu" if command[0] == "export-fmu" else "c")
    assert main([*command, str(tmp_path / "ct.yaml"), "--set", "solver.method=rk4",
                 "-o", str(out)]) == 0  # fixed-step rk4: the program integrates
    assert out.exists()


def test_the_success_line_names_the_main_file_the_header_does(tmp_path, capsys):
    from blocks.cli import main

    assert main(["export-c", str(LOOP), "-o", str(tmp_path / "c")]) == 0
    line = capsys.readouterr().out.strip()
    assert " your_main.c " in line
    assert " your_main.c " in (tmp_path / "c" / "first_order_loop.h").read_text()
