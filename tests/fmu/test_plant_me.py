"""The PumaPlant as a model-exchange FMU (``export_plant_fmu(kind="me" | "both")``, `blocks
export-fmu plant --kind`): its model description, fmpy's CVode integration of it under a
sampled (held) torque against the co-simulation FMU and the native plant, its friction
switches as state events, and the FMU block running it against the native plant.

How close is close: the co-simulation FMU and the native block integrate with RK4 (5 substeps
of 1 ms per 5 ms sample), whose error here is dominated by the Coulomb friction's jump inside
a substep (a step across a sign change of q̇ is of low order), not by the O(h⁴) of a smooth
right-hand side. The tolerance is derived from step halving: for a method of any order p ≥ 1
the error of x_h is |x_h − x_{h/2}| / (1 − 2^−p) ≤ 2 |x_h − x_{h/2}| to leading order, so an
accurate solution (CVode at rtol 1e-10, which stops at each switch) must lie within
2 max |x_h − x_{h/2}| of x_h. And it must be the limit the RK4 runs converge to as the
substeps grow.
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import native_plant_run
from fmpy import read_model_description, simulate_fmu

pytestmark = pytest.mark.study

VERSIONS = pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
T, N = 0.005, 200  # s per sample, samples: 1 s
# the torque: the inverse dynamics of q_ref = A sin(W t), sampled mid-sample and held, so every
# joint reverses (2-3 times in 1 s) with torques far above the Coulomb level: no joint sticks
# (a resting joint whose torque is below it would chatter: the friction has no stiction)
A = np.array([0.3, 0.25, 0.35])                 # rad
W = 2 * np.pi * np.array([1.0, 1.3, 1.7])       # rad/s
Q0, QD0 = [0.0, 0.0, 0.0], list(A * W)          # on the reference at t = 0
STATE = [f"{v}[{i}]" for v in ("q", "qd") for i in (1, 2, 3)]
RTOL = 1e-10             # CVode's relative tolerance
CVODE_AGREEMENT = 1e-7   # the FMU block's run against CVode's, rad and rad/s


@pytest.fixture(scope="module")
def torques(study):
    """(N, 3) N·m: the held torque of each sample."""
    from blocks.jung_hsia.arm.plant import PumaPlant
    from blocks.jung_hsia.robot.dynamics import inverse_dynamics

    block = PumaPlant(q0=Q0, qd0=QD0)
    block._configure("plant")
    t = (np.arange(N)[:, None] + 0.5) * T
    return np.asarray(inverse_dynamics(block.model, A * np.sin(W * t), A * W * np.cos(W * t),
                                       -A * W ** 2 * np.sin(W * t)))


def held_table(torques, version) -> np.ndarray:
    """fmpy's input table of the torques held over each sample: two rows per sample, so that
    each change is a step at the sample time (a time event of the model-exchange run); FMI 2
    columns tau[1]..tau[3], FMI 3 one array column tau."""
    times = np.repeat(np.arange(N + 1) * T, 2)[1:-1]  # 0, T, T, 2T, 2T, ..., N T
    if version == 2:
        table = np.zeros(len(times), dtype=[("time", float)] + [(f"tau[{i}]", float) for i in (1, 2, 3)])
        for i in (1, 2, 3):
            table[f"tau[{i}]"] = np.repeat(torques[:, i - 1], 2)
    else:
        table = np.zeros(len(times), dtype=[("time", float), ("tau", float, (3,))])
        table["tau"] = np.repeat(torques, 2, axis=0)
    table["time"] = times
    return table


def start(version) -> dict:
    names = lambda v: [f"{v}[{i}]" for i in (1, 2, 3)] if version == 2 else [v]
    values = {}
    for name, value in (("q0", Q0), ("qd0", QD0)):
        values.update(zip(names(name), [value] if version == 3 else value))
    return values


def states(result, version) -> np.ndarray:
    """(rows, 6): q then q̇ of an fmpy result."""
    if version == 2:
        return np.stack([result[n] for n in STATE], axis=1)
    return np.concatenate([result["q"], result["qd"]], axis=1)


def on_the_grid(result) -> np.ndarray:
    """Rows of a run with record_events at the sample times, one per time (an event records
    its time twice; the states are continuous there, so either row will do)."""
    t = result["time"]
    k = np.round(t / T)
    keep = np.isclose(t, k * T, rtol=0, atol=1e-12) & np.concatenate([[True], np.diff(t) > 0])
    return np.nonzero(keep)[0]


@pytest.fixture(scope="module")
def runs(plant_me_fmus, plant_fmus, torques):
    """fmpy's runs, per FMI version: the model-exchange FMU (CVode, rtol 1e-10, events
    recorded) and the co-simulation FMU at 5, 10 and 160 RK4 substeps."""
    out = {}
    for version in (2, 3):
        table = held_table(torques, version)
        names = STATE if version == 2 else ["q", "qd"]
        me = simulate_fmu(str(plant_me_fmus[version]), fmi_type="ModelExchange", stop_time=N * T,
                          relative_tolerance=RTOL, output_interval=T, input=table,
                          start_values=start(version), output=names, record_events=True)
        cs = {s: states(simulate_fmu(str(plant_fmus[version]), fmi_type="CoSimulation", stop_time=N * T,
                                     step_size=T, output_interval=T, input=table, output=names,
                                     start_values={**start(version), "substeps": s}), version)
              for s in (5, 10, 160)}
        out[version] = me, cs
    return out


@pytest.fixture(scope="module")
def native(torques):
    """The native block's q, q̇ before each sample and after the last, at 5 and 10 substeps."""
    return {s: native_plant_run(torques, dt=T, substeps=s, q0=Q0, qd0=QD0)[:, :6] for s in (5, 10)}


