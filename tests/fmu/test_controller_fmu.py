"""Scheme B's controller as a diagram and an FMU of its own (diagrams/scheme_b_controller.yaml),
and the loop closed around it: in a diagram's FMU block, and with the plant FMU in two masters
outside blocks, fmpy's FMI calls and libcosim (examples/two_fmu_cosim.py). Every one against
``blocks run diagrams/scheme_b.yaml`` (the gates, fmpy validation and fmutool -check, are in
test_fmu_export.py's ALL)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from fmu_raw_calls import OK, Instance2, RawFMU

import blocks
from blocks.core import Simulator

pytestmark = pytest.mark.study

ROOT = Path(__file__).resolve().parents[2]
SCHEME_B = ROOT / "diagrams" / "scheme_b.yaml"
CONTROLLER = ROOT / "diagrams" / "scheme_b_controller.yaml"


@pytest.fixture(scope="module")
def example():
    """examples/two_fmu_cosim.py as a module (its masters)."""
    spec = importlib.util.spec_from_file_location("two_fmu_cosim", ROOT / "examples" / "two_fmu_cosim.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    return module


@pytest.fixture(scope="module")
def native(tmp_path_factory):
    """scheme_b's whole run, with the plant's q̈ recorded too (what the controller reads)."""
    folder = tmp_path_factory.mktemp("scheme_b")
    (folder / "scheme_b_qdd.yaml").write_text(f"extends: {SCHEME_B}\nrecord: [plant.qdd]\n")
    return Simulator(blocks.load_diagram(folder / "scheme_b_qdd.yaml"), engine="compiled").run(progress=False)


def test_the_controller_diagram_driven_by_the_loops_q_gives_its_torque_bit_for_bit(native):
    """Its blocks keep scheme_b's names, so the NN draws the same weights from the seed."""
    sim = Simulator(blocks.load_diagram(CONTROLLER), engine="compiled")
    for k in range(len(native.t)):
        for port, signal in (("q", "plant.q"), ("qd", "plant.qd"), ("qdd", "plant.qdd")):
            sim.set_input(port, native[signal][k, 0])
        sim.step()
    ran = sim.results()
    assert len(ran.t) == 1600
    for name in ("ct.tau", "nn.phi_p", "e_p.y"):
        np.testing.assert_array_equal(ran[name][:, 0], native[name][:, 0])


def test_scheme_b_unchanged_by_the_controller_file(native):
    """scheme_b.yaml's own run is what its pinned numbers are of: the controller file extends
    it, it does not change it (the run here has the same blocks and the same q as ever)."""
    plain = Simulator(blocks.load_diagram(SCHEME_B), engine="compiled").run(progress=False)
    np.testing.assert_array_equal(plain["plant.q"], native["plant.q"])
    assert list(blocks.load_diagram(SCHEME_B).blocks) == ["traj", "nn", "ct", "plant", "wrist", "e_p",
                                                          "e_v", "e_a", "r_p", "r_v", "r_a"]


