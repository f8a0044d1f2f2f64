"""`blocks export-fmu diagram --kind me|both` of a hybrid diagram: the importer integrates the
continuous states (their derivatives from the compiled engine's C kernels at (t, x)), the
discrete ticks are time events every T. Checked in fmpy's model-exchange simulation (CVode,
rtol 1e-10) against the native run with a tight adaptive solver (RK45, rtol 1e-11, atol
1e-13) at ME_TOL, the gates in test_fmu_export.py's ALL (kind hybrid_me).

ME_TOL: CVode's absolute tolerance is rtol times the states' nominal 1 (1e-10), and its
global error over the 200 ticks' restarts grows to about 1e-8 (1.4e-8 on sampled_data.yaml
against the exact ZOH solution, where the native RK45 run is within 3e-11 of it; 2e-10 at
rtol 1e-12): 1e-7 holds it with room and still fails a tick event late or early by one
sample (a difference of order 1e-2 on these loops)."""
from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

import blocks
from blocks.core import DiagramError, Simulator
from blocks.fmu.diagram import export_diagram_fmu

ROOT = Path(__file__).resolve().parents[2]
SAMPLED = ROOT / "diagrams" / "sampled_data.yaml"
ME_TOL = 1e-7
TIGHT = {"method": "RK45", "rtol": 1e-11, "atol": 1e-13}


CVODE_RTOL = 1e-10


def _me_run(path, T: float, n: int, rtol: float = CVODE_RTOL) -> np.ndarray:
    """fmpy's model-exchange run over n ticks, one row per tick: the values after the tick's
    event (fmpy records a time event's instant before and after it)."""
    result = simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode",
                          relative_tolerance=rtol, stop_time=(n - 1) * T, output_interval=T)
    t = result["time"]
    after = result[np.r_[t[1:] != t[:-1], True]]
    np.testing.assert_allclose(after["time"], np.arange(n) * T, rtol=0, atol=1e-12)
    return after


@pytest.mark.parametrize("version", (2, 3))
def test_sampled_data_in_cvode_equals_a_tight_native_run(hybrid_me_fmus, version):
    diagram = blocks.load_diagram(SAMPLED)  # its own solver: RK45
    native = Simulator(diagram, engine="numpy", solver=TIGHT).run(progress=False)
    me = _me_run(hybrid_me_fmus[version], diagram.T, len(native.t))
    assert len(me) == 200
    np.testing.assert_array_equal(me["ref.y"], native["ref.y"][:, 0, 0])
    for name in ("controller.y", "plant.y"):
        np.testing.assert_allclose(me[name], native[name][:, 0, 0], rtol=0, atol=ME_TOL)
    assert np.abs(native["plant.y"]).max() > 0.5
    # the continuous state is the FMU's, named after it: y = 0.5/0.1 x
    np.testing.assert_allclose(5.0 * me["plant.x"], me["plant.y"], rtol=1e-15, atol=0)


def test_a_continuous_chain_with_a_live_sine_equals_a_tight_native_run(tmp_path):
    sys.path.insert(0, str(ROOT / "tests" / "codegen"))
    from test_hybrid_rk4 import chain

    diagram = chain(1, 1.5, [1.0, -0.5])  # the Sine, Sums and Gains evaluated at (t, x)
    path = export_diagram_fmu(diagram, tmp_path / "chain.fmu", fmi_version=3, kind="me")
    native = Simulator(diagram, engine="numpy", solver=TIGHT).run(4.0, progress=False)
    me = _me_run(path, diagram.T, len(native.t) - 1)
    for name in ("plant.y", "u.y"):
        np.testing.assert_allclose(me[name], native[name][:-1, 0, 0], rtol=0, atol=ME_TOL)
    assert me["integ.x"][0] == 0.1 and np.ptp(me["plant.y"]) > 0.5  # started as the blocks say


def test_both_interfaces_in_one_archive_from_the_command_line(tmp_path):
    from blocks.cli import main

    path = tmp_path / "both.fmu"
    assert main(["export-fmu", "diagram", str(SAMPLED), "--set", "solver.method=rk4",
                 "--kind", "both", "-o", str(path)]) == 0
    assert validate_fmu(str(path)) == []
    diagram = blocks.load_diagram(SAMPLED, overrides=["solver.method=rk4"])
    native = Simulator(diagram, engine="compiled").run(progress=False)
    cs = simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=3.98, step_size=diagram.T,
                      output_interval=diagram.T)
    np.testing.assert_array_equal(cs["plant.y"], native["plant.y"][:, 0, 0])  # the program's rk4
    me = _me_run(path, diagram.T, 200)
    tight = Simulator(diagram, engine="numpy", solver=TIGHT).run(progress=False)
    np.testing.assert_allclose(me["plant.y"], tight["plant.y"][:, 0, 0], rtol=0, atol=ME_TOL)