@VERSIONS
def test_the_model_description_declares_states_derivatives_and_friction_switches(plant_me_fmus,
                                                                                  plant_both_fmus,
                                                                                  plant_fmus, version):
    me = read_model_description(str(plant_me_fmus[version]))
    assert me.modelExchange is not None and me.coSimulation is None
    derivatives = {d.variable.name: d.variable.derivative.name for d in me.derivatives}
    if version == 2:
        assert derivatives == {**{f"der(q[{i}])": f"q[{i}]" for i in (1, 2, 3)},
                               **{f"der(qd[{i}])": f"qd[{i}]" for i in (1, 2, 3)}}
        assert me.numberOfEventIndicators == 3
    else:
        assert derivatives == {"der(q)": "q", "der(qd)": "qd"}
        assert [e.variable.name for e in me.eventIndicators] == ["friction_switch"]
    variables = {v.name: v for v in me.modelVariables}
    # the co-simulation FMU's variables and units, less substeps (only its RK4 reads it)
    cs = {v.name: v for v in read_model_description(str(plant_fmus[version])).modelVariables}
    assert set(cs) - set(variables) == {"substeps"}
    assert all(variables[n].unit == cs[n].unit for n in cs if n != "substeps")
    qdd = [o for o in me.outputs if o.variable.name.startswith("qdd")]
    assert qdd and all({d.name for d in o.dependencies} >= {v for v in variables if v.startswith("tau")}
                       for o in qdd)  # the acceleration under tau now: direct feedthrough
    both = read_model_description(str(plant_both_fmus[version]))
    assert both.modelExchange is not None and both.coSimulation is not None
    assert {v.name for v in both.modelVariables} == set(variables) | {"substeps"}


@VERSIONS
def test_cvode_on_the_model_exchange_fmu_is_what_the_rk4_plants_converge_to(runs, native, version):
    me, cs = runs[version]
    x_me = states(me, version)[on_the_grid(me)]
    assert len(x_me) == N + 1
    # the co-simulation FMU is the native block (test_fmu_export.py; here too, to 1e-12)
    np.testing.assert_allclose(cs[5], native[5], rtol=0, atol=1e-12)
    step_halving = 2 * np.abs(cs[5] - cs[10]).max(axis=0)  # per state: a bound on cs[5]'s error
    assert (np.abs(x_me - cs[5]).max(axis=0) <= step_halving).all()
    assert (np.abs(x_me - native[5]).max(axis=0) <= 2 * np.abs(native[5] - native[10]).max(axis=0)).all()
    # and it is their limit: 32 times the substeps come 10 times closer (measured: 21)
    assert np.abs(x_me - cs[160]).max() < np.abs(x_me - cs[5]).max() / 10


