"""The FMU block running model-exchange FMUs (the models of me_fmus.py, built by the tests):
their states integrated by the diagram's solver, state events located by it, time and step
events, against analytic solutions, scipy and fmpy's own model-exchange simulation."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu
from me_fmus import (BALL_E, BALL_G, BALL_H0, DAHLQUIST_K, DAHLQUIST_KICK, DAHLQUIST_T_KICK,
                     DAHLQUIST_X0, VDP_MU, VDP_X0)
from test_me_export import ball_bounce_times, dahlquist_exact

from blocks.core.errors import DiagramError
from blocks.core.simulator import Simulator
from blocks.fmu.block import FMU
from blocks.io import diagram_from_text

VERSIONS = pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
TIGHT = {"method": "RK45", "rtol": 1e-11, "atol": 1e-12}


def one_fmu(path, T=0.01, params="", inputs=""):
    return diagram_from_text(f"T: {T}\nblocks:\n{inputs}  fmu: {{type: FMU, params: {{path: '{path}'{params}}}}}\n"
                             + ("wires:\n  - u.y -> fmu.u\n" if inputs else ""))


def signal(res, name: str, row: int = 0) -> np.ndarray:
    """The scalar signal ``name`` of batch row ``row`` at every tick."""
    return res[name][:, row, 0]


def ball_height(t):
    """The analytic height of the ball at the times t (s)."""
    bounces = ball_bounce_times(12)
    out = np.empty_like(t)
    for i, ti in enumerate(t):
        k = np.searchsorted(bounces, ti)
        if k == 0:
            out[i] = BALL_H0 - 0.5 * BALL_G * ti ** 2
        else:
            v = BALL_E ** k * BALL_G * bounces[0]  # rising speed after bounce k
            dt = ti - bounces[k - 1]
            out[i] = v * dt - 0.5 * BALL_G * dt ** 2
    return out


@pytest.fixture
def event_times(monkeypatch):
    """The times and rows of every on_event call of an FMU block (the FMU's event updates)."""
    seen = []
    original = FMU.on_event

    def spy(self, t, ctx, rows):
        seen.append((t, list(rows)))
        return original(self, t, ctx, rows)

    monkeypatch.setattr(FMU, "on_event", spy)
    return seen


@VERSIONS
def test_the_ball_bounces_at_the_analytic_times_and_follows_its_parabolas(me_fmus, version, event_times):
    d = one_fmu(me_fmus[("ball", version)])
    res = Simulator(d, solver=TIGHT).run(1.6)
    t, h = res.t, signal(res, "fmu.h")
    # the event updates (each a bounce): at the analytic times, to the solver's event location
    # (bisection to 1e-13 s) and its tolerance
    np.testing.assert_allclose([when for when, _ in event_times], ball_bounce_times(3), rtol=0, atol=1e-9)
    np.testing.assert_allclose(h, ball_height(t), rtol=0, atol=1e-8)
    assert h.min() > -1e-9


@VERSIONS
def test_the_ball_equals_fmpys_model_exchange_simulation(me_fmus, version):
    path = str(me_fmus[("ball", version)])
    res = Simulator(one_fmu(path), solver=TIGHT).run(1.6)
    ref = simulate_fmu(path, fmi_type="ModelExchange", stop_time=1.6, relative_tolerance=1e-11,
                       output_interval=0.01, record_events=False)
    ticks = len(res.t)  # fmpy records the stop time too
    np.testing.assert_allclose(res.t, ref["time"][:ticks], atol=1e-12)
    np.testing.assert_allclose(signal(res, "fmu.h"), ref["h"][:ticks], rtol=0, atol=1e-7)
    np.testing.assert_allclose(signal(res, "fmu.v"), ref["v"][:ticks], rtol=0, atol=1e-6)


@VERSIONS
def test_both_interfaces_co_simulation_by_default_model_exchange_when_asked(me_fmus, version, event_times):
    path = me_fmus[("dahlquist", version)]
    cs = Simulator(one_fmu(path, T=0.1)).run(2.0)
    np.testing.assert_allclose(signal(cs, "fmu.x"), dahlquist_exact(cs.t), rtol=1e-13, atol=0)
    assert event_times == []  # stepped with doStep: no continuous state, no events
    me_diagram = one_fmu(path, T=0.1, params=", interface: model_exchange")
    assert list(me_diagram.blocks["fmu"].continuous_states) == ["fmu_states"]
    me = Simulator(me_diagram, solver=TIGHT).run(2.0)
    np.testing.assert_allclose(signal(me, "fmu.x"), dahlquist_exact(me.t), rtol=1e-9, atol=0)
    # the time event stops the integration at t_kick exactly, between two ticks
    assert [t for t, _ in event_times] == [DAHLQUIST_T_KICK]


def test_rk4_integrates_the_fmu_to_its_order(me_fmus):
    """Fixed-step rk4 with h = T / substeps: the error at the last tick shrinks 16-fold when h
    halves (no kick: t_kick after the run)."""
    path = me_fmus[("dahlquist", 2)]
    errors = []
    for substeps in (2, 4):
        d = one_fmu(path, T=0.1, params=", interface: model_exchange, t_kick: 10.0")
        res = Simulator(d, solver={"method": "rk4", "substeps": substeps}).run(2.0)
        errors.append(abs(signal(res, "fmu.x")[-1] - DAHLQUIST_X0 * np.exp(DAHLQUIST_K * res.t[-1])))
    assert errors[0] / errors[1] == pytest.approx(16, rel=0.05)


@VERSIONS
def test_van_der_pol_equals_scipy_and_fmpy(me_fmus, version):
    from scipy.integrate import solve_ivp

    path = str(me_fmus[("vdp", version)])
    res = Simulator(one_fmu(path, T=0.05), solver=TIGHT).run(5.0)
    ref = solve_ivp(lambda t, x: [x[1], VDP_MU * (1 - x[0] ** 2) * x[1] - x[0]], (0, 5.0), VDP_X0,
                    method="DOP853", rtol=1e-13, atol=1e-13, t_eval=res.t)
    np.testing.assert_allclose(signal(res, "fmu.x0"), ref.y[0], rtol=0, atol=1e-8)
    np.testing.assert_allclose(signal(res, "fmu.x1"), ref.y[1], rtol=0, atol=1e-8)
    fmpy = simulate_fmu(path, fmi_type="ModelExchange", stop_time=5.0, relative_tolerance=1e-11,
                        output_interval=0.05)
    np.testing.assert_allclose(signal(res, "fmu.x0"), fmpy["x0"][:len(res.t)], rtol=0, atol=1e-7)


@VERSIONS
def test_step_events_and_inputs_as_fmpys_euler(me_fmus, version):
    """x' = u with u = 1 from a Constant: rk4 (exact here, as Euler) with one step per tick of
    0.1 s; after the step that leaves x = 0.3 > 0.25 the FMU asks for an event, which resets x.
    fmpy's Euler at the same step records the same values after each event."""
    path = str(me_fmus[("reset", version)])
    d = one_fmu(path, T=0.1, inputs="  u: {type: Constant, params: {value: 1.0}}\n")
    res = Simulator(d, solver={"method": "rk4", "substeps": 1}).run(1.0)
    u = np.array([(0.0, 1.0), (1.0, 1.0)], dtype=[("time", float), ("u", float)])
    ref = simulate_fmu(path, fmi_type="ModelExchange", stop_time=1.0, solver="Euler", step_size=0.1,
                       output_interval=0.1, input=u, record_events=True)
    last = np.r_[np.diff(ref["time"]) > 1e-12, True]  # at an event: the value after it
    ticks = len(res.t)  # fmpy records the stop time too
    np.testing.assert_allclose(signal(res, "fmu.x"), ref["x"][last][:ticks], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(signal(res, "fmu.resets"), ref["resets"][last][:ticks])
    assert signal(res, "fmu.resets")[-1] == 3


def test_batch_rows_are_independent_fmu_instances_equal_to_lone_runs(me_fmus):
    path = me_fmus[("ball", 2)]
    lone = signal(Simulator(one_fmu(path), solver=TIGHT).run(1.0), "fmu.h")
    both = Simulator(one_fmu(path), solver=TIGHT, batch=2).run(1.0)
    for row in (0, 1):
        np.testing.assert_allclose(signal(both, "fmu.h", row), lone, rtol=0, atol=1e-9)


def test_an_interface_the_fmu_lacks_is_a_one_line_error_naming_the_block(me_fmus, lti_fmus):
    with pytest.raises(DiagramError) as err:
        one_fmu(me_fmus[("ball", 2)], params=", interface: co_simulation")
    text = str(err.value)
    assert "fmu" in text and "has no co-simulation interface; it has model_exchange" in text
    assert "\n" not in text
    with pytest.raises(DiagramError, match="has no model-exchange interface; it has co_simulation"):
        one_fmu(lti_fmus[2], params=", interface: model_exchange")
    with pytest.raises(DiagramError, match="interface"):
        one_fmu(lti_fmus[2], params=", interface: exchange")


@VERSIONS
def test_start_values_and_parameters_set_the_model_exchange_fmu(me_fmus, version, event_times):
    """start: {h: 2} drops the ball from 2 m, e: 0.5 bounces it lower: the first bounce at
    sqrt(2 h0 / g), the second one flight of 2 e v1 / g later."""
    d = one_fmu(me_fmus[("ball", version)], params=", start: {h: 2.0}, e: 0.5")
    Simulator(d, solver=TIGHT).run(1.5)
    t1 = np.sqrt(2 * 2.0 / BALL_G)
    np.testing.assert_allclose([t for t, _ in event_times][:2], [t1, t1 + 2 * 0.5 * t1], rtol=0, atol=1e-9)


def test_a_model_exchange_fmu_that_ends_the_simulation_ends_the_run_normally(me_fmus):
    """t_stop, a time event at which the model terminates, between the ticks 0.7 and 0.8 s: the
    run ends there normally, as a co-simulation FMU's does (tick 0.7 s is its last, the FMU's
    time and message are kept), every row of the batch."""
    d = one_fmu(me_fmus[("dahlquist", 2)], T=0.1, params=", interface: model_exchange, t_stop: 0.75")
    res = Simulator(d, solver=TIGHT, batch=2).run(2.0)
    assert res.status == "terminated" and res.meta["terminated_at"] == pytest.approx(0.75)
    assert len(res) == 8 and res.t[-1] == pytest.approx(0.7)
    assert [(e["row"], e["time"]) for e in res.terminations] == [(0, 0.75), (1, 0.75)]
    assert "t_stop = 0.75 s reached" in res.terminations[0]["message"]
    np.testing.assert_allclose(signal(res, "fmu.x", 1), dahlquist_exact(res.t), rtol=1e-9)


def test_a_diverging_model_exchange_fmu_is_a_divergence_naming_its_state(me_fmus):
    """x' = 800 x overflows: the FMU is not given the infinite states (it would reject them),
    the row's derivatives become NaN and the run stops as any divergence does."""
    from blocks.core.errors import DivergenceError

    d = one_fmu(me_fmus[("dahlquist", 2)], T=0.1, params=", interface: model_exchange, k: 800.0")
    with pytest.raises(DivergenceError, match="state 'fmu.fmu_states' of block 'fmu' is nan"):
        Simulator(d, solver="RK45").run(2.0)


def test_an_fmu_input_driven_by_its_own_output_through_a_gain_is_one_continuous_system(me_fmus):
    """x' = u, u = -K x through a Gain (no discrete state: evaluated at the solver's times):
    x(t) = x0 e^(-K t), not a sampled loop."""
    K = 2.0
    d = diagram_from_text(f"""T: 0.1
blocks:
  fmu:  {{type: FMU, params: {{path: '{me_fmus[("reset", 3)]}', start: {{x: 1.0}}, limit: 100.0}}}}
  gain: {{type: Gain, params: {{K: {-K}}}}}
wires:
  - fmu.x -> gain.u
  - gain.y -> fmu.u
""")
    res = Simulator(d, solver=TIGHT).run(2.0)
    np.testing.assert_allclose(signal(res, "fmu.x"), np.exp(-K * res.t), rtol=1e-9, atol=0)


def test_the_cli_runs_a_model_exchange_diagram_and_reports_a_wrong_interface_in_one_line(me_fmus, tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    from blocks.core.results import Results

    src = Path(__file__).resolve().parents[2] / "src"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")])}
    diagram = tmp_path / "ball.yaml"
    diagram.write_text(f"T: 0.01\nduration: 1.0\nsolver: {{method: RK45, rtol: 1.0e-11, atol: 1.0e-12}}\n"
                       f"blocks:\n  fmu: {{type: FMU, params: {{path: '{me_fmus[('ball', 2)]}'}}}}\n")
    run = [sys.executable, "-m", "blocks", "run", str(diagram), "--out", str(tmp_path / "out")]
    proc = subprocess.run(run, capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    res = Results.load(tmp_path / "out" / "results.npz")
    np.testing.assert_allclose(signal(res, "fmu.h"), ball_height(res.t), rtol=0, atol=1e-8)
    proc = subprocess.run(run + ["--set", "fmu.interface=co_simulation"], capture_output=True, text=True,
                          env=env, timeout=300)
    assert proc.returncode == 2
    message = proc.stderr.strip()
    assert len(message.splitlines()) == 1 and "fmu" in message and "has no co-simulation interface" in message


@VERSIONS
def test_an_array_state_is_one_port_and_its_elements_states_of_the_block(me_fmus, version):
    """The oscillator's state x (FMI 3: one array variable; FMI 2: x[1], x[2]) is the port x of
    width 2 and the block's two continuous states: (cos wt, -w sin wt)."""
    from me_fmus import OSCILLATOR_W as w

    d = one_fmu(me_fmus[("osc", version)], T=0.1)
    assert d.blocks["fmu"].output_ports["x"].width == 2
    assert d.blocks["fmu"].continuous_states["fmu_states"].width == 2
    res = Simulator(d, solver=TIGHT).run(3.0)
    x = res["fmu.x"][:, 0, :]
    np.testing.assert_allclose(x[:, 0], np.cos(w * res.t), rtol=0, atol=1e-8)
    np.testing.assert_allclose(x[:, 1], -w * np.sin(w * res.t), rtol=0, atol=1e-8)