def test_what_has_no_model_exchange_form_is_one_line(tmp_path):
    loop = blocks.load_diagram(ROOT / "tests" / "diagrams" / "first_order_loop.yaml")
    with pytest.raises(DiagramError, match="has no continuous states.*co-simulation") as info:
        export_diagram_fmu(loop, tmp_path / "x.fmu", kind="me")
    assert "\n" not in str(info.value)
    hybrid = blocks.load_diagram(SAMPLED, overrides=["solver.method=rk4"])
    with pytest.raises(DiagramError, match="--delay-outputs is a co-simulation option"):
        export_diagram_fmu(hybrid, tmp_path / "x.fmu", kind="me", delay_outputs=True)
    with pytest.raises(DiagramError, match="its solver is RK45"):  # its co-simulation is rk4's
        export_diagram_fmu(blocks.load_diagram(SAMPLED), tmp_path / "x.fmu", kind="both")


def test_model_exchange_alone_takes_the_diagram_whatever_its_solver(hybrid_me_fmus, tmp_path):
    """The importer integrates: sampled_data.yaml as written (RK45) exports as model exchange
    and is the FMU made with solver.method=rk4, run for run."""
    path = export_diagram_fmu(blocks.load_diagram(SAMPLED), tmp_path / "rk45.fmu", kind="me")
    T = blocks.load_diagram(SAMPLED).T
    np.testing.assert_array_equal(_me_run(path, T, 50)["plant.y"], _me_run(hybrid_me_fmus[2], T, 50)["plant.y"])


def test_the_fmu_guide_states_the_cvode_tolerance_these_tests_use(documentation):
    text = " ".join(documentation.split())
    stated = re.search(r"exports such a diagram as a model-exchange FMU.*?In fmpy's CVode at "
                       r"rtol (\S+) it follows a tight native RK45 run", text)
    assert stated is not None and float(stated.group(1)) == CVODE_RTOL


def test_inputs_drive_the_continuous_states_as_the_analytic_solution(tmp_path):
    """inport_loop.yaml with a continuous integrator: y' = 5 (r − y), y(0) = 0, so under a
    constant r set by the importer y = r (1 − e^(−5 t)); e = r − y."""
    diagram = blocks.load_diagram(ROOT / "tests" / "diagrams" / "inport_loop.yaml",
                                  overrides=["y.method=continuous", "solver.method=rk4"])
    path = export_diagram_fmu(diagram, tmp_path / "inport_me.fmu", fmi_version=2, kind="me")
    r = (1.0, -2.0)
    signal = np.array([(0.0, *r), (1.0, *r)],
                      dtype=[("time", float), ("r[1]", float), ("r[2]", float)])
    result = simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode",
                          relative_tolerance=CVODE_RTOL, stop_time=0.99, output_interval=diagram.T,
                          input=signal)
    t = result["time"]
    after = result[np.r_[t[1:] != t[:-1], True]]
    for i in range(2):
        exact = r[i] * (1.0 - np.exp(-5.0 * after["time"]))
        np.testing.assert_allclose(after[f"y.y[{i + 1}]"], exact, rtol=0, atol=ME_TOL)
        np.testing.assert_allclose(after[f"e.y[{i + 1}]"], r[i] - exact, rtol=0, atol=ME_TOL)
    assert len(after) == 100 and abs(after["y.y[2]"][-1] + 2.0) < 0.02  # it got there