@VERSIONS
def test_each_friction_switch_is_a_located_state_event(runs, version):
    """Off the sample grid (where the torque's steps are time events), the events are where a
    q̇_i crosses zero, located to the solver's tolerance, one per sign change."""
    me, _ = runs[version]
    t, qd = me["time"], states(me, version)[:, 3:]
    twice = np.nonzero(np.diff(t) == 0)[0]  # an event is recorded before and after
    off_grid = twice[~np.isclose(t[twice], np.round(t[twice] / T) * T, rtol=0, atol=1e-12)]
    assert len(off_grid) > 0
    assert (np.abs(qd[off_grid]).min(axis=1) < 1e-8).all()
    grid = qd[on_the_grid(me)]
    sign_changes = int((np.diff(np.sign(grid), axis=0) != 0).sum())
    assert len(off_grid) == sign_changes


@VERSIONS
def test_the_fmu_block_runs_it_like_the_native_plant_and_like_cvode(plant_me_fmus, runs, torques, version):
    from blocks.core import DiagramBuilder
    from blocks.core.simulator import Simulator
    from blocks.fmu.block import FMU
    from blocks.jung_hsia.arm.plant import PumaPlant
    from blocks.library.signals import Table

    b = DiagramBuilder(T, name="me_plant")
    b.add("tau", Table(time=list(np.arange(N) * T), values=torques.tolist()))  # held: no state in between
    b.add("me", FMU(path=str(plant_me_fmus[version]), interface="model_exchange", q0=Q0, qd0=QD0))
    b.add("p5", PumaPlant(q0=Q0, qd0=QD0, substeps=5))
    b.add("p10", PumaPlant(q0=Q0, qd0=QD0, substeps=10))
    for port in ("me.tau", "p5.tau", "p10.tau"):
        b.connect("tau.y", port)
    b.record("me.q", "me.qd", "p5.q", "p5.qd", "p10.q", "p10.qd")
    res = Simulator(b.build(), solver={"method": "RK45", "rtol": 1e-10, "atol": 1e-10}).run(N * T)
    x = {n: np.concatenate([res[f"{n}.q"][:, 0], res[f"{n}.qd"][:, 0]], axis=1) for n in ("me", "p5", "p10")}
    assert (np.abs(x["me"] - x["p5"]).max(axis=0) <= 2 * np.abs(x["p5"] - x["p10"]).max(axis=0)).all()
    me, _ = runs[version]
    cvode = states(me, version)[on_the_grid(me)][:N]  # the ticks 0 .. N - 1 the run records
    # two accurate integrations of one ODE: CVode at rtol 1e-10 is itself 5e-8 from its run at
    # 1e-12, and RK45 at 1e-10 measured 3.8e-8 from it
    np.testing.assert_allclose(x["me"], cvode, rtol=0, atol=CVODE_AGREEMENT)


def test_the_guide_states_what_these_tests_check(documentation):
    power = lambda x: f"{x:.0e}".replace("e-0", "e-")  # 1e-07 as the guide writes it: 1e-7
    assert f"CVode (rtol {power(RTOL)})" in documentation
    assert f"{T * 1000:g} ms sample" in documentation
    assert "5 against 10 substeps" in documentation
    assert f"within {power(CVODE_AGREEMENT)} of CVode's run" in documentation


def test_export_fmu_plant_kind(tmp_path, monkeypatch, capsys):
    from blocks.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["export-fmu", "plant", "--kind", "me", "--fmi", "3"]) == 0
    md = read_model_description(str(tmp_path / "fmu" / "build" / "PumaPlant-me-fmi3.fmu"))
    assert md.modelExchange is not None and md.coSimulation is None
    assert main(["export-fmu", "plant", "--kind", "both", "-o", "b.fmu"]) == 0
    md = read_model_description(str(tmp_path / "b.fmu"))
    assert md.modelExchange is not None and md.coSimulation is not None
    capsys.readouterr()
    assert main(["export-fmu", "plant", "--kind", "me", "--set", "plant.substeps=3", "-o", "c.fmu"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("blocks: error:") and "substeps" in err and err.count("\n") == 1, err
    assert not (tmp_path / "c.fmu").exists()