@pytest.mark.parametrize("version", (2, 3))
def test_the_controller_as_an_fmu_block_closes_the_loop_as_scheme_b(controller_fmus, native, version):
    diagram = blocks.load_diagram(ROOT / "diagrams" / "scheme_b_controller_fmu.yaml",
                                  overrides=[f"ctl.path={controller_fmus[version]}"])
    ran = Simulator(diagram).run(progress=False)
    assert len(ran.t) == len(native.t) == 1600
    # measured: 0 (the FMU runs the engine's own kernels on the engine's numbers)
    np.testing.assert_allclose(ran["plant.q"][:, 0], native["plant.q"][:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ran["ctl.tau"][:, 0], native["ct.tau"][:, 0], rtol=0, atol=1e-9)
    assert np.abs(native["plant.q"][:, 0] - native["plant.q"][0, 0]).max() > 0.1  # it moved


@pytest.mark.parametrize("version", (2, 3))
def test_two_fmus_in_an_ordered_fmpy_master_equal_scheme_b(example, controller_fmus, plant_fmus,
                                                           native, version):
    q = example.fmpy_ordered(controller_fmus[version], plant_fmus[version], 1600)
    # measured 2.2e-16 rad: the plant FMU's C orders its sums differently from the native plant
    np.testing.assert_allclose(q, native["plant.q"][:, 0], rtol=0, atol=1e-9)


def test_two_fmus_in_libcosim_stepped_in_order_equal_scheme_b(example, controller_delayed_fmus,
                                                              plant_fmus, native):
    q = example.libcosim_ordered(controller_delayed_fmus[2], plant_fmus[2], 1600)
    np.testing.assert_allclose(q, native["plant.q"][:, 0], rtol=0, atol=1e-9)  # measured 2.2e-15


@pytest.mark.parametrize("delayed", (False, True))
def test_libcosims_jacobi_master_gives_the_plant_a_stale_torque_and_the_loop_breaks(
        example, controller_fmus, controller_delayed_fmus, plant_fmus, native, documentation,
        delayed):
    """One execution, the FMUs connected to each other: its inputs come from the step before, so
    the torque the plant gets is not the one of its q; the controller's error leaves its limit."""
    controller = (controller_delayed_fmus if delayed else controller_fmus)[2]
    q, failed = example.libcosim_jacobi(controller, plant_fmus[2], 100)
    assert failed == pytest.approx(0.16 if delayed else 0.13)
    assert ("its step from t = 0.13 s is a Discard (from 0.16 s with `--delay-outputs`"
            in " ".join(documentation.split()))  # docs/guide/fmu.md
    assert np.abs(q[-1] - native["plant.q"][len(q) - 1, 0]).max() > 1.0


def test_the_delayed_fmu_shows_each_ticks_outputs_one_step_late(controller_fmus, controller_delayed_fmus,
                                                                native, tmp_path):
    """Set q_k, step: the delayed FMU then shows tau_k, the undelayed one tau_k again after its
    inputs are set (direct feedthrough) and before the step; its model description says so."""
    from fmpy import read_model_description

    plain = Instance2(RawFMU(controller_fmus[2], tmp_path / "plain"))
    delayed = Instance2(RawFMU(controller_delayed_fmus[2], tmp_path / "delayed"))
    for fmu in (plain, delayed):
        fmu.initialise()
    for k in range(50):
        for fmu in (plain, delayed):
            for port, signal in (("q", "plant.q"), ("qd", "plant.qd"), ("qdd", "plant.qdd")):
                assert fmu.set(port, native[signal][k, 0]) == OK
        status, before = plain.get("tau")
        assert status == OK and plain.step(k * 0.005, 0.005) == OK
        assert delayed.step(k * 0.005, 0.005) == OK
        np.testing.assert_array_equal(before, native["ct.tau"][k, 0])
        np.testing.assert_array_equal(delayed.get("tau")[1], native["ct.tau"][k, 0])
    for fmu in (plain, delayed):
        fmu.free()
    unknowns = {2: read_model_description(str(controller_fmus[2])).outputs,
                "delayed": read_model_description(str(controller_delayed_fmus[2])).outputs}
    assert all(len(u.dependencies) == 9 for u in unknowns[2])  # q, q̇, q̈: 3 each
    assert all(len(u.dependencies) == 0 for u in unknowns["delayed"])


def test_the_example_prints_the_agreement_of_both_masters(example, controller_fmus,
                                                          controller_delayed_fmus, plant_fmus,
                                                          monkeypatch, capsys, tmp_path):
    """main() as a user runs it, on the session's FMUs (building them is export_fmus's job:
    the fixtures make them with the same calls)."""
    built = {False: (controller_fmus[2], plant_fmus[2]), True: (controller_delayed_fmus[2], plant_fmus[2])}
    monkeypatch.setattr(example, "export_fmus", lambda folder, fmi, delay_outputs=False: built[delay_outputs])
    diffs = example.main([str(tmp_path), "--steps", "300"])
    out = capsys.readouterr().out
    assert "fmpy, ordered master (FMI 2): max |dq| = " in out and "libcosim, two executions" in out
    assert set(diffs) == {"fmpy", "libcosim"} and max(diffs.values()) <= 1e-9


def test_the_controller_cut_out_of_a_diagram_that_includes_it_runs_as_inside(tmp_path):
    """scheme_b with its controller as a subsystem `ctl` (so its NN, ctl/nn, draws other weights
    than scheme_b's nn): the FMU of `--subsystem ctl`, fed the plant's q, q̇, q̈ of that
    diagram's run, gives its torque bit for bit."""
    from blocks.fmu.diagram import export_diagram_fmu

    (tmp_path / "closed.yaml").write_text(f"""name: closed
extends: {SCHEME_B}
remove: [traj, nn, ct, e_p, e_v, e_a, r_p, r_v, r_a]
blocks:
  ctl: {{type: Subsystem, params: {{diagram: {CONTROLLER}, K_P: 80.0}}}}
wires: [plant.q -> ctl.q, plant.qd -> ctl.qd, plant.qdd -> ctl.qdd, ctl.tau -> plant.tau,
        ctl.q_d -> plant.q_init, ctl.qd_d -> plant.qd_init]
record: [plant.qdd, ctl.tau]
""")
    diagram = blocks.load_diagram(tmp_path / "closed.yaml")
    assert diagram.blocks["ctl/ct"].K_P == 80.0  # the includer's parameter value
    steps = 200
    run = Simulator(diagram, engine="compiled").run(steps=steps, progress=False)
    path = export_diagram_fmu(diagram, tmp_path / "ctl.fmu", subsystem="ctl")
    fmu = Instance2(RawFMU(path, tmp_path / "x"))
    fmu.initialise()
    got = []
    for k in range(steps):
        for port, signal in (("q", "plant.q"), ("qd", "plant.qd"), ("qdd", "plant.qdd")):
            assert fmu.set(port, run[signal][k, 0]) == OK
        got.append(fmu.get("tau")[1])
        assert fmu.step(k * 0.005, 0.005) == OK
    fmu.free()
    tau = run[diagram.aliases["ctl.tau"]][:, 0]
    np.testing.assert_array_equal(np.array(got), tau)
    assert np.abs(tau).max() > 10.0


def test_tick_0_is_checked_at_the_first_step_from_the_inputs_set_for_it(controller_fmus, native, tmp_path):
    """Initialisation ends with the inputs at their start values (q = 0 rad: 3.2 rad off the
    trajectory, beyond the limit |ε| ≤ 2 rad); the first step checks tick 0 from the inputs set
    by then: left at 0 it is a Discard naming e_p.y, set to the plant's q(0) it is OK."""
    from fmu_raw_calls import DISCARD

    for set_q, expected in ((False, DISCARD), (True, OK)):
        fmu = Instance2(RawFMU(controller_fmus[2], tmp_path / f"x{set_q}"))
        fmu.initialise()
        if set_q:
            assert fmu.set("q", native["plant.q"][0, 0]) == OK
        assert fmu.step(0.0, 0.005) == expected, fmu.log
        if not set_q:
            assert any("the signal e_p.y is not finite or beyond its limit at t = 0 s" in m
                       for m in fmu.messages()), fmu.log
        fmu.free()
