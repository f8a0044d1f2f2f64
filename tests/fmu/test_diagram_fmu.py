"""`blocks export-fmu diagram`: a compiled diagram's C program as a co-simulation FMU, against
the native run of the same diagram (the gates, fmpy validation and fmutool -check, are in
test_fmu_export.py's ALL)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmu_raw_calls import DISCARD, ERROR, OK, Instance2, Instance3, RawFMU

import blocks
from blocks.core import DiagramBuilder, DivergenceError, Simulator
from blocks.fmu.diagram import export_diagram_fmu, fmu_unit

ROOT = Path(__file__).resolve().parents[2]
# the toolkit tests' diagrams (not imported from conftest: another folder's conftest may be the
# module of that name when tests of several folders are collected together)
DIAGRAMS = ROOT / "tests" / "diagrams"
LOOP, INPORT = DIAGRAMS / "first_order_loop.yaml", DIAGRAMS / "inport_loop.yaml"
INSTANCE = {2: Instance2, 3: Instance3}


def _native(diagram, steps=None):
    sim = Simulator(diagram, engine="compiled")
    return sim.run(steps=steps, progress=False)


def _fmpy(path, diagram, n):
    """fmpy's run of the FMU over n ticks, at step T, outputs at every tick (t = 0 too)."""
    return simulate_fmu(str(path), stop_time=(n - 1) * diagram.T, step_size=diagram.T,
                        output_interval=diagram.T)


def _column(result, name, i, version):
    return result[f"{name}[{i + 1}]"] if version == 2 else result[name][:, i]


@pytest.mark.parametrize("version", (2, 3))
def test_a_loop_of_library_blocks_equals_its_native_run_bit_for_bit(loop_fmus, version):
    diagram = blocks.load_diagram(LOOP)
    native = _native(diagram)
    result = _fmpy(loop_fmus[version], diagram, len(native.t))
    assert len(result) == len(native.t) == 200
    for name in ("e.y", "y.y"):
        for i in range(2):
            np.testing.assert_array_equal(_column(result, name, i, version), native[name][:, 0, i])


@pytest.mark.parametrize("version", (2, 3))
def test_a_hybrid_loop_integrated_by_rk4_equals_its_native_run_bit_for_bit(hybrid_fmus, version):
    """diagrams/sampled_data.yaml with rk4: the FMU integrates the continuous plant between
    ticks with the compiled engine's own rk4 kernel."""
    diagram = blocks.load_diagram(ROOT / "diagrams" / "sampled_data.yaml",
                                  overrides=["solver.method=rk4"])
    native = _native(diagram)
    assert native.meta["tick_loop"] == "native"
    result = _fmpy(hybrid_fmus[version], diagram, len(native.t))
    assert len(result) == len(native.t) == 200
    for name in ("ref.y", "controller.y", "plant.y"):  # scalars: no [1] in FMI 2
        np.testing.assert_array_equal(result[name], native[name][:, 0, 0])
    assert np.abs(native["plant.y"]).max() > 0.5  # the plant moved


@pytest.mark.parametrize("version", (2, 3))
def test_variables_are_named_after_their_signals(loop_fmus, inport_fmus, version):
    names = [v.name for v in read_model_description(str(inport_fmus[version])).modelVariables]
    if version == 2:
        assert names == ["r[1]", "r[2]", "e.y[1]", "e.y[2]", "y.y[1]", "y.y[2]"]
    else:
        assert names == ["time", "r", "e.y", "y.y"]
    md = read_model_description(str(inport_fmus[version]))
    r = next(v for v in md.modelVariables if v.name in ("r", "r[1]"))
    assert r.causality == "input" and float(r.start if version == 2 else r.start.split()[0]) == 0.5
    assert md.coSimulation.canHandleVariableCommunicationStepSize in (False, None)
    assert md.defaultExperiment.stepSize == "0.01"


