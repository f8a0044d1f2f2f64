"""Model-exchange FMUs from blocks' own exporter (the models of me_fmus.py): their model
descriptions, and fmpy's model-exchange simulation of them against analytic solutions and
scipy (the conformance gates, fmpy validate and fmutool -check, are in test_fmu_export.py)."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from me_fmus import (BALL_E, BALL_G, BALL_H0, DAHLQUIST_K, DAHLQUIST_KICK, DAHLQUIST_T_KICK,
                     DAHLQUIST_X0, RESET_LIMIT, VDP_MU, VDP_X0, dahlquist)

from blocks.fmu import build_fmu
from blocks.fmu.variables import Exchange, Variable

VERSIONS = pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])


def ball_bounce_times(n: int) -> np.ndarray:
    """The first n bounce times of the ball (s): free fall from h0, then flights of
    2 e^k v1 / g between bounces."""
    t1 = np.sqrt(2 * BALL_H0 / BALL_G)
    flights = 2 * BALL_E ** np.arange(1, n) * BALL_G * t1 / BALL_G
    return t1 + np.concatenate([[0.0], np.cumsum(flights)])


def dahlquist_exact(t):
    """x(t) of x' = k x from x0, kicked by kick at t_kick (after the kick at t = t_kick)."""
    t = np.asarray(t, dtype=float)
    before = DAHLQUIST_X0 * np.exp(DAHLQUIST_K * t)
    after = (DAHLQUIST_X0 * np.exp(DAHLQUIST_K * DAHLQUIST_T_KICK) + DAHLQUIST_KICK) * np.exp(
        DAHLQUIST_K * (t - DAHLQUIST_T_KICK))
    return np.where(t < DAHLQUIST_T_KICK, before, after)


@VERSIONS
def test_model_descriptions_declare_the_interfaces_states_and_indicators(me_fmus, version):
    ball = read_model_description(str(me_fmus[("ball", version)]))
    assert ball.modelExchange is not None and ball.coSimulation is None
    assert ball.numberOfEventIndicators == 1
    derivatives = {d.variable.name: d.variable.derivative.name for d in ball.derivatives}
    assert derivatives == {"der(h)": "h", "der(v)": "v"}
    both = read_model_description(str(me_fmus[("dahlquist", version)]))
    assert both.modelExchange is not None and both.coSimulation is not None
    assert both.numberOfEventIndicators == 0


@VERSIONS
def test_fmpy_cvode_bounces_at_the_analytic_times(me_fmus, version):
    result = simulate_fmu(str(me_fmus[("ball", version)]), fmi_type="ModelExchange", stop_time=1.6,
                          relative_tolerance=1e-10, output_interval=0.01, record_events=True)
    t, v = result["time"], result["v"]
    # a bounce is recorded twice at its time: falling before the event update, rising after
    bounces = t[np.nonzero((v[:-1] < 0) & (v[1:] > 0) & (np.diff(t) == 0))[0]]
    assert len(bounces) == 3
    np.testing.assert_allclose(bounces, ball_bounce_times(3), rtol=0, atol=1e-7)
    h = result["h"]
    assert h.min() > -1e-6 and h.max() == pytest.approx(BALL_H0)


@VERSIONS
def test_fmpy_runs_the_time_event_and_the_exact_co_simulation(me_fmus, version):
    path = str(me_fmus[("dahlquist", version)])
    me = simulate_fmu(path, fmi_type="ModelExchange", stop_time=2.0, relative_tolerance=1e-11,
                      output_interval=0.01, record_events=True)
    at_kick = np.nonzero(me["time"] == DAHLQUIST_T_KICK)[0]
    assert len(at_kick) == 2  # the time event is hit exactly: before and after the kick
    assert me["x"][at_kick[1]] - me["x"][at_kick[0]] == pytest.approx(DAHLQUIST_KICK, abs=1e-12)
    rows = np.delete(np.arange(len(me["time"])), at_kick[0])  # the exact value there is after
    np.testing.assert_allclose(me["x"][rows], dahlquist_exact(me["time"][rows]), rtol=1e-8, atol=0)
    cs = simulate_fmu(path, fmi_type="CoSimulation", stop_time=2.0, output_interval=0.01)
    np.testing.assert_allclose(cs["x"], dahlquist_exact(cs["time"]), rtol=1e-13, atol=0)