def test_inputs_of_the_co_simulation_fmu_drive_its_rk4_as_the_native_run(tmp_path):
    """The same diagram's co-simulation FMU under r set by fmpy equals the native run whose
    Inport holds that r, bit for bit (the program's rk4 is the native loop's)."""
    overrides = ["y.method=continuous", "solver.method=rk4"]
    loop = ROOT / "tests" / "diagrams" / "inport_loop.yaml"
    path = export_diagram_fmu(blocks.load_diagram(loop, overrides=overrides),
                              tmp_path / "inport_cs.fmu", fmi_version=2)
    signal = np.array([(0.0, 1.0, -2.0), (1.0, 1.0, -2.0)],
                      dtype=[("time", float), ("r[1]", float), ("r[2]", float)])
    cs = simulate_fmu(str(path), stop_time=0.99, step_size=0.01, output_interval=0.01,
                      input=signal)
    native = Simulator(blocks.load_diagram(loop, overrides=overrides + ["r.value=[1.0, -2.0]"]),
                       engine="compiled").run(progress=False)
    assert native.meta["tick_loop"] == "native"
    for i in range(2):
        np.testing.assert_array_equal(cs[f"y.y[{i + 1}]"], native["y.y"][:, 0, i])


def _euler_ticks(fmu, x, dx, vr, t: float, T: float, ticks: int, per_tick: int = 4) -> list:
    """An importer of our own: explicit Euler at T / per_tick, each tick's time event taken;
    (tick, plant.y after each tick's event)."""
    out, h = [], T / per_tick
    for _ in range(ticks):
        for _ in range(per_tick):
            fmu.getDerivatives(dx, len(dx))
            fmu.getContinuousStates(x, len(x))
            for i in range(len(x)):
                x[i] += h * dx[i]
            t += h
            fmu.setTime(t)
            fmu.setContinuousStates(x, len(x))
            fmu.completedIntegratorStep()
        fmu.enterEventMode()
        while fmu.newDiscreteStates()[0]:  # newDiscreteStatesNeeded
            pass
        fmu.enterContinuousTimeMode()
        out.append((round(t / T), fmu.getReal([vr])[0]))
    return out


def test_the_model_exchange_fmu_state_restores_the_ticks(hybrid_me_fmus, tmp_path):
    """get/set FMU state of the model-exchange FMU (the whole program's model: tick, discrete
    and held signals) replays the ticks that followed, value for value."""
    import ctypes

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    path = str(hybrid_me_fmus[2])
    md = read_model_description(path)
    fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(path, str(tmp_path / "x")),
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    while fmu.newDiscreteStates()[0]:
        pass
    fmu.enterContinuousTimeMode()
    vr = next(v.valueReference for v in md.modelVariables if v.name == "plant.y")
    x, dx = (ctypes.c_double * 1)(), (ctypes.c_double * 1)()
    T = 0.02
    _euler_ticks(fmu, x, dx, vr, 0.0, T, 7)  # past the controller's first update at tick 5
    saved = fmu.getFMUstate()
    first = _euler_ticks(fmu, x, dx, vr, 7 * T, T, 8)
    fmu.setFMUstate(saved)
    fmu.getContinuousStates(x, 1)
    again = _euler_ticks(fmu, x, dx, vr, 7 * T, T, 8)
    assert again == first and [k for k, _ in first] == list(range(8, 16))
    assert len({y for _, y in first}) == 8  # the plant moves
    fmu.freeFMUstate(saved)
    fmu.terminate()
    fmu.freeInstance()


def test_a_tick_beyond_a_limit_ends_the_simulation_there(tmp_path):
    """inport_loop.yaml limits e.y to 100: r jumping to 1000 at 0.5 s makes tick 50 leave it,
    and its time event ends the simulation (terminateSimulation) at 0.5 s."""
    diagram = blocks.load_diagram(ROOT / "tests" / "diagrams" / "inport_loop.yaml",
                                  overrides=["y.method=continuous", "solver.method=rk4"])
    path = export_diagram_fmu(diagram, tmp_path / "limit_me.fmu", fmi_version=2, kind="me")
    rows = [(0.0, 1.0, 0.0), (0.5, 1.0, 0.0), (0.5, 1000.0, 0.0), (1.0, 1000.0, 0.0)]
    signal = np.array(rows, dtype=[("time", float), ("r[1]", float), ("r[2]", float)])
    result = simulate_fmu(str(path), fmi_type="ModelExchange", relative_tolerance=CVODE_RTOL,
                          stop_time=0.99, output_interval=0.01, input=signal)
    assert result["time"][-1] == 0.5
    calm = simulate_fmu(str(path), fmi_type="ModelExchange", relative_tolerance=CVODE_RTOL,
                        stop_time=0.99, output_interval=0.01, input=signal[:2])
    assert calm["time"][-1] == pytest.approx(0.99)  # without the jump it runs on