@pytest.mark.parametrize("version", (2, 3))
def test_inputs_drive_the_diagram_as_set_input_does(inport_fmus, version, tmp_path):
    diagram = blocks.load_diagram(INPORT)
    reference = np.array([[np.sin(0.3 * k), 0.2 * k] for k in range(60)])
    sim = Simulator(diagram, engine="compiled")
    for k in range(60):
        sim.set_input("r", reference[k])
        sim.step()
    native = sim.results()
    fmu = INSTANCE[version](RawFMU(inport_fmus[version], tmp_path / "x"))
    fmu.initialise()
    got = []
    for k in range(60):
        assert fmu.set("r", reference[k]) == OK
        status, y = fmu.get("y.y")
        status_e, e = fmu.get("e.y")
        assert status == status_e == OK
        got.append(e + y)  # outputs of tick k, from r[k]: e = r - y feeds through
        assert fmu.step(k * diagram.T, diagram.T) == OK, fmu.log
    np.testing.assert_array_equal(np.array(got), np.hstack([native["e.y"][:, 0], native["y.y"][:, 0]]))
    fmu.free()


@pytest.mark.parametrize("version", (2, 3))
def test_a_step_of_whole_samples_runs_them_and_another_is_an_error(loop_fmus, version, tmp_path):
    diagram = blocks.load_diagram(LOOP)
    native = _native(diagram)
    fmu = INSTANCE[version](RawFMU(loop_fmus[version], tmp_path / "x"))
    fmu.initialise()
    assert fmu.step(0.0, 0.05) == OK  # five ticks in one step
    np.testing.assert_array_equal(fmu.get("y.y")[1], native["y.y"][5, 0])
    assert fmu.step(0.05, 0.015) == ERROR
    assert any("not a whole number of samples" in m for m in fmu.messages())
    fmu.free()


@pytest.mark.parametrize("version", (2, 3))
def test_divergence_is_a_discard_naming_the_signal(version, tmp_path):
    diagram = blocks.load_diagram(LOOP, overrides=["k.K=300.0"])
    with pytest.raises(DivergenceError):
        _native(diagram)  # e.y leaves its limit at tick 7
    path = export_diagram_fmu(diagram, tmp_path / "d.fmu", fmi_version=version)
    fmu = INSTANCE[version](RawFMU(path, tmp_path / "x"))
    fmu.initialise()
    assert fmu.step(0.0, 0.1) == DISCARD
    assert any("the signal e.y is not finite or beyond its limit at t = 0.07" in m
               for m in fmu.messages()), fmu.log
    assert fmu.last_successful_time()[1] == pytest.approx(0.07)
    fmu.free()


@pytest.mark.parametrize("version", (2, 3))
def test_the_fmu_state_restores_the_run(inport_fmus, version, tmp_path):
    fmu = INSTANCE[version](RawFMU(inport_fmus[version], tmp_path / "x"))
    fmu.initialise()
    T = 0.01
    for k in range(5):
        fmu.set("r", [1.0 + k, -k])
        assert fmu.step(k * T, T) == OK
    saved = fmu.get_state()
    blob = fmu.serialize(saved)

    def rest():
        out = []
        for k in range(5, 10):
            fmu.set("r", [0.5 * k, 1.0])
            assert fmu.step(k * T, T) == OK
            out.append(fmu.get("y.y")[1] + fmu.get("e.y")[1])
        return out

    first = rest()
    assert fmu.set_state(saved) == OK
    assert rest() == first
    status, restored = fmu.deserialize(blob)
    assert status == OK and fmu.set_state(restored) == OK
    assert rest() == first
    fmu.free()


def test_units_known_to_fmi_are_kept():
    assert fmu_unit("rad") == "rad" and fmu_unit("rad/s²") == "rad/s2" and fmu_unit("N·m") == "N.m"
    assert fmu_unit("") == "1" and fmu_unit("furlong") is None


def test_the_command_builds_the_fmu(tmp_path, capsys):
    from blocks.cli import main

    out = tmp_path / "loop.fmu"
    assert main(["export-fmu", "diagram", str(LOOP), "--fmi", "3", "-o", str(out)]) == 0
    assert read_model_description(str(out)).fmiVersion == "3.0"
    assert main(["export-fmu", "diagram", str(ROOT / "diagrams" / "example_lqr.yaml"), "-o",
                 str(tmp_path / "x.fmu")]) == 2
    assert "no C form for blocks ref (Step)" in capsys.readouterr().err


# ------------------------------------------------------------------ the whole Scheme B loop
@pytest.mark.study
@pytest.mark.parametrize("version", (2, 3))
def test_the_closed_loop_fmu_equals_the_native_run(closed_loop_fmus, version):
    diagram = blocks.load_diagram(ROOT / "diagrams" / "scheme_b.yaml")
    native = _native(diagram)
    result = _fmpy(closed_loop_fmus[version], diagram, len(native.t))
    assert len(result) == len(native.t) == 1600
    for name in ("plant.q", "plant.qd", "ct.tau", "nn.phi_p", "wrist.x"):
        got = np.column_stack([_column(result, name, i, version) for i in range(3)])
        np.testing.assert_allclose(got, native[name][:, 0], rtol=0, atol=1e-12)