@VERSIONS
def test_fmpy_cvode_van_der_pol_equals_scipy(me_fmus, version):
    from scipy.integrate import solve_ivp

    result = simulate_fmu(str(me_fmus[("vdp", version)]), fmi_type="ModelExchange", stop_time=5.0,
                          relative_tolerance=1e-11, output_interval=0.05)
    ref = solve_ivp(lambda t, x: [x[1], VDP_MU * (1 - x[0] ** 2) * x[1] - x[0]], (0, 5.0), VDP_X0,
                    method="DOP853", rtol=1e-13, atol=1e-13, t_eval=result["time"])
    np.testing.assert_allclose(result["x0"], ref.y[0], rtol=0, atol=1e-7)
    np.testing.assert_allclose(result["x1"], ref.y[1], rtol=0, atol=1e-7)


@VERSIONS
def test_step_events_reset_at_the_first_step_above_the_limit(me_fmus, version):
    """fmpy's Euler calls completedIntegratorStep after every step of 0.1 s; with u = 1 the
    step to 0.3 leaves x = 0.3 > 0.25, the event there resets it (and so on)."""
    u = np.array([(0.0, 1.0), (1.0, 1.0)], dtype=[("time", float), ("u", float)])
    result = simulate_fmu(str(me_fmus[("reset", version)]), fmi_type="ModelExchange", stop_time=1.0,
                          solver="Euler", step_size=0.1, output_interval=0.1, input=u, record_events=True)
    t, x, resets = result["time"], result["x"], result["resets"]
    reset_at = t[1:][np.diff(resets) > 0]
    np.testing.assert_allclose(reset_at, [0.3, 0.6, 0.9], atol=1e-12)
    assert x.max() == pytest.approx(0.3) and x.max() > RESET_LIMIT


@VERSIONS
def test_an_interface_the_fmu_does_not_have_cannot_be_instantiated(me_fmus, version, tmp_path):
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    path = me_fmus[("ball", version)]
    md = read_model_description(str(path))
    messages = []
    cls = FMU2Slave if version == 2 else FMU3Slave
    slave = cls(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path)),
                modelIdentifier=md.modelExchange.modelIdentifier, instanceName="cs")
    with pytest.raises(Exception):
        if version == 2:
            slave.instantiate(loggingOn=True, fmiCallLogger=None)
        else:
            slave.instantiate(loggingOn=True, logMessage=lambda *args: messages.append(args))
    if version == 3:
        assert any(b"model-exchange FMU only" in m[-1] for m in messages)


@VERSIONS
def test_wrong_state_counts_and_modes_are_errors(me_fmus, version, tmp_path, capsys):
    """An illegal call returns Error and logs why (the instance is then in the Error state, as
    for co-simulation, until reset)."""
    from ctypes import POINTER, c_double

    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model

    path = me_fmus[("ball", version)]
    md = read_model_description(str(path))
    cls = FMU2Model if version == 2 else FMU3Model
    fmu = cls(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path)),
              modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    fmu.instantiate()

    def initialise():
        if version == 2:
            fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()  # now in Event Mode

    x = np.zeros(3)
    pointer = x.ctypes.data_as(POINTER(c_double))
    initialise()
    with pytest.raises(Exception):  # a continuous-time call in Event Mode
        fmu.completedIntegratorStep()
    assert f"fmi{version}CompletedIntegratorStep is not allowed in state Event Mode" in capsys.readouterr().out
    fmu.reset()
    initialise()
    fmu.enterContinuousTimeMode()
    fmu.getContinuousStates(pointer, 2)
    assert list(x[:2]) == [BALL_H0, 0.0]
    with pytest.raises(Exception):  # not the FMU's number of states
        fmu.setContinuousStates(pointer, 3)
    assert "3 continuous states given, this FMU has 2" in capsys.readouterr().out
    fmu.freeInstance()


def test_a_model_exchange_model_is_checked_where_it_is_declared():
    model = dahlquist()
    with pytest.raises(ValueError, match="must be a local of size 1"):
        Exchange(states=(("x", "k"),)).check(model.variables)
    with pytest.raises(ValueError, match="must be a Float64 output"):
        Exchange(states=(("der(x)", "x"),)).check(model.variables)
    with pytest.raises(ValueError, match="event indicator 'x' must be a local"):
        Exchange(event_indicators=("x",)).check(model.variables)
    with pytest.raises(ValueError, match="a local is a calculated Float64"):
        Variable("z", "local", unit="1", start=(0.0,))


def test_a_model_exchange_only_model_needs_no_co_simulation_code(tmp_path):
    """model.c of a model-exchange-only FMU defines no model_step: it builds and validates."""
    from fmpy.validation import validate_fmu
    from me_fmus import van_der_pol

    assert validate_fmu(str(build_fmu(van_der_pol(), tmp_path / "v.fmu", 2))) == []