@pytest.mark.study
def test_the_closed_loop_fmu_in_an_fmu_block_equals_the_native_run(closed_loop_fmus):
    from blocks.fmu.block import FMU

    scheme_b = blocks.load_diagram(ROOT / "diagrams" / "scheme_b.yaml")
    native = _native(scheme_b)
    b = DiagramBuilder(T=scheme_b.T)
    b.add("loop", FMU(path=str(closed_loop_fmus[2])))
    b.record("loop.plant_q", "loop.ct_tau")
    ran = Simulator(b.build()).run(steps=len(native.t), progress=False)
    np.testing.assert_allclose(ran["loop.plant_q"][:, 0], native["plant.q"][:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ran["loop.ct_tau"][:, 0], native["ct.tau"][:, 0], rtol=0, atol=1e-12)


@pytest.mark.study
def test_the_nn_weights_are_in_the_fmu_state(closed_loop_fmus, tmp_path):
    """A saved state taken mid-run, restored after the NN learned on, gives the same run again:
    the weights (and every other state) are in it."""
    fmu = Instance2(RawFMU(closed_loop_fmus[2], tmp_path / "x"))
    fmu.initialise()
    T = 0.005
    assert fmu.step(0.0, 200 * T) == OK
    saved = fmu.serialize(fmu.get_state())
    assert fmu.step(200 * T, 200 * T) == OK
    first = fmu.get("ct.tau")[1]
    status, state = fmu.deserialize(saved)
    assert status == OK and fmu.set_state(state) == OK
    assert fmu.get("ct.tau")[1] != first  # back at tick 200
    assert fmu.step(200 * T, 200 * T) == OK
    assert fmu.get("ct.tau")[1] == first
    fmu.free()


@pytest.mark.study
def test_the_readme_example_runs_as_written_and_ends_where_the_native_run_does(tmp_path):
    """The FMU guide (docs/guide/fmu.md), 'A diagram as C or as an FMU': its three commands, from a folder of their own
    (the diagram's path made absolute), and the last line's q against the native run."""
    import os
    import re
    import subprocess
    import sys

    text = (ROOT / "docs" / "guide" / "fmu.md").read_text()
    section = text[text.index("## A diagram as C or as an FMU"):]
    block = section[section.index("```bash\n") + 8:]
    lines = [line for line in block[:block.index("```")].splitlines() if line.strip()]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    outputs = []
    for line in lines:
        command = re.sub(r"\s+#.*$", "", line).replace("diagrams/", f"{ROOT}/diagrams/")
        command = command.replace("blocks ", f"{sys.executable} -m blocks ", 1) \
            if command.startswith("blocks ") else command.replace("python3 ", f"{sys.executable} ", 1)
        proc = subprocess.run(command, shell=True, cwd=tmp_path, env=env, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        outputs.append(proc.stdout)
    assert (tmp_path / "scheme_b_c" / "scheme_b.h").exists() and (tmp_path / "scheme_b.fmu").exists()
    q = np.array([float(v) for v in outputs[-1].strip().strip("[]").split()])
    native = _native(blocks.load_diagram(ROOT / "diagrams" / "scheme_b.yaml"))
    np.testing.assert_allclose(q, native["plant.q"][-1, 0], rtol=0, atol=1e-8)  # 8 decimals printed


def test_two_variables_with_one_c_name_are_a_one_line_error(tmp_path, capsys):
    from blocks.cli import main

    (tmp_path / "controller.yaml").write_text(
        "blocks:\n  e: {type: Inport, params: {width: 1}}\n  i: {type: Integrator}\n"
        "  u: {type: Outport}\nwires: [e.y -> i.u, i.y -> u.u]\n")
    (tmp_path / "top.yaml").write_text(
        "name: pi_loop\nT: 0.01\nblocks:\n  ref: {type: Constant, params: {value: [1.0]}}\n"
        "  ctl: {type: Subsystem, params: {diagram: controller.yaml}}\n"
        "  ctl_i: {type: Gain, params: {K: 1.0}}\n  plant: {type: UnitDelay}\n"
        "wires: [ref.y -> ctl.e, ctl.u -> plant.u, plant.y -> ctl_i.u]\n"
        "record: [plant.y, ctl/i.y, ctl_i.y]\n")
    assert main(["export-fmu", "diagram", str(tmp_path / "top.yaml"), "-o",
                 str(tmp_path / "x.fmu")]) == 2
    err = capsys.readouterr().err.strip()
    assert "'ctl/i.y' and 'ctl_i.y'" in err and "\n" not in err
    assert not (tmp_path / "x.fmu").exists()


def test_two_variables_with_one_fmu_slot_name_are_a_one_line_error(tmp_path, capsys):
    """'_a.y' and 'a.y' have distinct export-c macros but one SLOT_a_y in the FMU's C."""
    from blocks.cli import main

    (tmp_path / "us.yaml").write_text(
        "name: us\nT: 0.01\nblocks:\n  _a: {type: Constant, params: {value: [1.0]}}\n"
        "  a: {type: Constant, params: {value: [2.0]}}\nrecord: [_a.y, a.y]\n")
    assert main(["export-fmu", "diagram", str(tmp_path / "us.yaml"), "-o",
                 str(tmp_path / "x.fmu")]) == 2
    err = capsys.readouterr().err.strip()
    assert "'_a.y' and 'a.y'" in err and "SLOT_a_y" in err and "\n" not in err


# ------------------------------------------------------------------ one subsystem alone
SUBSYSTEM_LOOP = ROOT / "examples" / "subsystems" / "loop.yaml"  # its PI controller: ctl


@pytest.mark.parametrize("version", (2, 3))
def test_a_subsystems_fmu_fed_its_inputs_equals_the_including_run_bit_for_bit(version, tmp_path):
    from blocks.cli import main

    path = tmp_path / f"ctl{version}.fmu"
    assert main(["export-fmu", "diagram", str(SUBSYSTEM_LOOP), "--subsystem", "ctl", "--fmi",
                 str(version), "-o", str(path)]) == 0
    names = [v.name for v in read_model_description(str(path)).modelVariables]
    assert names == (["e", "u"] if version == 2 else ["time", "e", "u"])
    (tmp_path / "rec.yaml").write_text(f"extends: {SUBSYSTEM_LOOP}\nrecord: [err.y]\n")
    run = _native(blocks.load_diagram(tmp_path / "rec.yaml"))
    fmu = INSTANCE[version](RawFMU(path, tmp_path / "x"))
    fmu.initialise()
    got = []
    for k, e in enumerate(run["err.y"][:, 0]):
        assert fmu.set("e", e) == OK
        got.append(fmu.get("u")[1])
        assert fmu.step(k * 0.01, 0.01) == OK
    fmu.free()
    np.testing.assert_array_equal(np.array(got), run["ctl/s.y"][:, 0])  # ctl.u: its Sum s


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("read_first", (False, True), ids=("step", "read-then-step"))
def test_a_tick_beyond_its_limit_is_the_discard_of_its_own_step_read_or_not(version, read_first, tmp_path):
    """A master that reads the outputs after setting the inputs (fmpy's ordered master) gets
    the Discard at the tick that left its limit, as one that only steps does."""
    file = tmp_path / "lim.yaml"
    file.write_text("name: lim\nT: 0.1\nblocks:\n  i: {type: Inport, params: {width: 1}}\n"
                    "  g: {type: Gain, params: {K: 2.0}}\n  y: {type: Outport}\n"
                    "wires:\n  - i.y -> g.u\n  - g.y -> y.u\nlimits: {g.y: 10.0}\n")
    path = export_diagram_fmu(blocks.load_diagram(file), tmp_path / "lim.fmu", fmi_version=version)
    fmu = INSTANCE[version](RawFMU(path, tmp_path / "x"))
    fmu.initialise()
    statuses = []
    for k, value in enumerate((1.0, 100.0)):
        assert fmu.set("i", [value]) == OK
        if read_first:
            assert fmu.get("y")[1][0] == 2.0 * value
        statuses.append(fmu.step(k * 0.1, 0.1))
    assert statuses == [OK, DISCARD], fmu.log
    assert any("the signal g.y is not finite or beyond its limit at t = 0.1" in m for m in fmu.messages()), fmu.log
    assert fmu.last_successful_time()[1] == pytest.approx(0.1)
    fmu.free()
