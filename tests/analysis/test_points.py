"""Analysis points: to_control between any signals and the loop transfer at any signal, against
systems built directly with python-control."""
import json
from pathlib import Path

import control
import numpy as np
import pytest

import blocks
from blocks.analysis.points import loop_analysis, io_analysis, minimal
from blocks.cli import main
from blocks.core import DiagramError
from blocks.io import diagram_from_text

ROOT = Path(__file__).resolve().parents[2]
MOTOR = ROOT / "examples" / "dc_motor_pi.yaml"
KP, KI = 30.0, 60.0                         # the example's PI gains, V per rad/s and V per rad
MOTOR_NUM, MOTOR_DEN = [0.01], [0.005, 0.06, 0.1001]
OMEGA = np.geomspace(0.01, 0.99 * np.pi / 0.01, 50)   # rad/s, below the Nyquist frequency


def motor_text(*, saturation: bool = True) -> str:
    """The example's YAML, with the supply's Saturation or without it (PI wired to the motor)."""
    text = MOTOR.read_text()
    if saturation:
        return text
    text = text.replace("  - pi.y -> supply.u\n  - supply.y -> motor.u\n", "  - pi.y -> motor.u\n")
    text = "\n".join(line for line in text.splitlines() if not line.startswith("  supply:"))
    return text.replace("record: [ref.y, motor.y, err.y, pi.y, supply.y]", "record: [ref.y, motor.y]")


def direct_loop(T: float):
    """C(z)·P(z) built with python-control alone: the trapezoidal PI and the ZOH motor."""
    P = control.c2d(control.tf(MOTOR_NUM, MOTOR_DEN), T, method="zoh")
    C = KP + KI * T / 2 * control.tf([1.0, 1.0], [1.0, -1.0], T)
    return C, P


def response(sys, T):
    return np.asarray(sys(np.exp(1j * OMEGA * T))).ravel()


def margins(sys):
    gm, pm, _, w_gm, w_pm, _ = control.stability_margins(sys)
    return np.array([gm, pm, w_gm, w_pm])


@pytest.fixture
def linear_motor():
    d = diagram_from_text(motor_text(saturation=False))
    assert "supply" not in d.blocks
    return d


@pytest.mark.filterwarnings("ignore:stability_margins")
def test_loop_at_the_plant_input_is_C_times_P(linear_motor):
    d = linear_motor
    C, P = direct_loop(d.T)
    L = blocks.to_control(d, loop="motor.u")
    assert L.isdtime(strict=True) and L.dt == d.T and L.input_labels == ["motor:u[0]"]
    np.testing.assert_allclose(response(L, d.T), response(C * P, d.T), rtol=1e-9, atol=0)
    np.testing.assert_allclose(margins(L), margins(C * P), rtol=1e-6)
    # the phase margin is a real one (not a crossover-free inf) and the example's: 60.6° at 5.3 rad/s
    assert margins(L)[1] == pytest.approx(60.58, abs=0.01)
    # in a single loop the loop transfer is the same wherever it is opened
    for signal in ("pi.y", "err.y", "motor.y"):
        np.testing.assert_allclose(response(blocks.to_control(d, loop=signal), d.T),
                                   response(C * P, d.T), rtol=1e-9, err_msg=signal)


def test_reference_to_speed_is_feedback_of_C_times_P(linear_motor):
    d = linear_motor
    C, P = direct_loop(d.T)
    G = blocks.to_control(d, inputs=["ref.y"], outputs=["motor.y"])
    assert G.input_labels == ["ref:y[0]"] and G.output_labels == ["motor:y[0]"]
    np.testing.assert_allclose(response(G, d.T), response(control.feedback(C * P, 1), d.T),
                               rtol=1e-9, atol=0)
    # inputs=outputs at the loop point: the sensitivity 1/(1 + L) there
    S = blocks.to_control(d, inputs=["motor.u"], outputs=["motor.u"])
    np.testing.assert_allclose(response(S, d.T), response(control.feedback(1, C * P), d.T),
                               rtol=1e-9)
    # a perturbation at one branch of a wire (the input err.u2) reaches only that branch
    T_noise = blocks.to_control(d, inputs=["err.u2"], outputs=["motor.y"])
    np.testing.assert_allclose(response(T_noise, d.T), -response(control.feedback(C * P, 1), d.T),
                               rtol=1e-9)


def test_several_inputs_and_outputs_at_once(linear_motor):
    d = linear_motor
    C, P = direct_loop(d.T)
    G = blocks.to_control(d, inputs=["ref.y", "motor.u"], outputs=["motor.y", "err.y"])
    assert (G.ninputs, G.noutputs) == (2, 2)
    np.testing.assert_allclose(response(G[0, 1], d.T),
                               response(control.feedback(P, C), d.T), rtol=1e-9)  # input disturbance
    np.testing.assert_allclose(response(G[1, 0], d.T),
                               response(control.feedback(1, C * P), d.T), rtol=1e-9)


@pytest.mark.filterwarnings("ignore:stability_margins")
def test_saturation_in_its_linear_range_changes_no_margin(linear_motor):
    with_sat = loop_analysis(blocks.load_diagram(MOTOR), "motor.u")   # t = 0: before the step
    without = loop_analysis(linear_motor, "motor.u")
    for key in ("gain_margin", "phase_margin", "wc_gain", "wc_phase"):
        assert with_sat[key] == pytest.approx(without[key], rel=1e-6), key
    assert with_sat["nonlinear"] == [{"block": "supply", "type": "Saturation", "input": [0.0],
                                      "lower": [-12.0], "upper": [12.0], "elements": ["linear"],
                                      "state": "linear"}]
    assert not with_sat["zero_gain"] and with_sat["stable"]


def test_saturated_supply_gives_zero_loop_gain_and_the_report_says_so(tmp_path):
    # 0.02 s after the step, the PI asks for more than 12 V
    assert main(["analyze", str(MOTOR), "--loop", "motor.u", "--at", "0.12",
                 "--out", str(tmp_path)]) == 0
    loop = json.loads((tmp_path / "analysis.json").read_text())["loop"]
    assert loop["zero_gain"] and loop["nonlinear"][0]["state"] == "saturated"
    assert loop["nonlinear"][0]["input"][0] > 12.0
    assert loop["verdict"] == "marginal"  # the integrator, cut off from the loop, is open
    report = (tmp_path / "report.md").read_text()
    assert "**The loop gain at `motor.u` is zero at this operating point**" in report
    assert "`supply` (Saturation) is **saturated** here" in report
    assert not (tmp_path / "bode.png").exists()  # no Bode plot of a zero


def test_a_signal_on_no_loop_is_an_error_naming_it(capsys):
    d = blocks.load_diagram(MOTOR)
    with pytest.raises(DiagramError, match="'ref.y' lies on no loop"):
        blocks.to_control(d, loop="ref.y")
    with pytest.raises(DiagramError, match="'motor.z' is not a port of LTISystem 'motor'"):
        blocks.to_control(d, loop="motor.z")
    with pytest.raises(DiagramError, match="no block 'nomotor'"):
        blocks.to_control(d, inputs=["nomotor.y"], outputs=["motor.y"])
    assert main(["analyze", str(MOTOR), "--loop", "ref.y", "--out", "/nonexistent/x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "lies on no loop" in err[0]
    assert main(["analyze", str(MOTOR), "--io", "ref.y-motor.y"]) == 2
    assert "--io expects IN:OUT" in capsys.readouterr().err


def slow_controller_text() -> str:
    """The linear motor loop with its PI at 50 Hz (every: 2) and the motor at 100 Hz."""
    import re

    return re.sub(r"^(  (err|kp|ki|integ|pi): +\{type: \w+, params: \{[^}]*\})\}",
                  r"\1, every: 2}", motor_text(saturation=False), flags=re.M)


def test_multirate_loop_is_lifted_to_the_slowest_period():
    """PI at 50 Hz, motor at 100 Hz: over the controller's period the motor sees its voltage
    held for two ticks, i.e. the ZOH at 0.02 s, and the PI integrates with dt = 0.02 s, so the
    lifted loop is C(z)·P(z) at T = 0.02 s."""
    d = diagram_from_text(slow_controller_text())
    assert d.rate_period == 2 and d.blocks["integ"].every == 2 and d.blocks["motor"].every == 1
    L = blocks.to_control(d, loop="motor.u")
    assert L.dt == pytest.approx(0.02)
    C, P = direct_loop(0.02)
    z = np.exp(1j * OMEGA / 2 * 0.02)   # below the slow Nyquist frequency
    np.testing.assert_allclose(np.ravel(L(z)), np.ravel((C * P)(z)), rtol=1e-9)
    G = blocks.to_control(d, inputs=["ref.y"], outputs=["motor.y"])
    np.testing.assert_allclose(np.ravel(G(z)), np.ravel(control.feedback(C * P, 1)(z)), rtol=1e-9)
    # the lifted map starts where every block runs: not at an odd tick
    with pytest.raises(DiagramError, match="inside a period of the diagram's slowest rate"):
        blocks.to_control(d, loop="motor.u", at=0.01)
    # the one-step export without points still refuses, naming the slow block
    with pytest.raises(DiagramError, match="single-rate diagrams only") as exc:
        blocks.to_control(d)
    assert exc.value.block == "err" and exc.value.param == "every"


@pytest.mark.filterwarnings("ignore:stability_margins")
def test_cli_json_has_loop_and_io_as_python_control_gives_them(tmp_path, capsys):
    assert main(["analyze", str(MOTOR), "--loop", "motor.u", "--io", "ref.y:motor.y",
                 "--io", "ref.y:err.y", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "analysis.json").read_text())
    C, P = direct_loop(0.01)
    gm, pm, _, w_gm, w_pm, _ = control.stability_margins(C * P)
    loop = data["loop"]
    assert loop["signal"] == "motor.u" and loop["stable"] is True
    assert [loop["gain_margin"], loop["phase_margin"], loop["wc_gain"], loop["wc_phase"]] == \
        pytest.approx([gm, pm, w_gm, w_pm], rel=1e-6)
    closed = control.feedback(C * P, 1)
    wn, zeta, poles = control.damp(closed, doprint=False)
    order = np.argsort(wn)
    got = sorted(loop["closed_loop_poles"], key=lambda p: p["wn"])
    np.testing.assert_allclose([p["wn"] for p in got], wn[order], rtol=1e-7)
    np.testing.assert_allclose([p["zeta"] for p in got], zeta[order], rtol=1e-7)
    np.testing.assert_allclose([p["time_constant"] for p in got], 1 / (wn * zeta)[order], rtol=1e-7)
    speed, error = data["io"]
    assert (speed["input"], speed["output"]) == ("ref.y", "motor.y")
    info = control.step_info(closed)
    for key in ("RiseTime", "SettlingTime", "Overshoot", "Peak"):
        assert speed["step_info"][key] == pytest.approx(info[key], rel=1e-6), key
    assert speed["dc_gain"] == pytest.approx(1.0, rel=1e-9)  # the integrator: no offset
    assert error["dc_gain"] == pytest.approx(0.0, abs=1e-9)
    assert error["step_info"]["SettlingTime"] is None         # 2 % of a final 0: undefined
    report = (tmp_path / "report.md").read_text()
    assert "## The loop at `motor.u`" in report and "| phase margin | 60.58° at 5.301 rad/s |" in report
    assert "| `ref.y` → `motor.y` | yes | 1 |" in report
    for png in ("bode.png", "nyquist.png", "step.png"):
        assert (tmp_path / png).stat().st_size > 5000, png
    out = capsys.readouterr().out
    assert "loop at motor.u: gain margin 34.01 at 44.43 rad/s, phase margin 60.58° at 5.301 rad/s" in out


@pytest.mark.filterwarnings("ignore:stability_margins")
def test_vector_loop_margins_loop_at_a_time():
    """The LQR example's loop at its gain output, 3 channels: each channel's loop with the
    others closed is that axis's K_i·P_i (the axes are decoupled)."""
    d = blocks.load_diagram(ROOT / "diagrams/example_lqr.yaml")
    loop = loop_analysis(d, "K.y")
    assert loop["width"] == 3 and len(loop["channels"]) == 3
    P = control.c2d(control.ss([[0, 1], [0, 0]], [[0], [1]], np.eye(2), 0), d.T, method="zoh")
    K = np.asarray(d.blocks["K"].K)
    axis = K[:1, :2] * P   # u = K (r − x) on the first axis
    _, pm, _, _, w_pm, _ = control.stability_margins(axis)
    for ch in loop["channels"]:
        assert ch["phase_margin"] == pytest.approx(pm, rel=1e-6)
        assert ch["wc_phase"] == pytest.approx(w_pm, rel=1e-6)
    L = blocks.to_control(d, loop="K.y")
    closed = control.feedback(L, np.eye(3))
    exact = blocks.to_control(d, linear=True)
    np.testing.assert_allclose(np.sort_complex(control.poles(closed)),
                               np.sort_complex(control.poles(exact)), atol=1e-9)


def test_minimal_realisation_removes_what_the_loop_does_not_see():
    sys = control.ss(np.diag([0.5, 0.9, 1.0]), [[1.0], [0.0], [1.0]], [[1.0, 1.0, 0.0]], 0, 0.1)
    reduced = minimal(sys)   # state 2 is not reached, state 3 not seen
    assert reduced.nstates == 1
    z = np.exp(1j * np.linspace(0.1, 3, 20))
    np.testing.assert_allclose(np.asarray(reduced(z)).ravel(), np.asarray(sys(z)).ravel(), rtol=1e-12)


def test_operating_point_given_as_a_state_and_as_a_time():
    d = blocks.load_diagram(MOTOR)
    x = blocks.initial_state(d)
    by_state = blocks.to_control(d, inputs=["ref.y"], outputs=["motor.y"], at=x)
    by_time = blocks.to_control(d, inputs=["ref.y"], outputs=["motor.y"], at=0.0)
    np.testing.assert_allclose(by_state.A, by_time.A, atol=1e-12)
    with pytest.raises(DiagramError, match="state vector of 2 values"):
        blocks.to_control(d, inputs=["ref.y"], outputs=["motor.y"], at=[0.0, 0.0])
    with pytest.raises(ValueError, match="linear system"):
        blocks.to_control(d, loop="motor.u", linear=False)


def test_nonlinear_linearisation_agrees_with_python_control_linearize():
    """The motor loop with its Saturation at t = 1 s (after the step, in the linear range): the
    points' central differences against control.linearize of the whole one-step map (forward
    differences) about the run's state there."""
    from blocks.analysis.linearize import operating_point

    d = blocks.load_diagram(MOTOR)
    op = operating_point(d, 1.0)
    full = control.linearize(blocks.to_control(d), op.x, op.u, t=op.t, copy_names=True)
    G = blocks.to_control(d, inputs=["ref.y"], outputs=["motor.y"], at=1.0)
    keep = [i for i, s in enumerate(full.state_labels) if "primed" not in s]
    assert G.state_labels == [full.state_labels[i] for i in keep]
    np.testing.assert_allclose(G.A, full.A[np.ix_(keep, keep)], atol=1e-6)
    assert np.abs(G.A - np.eye(len(keep))).max() > 0.01   # a real comparison, not of identities
    sat = loop_analysis(d, "motor.u", at=1.0)["nonlinear"][0]
    assert sat["state"] == "linear" and 4.0 < sat["input"][0] < 6.0   # ≈ 5 V holds 0.5 rad/s


UNSTABLE_PLANT = """
name: unstable_plant
T: 0.01
duration: 2.0
blocks:
  ref:   {type: Step, params: {time: 0.5, before: 0.0, after: 1.0}}
  err:   {type: Sum, params: {signs: "+-"}}
  k:     {type: Gain, params: {K: 3.0}}
  plant: {type: LTISystem, params: {num: [1.0], den: [1.0, -1.0]}}
wires:
  - ref.y -> err.u1
  - plant.y -> err.u2
  - err.y -> k.u
  - k.y -> plant.u
"""


@pytest.mark.filterwarnings("ignore:stability_margins")
def test_an_open_loop_unstable_plant_under_proportional_control(tmp_path):
    """P = 1/(s − 1) under K = 3: L = 3·ZOH(P) has its pole outside the unit circle; the
    closed loop is stable and the gain margin is below 1 (a gain reduced by that factor makes
    it unstable: K must stay above about 1), as python-control gives them for the loop built
    directly."""
    d = diagram_from_text(UNSTABLE_PLANT)
    loop = loop_analysis(d, "k.y")
    L = 3.0 * control.c2d(control.tf([1.0], [1.0, -1.0]), d.T, method="zoh")
    gm, pm, _, w_gm, w_pm, _ = control.stability_margins(L)
    assert loop["open_loop_unstable_poles"] == 1 and loop["stable"]
    assert [loop["gain_margin"], loop["phase_margin"]] == pytest.approx([gm, pm], rel=1e-6)
    assert loop["gain_margin"] < 1.0
    from blocks.analysis.report import loop_report

    text = "\n".join(loop_report({"loop": loop}))
    assert "L itself has 1 pole outside the unit circle" in text and "encircles −1 1 time" in text


@pytest.mark.filterwarnings("ignore:stability_margins")
def test_loop_of_each_batch_row_against_the_analytic_margin(tmp_path):
    """The generic first-order loop with k per batch row: L = kT/(z − 1) per element (forward
    integrator), so |L| = 1 at ω = (2/T)·asin(kT/2) and the phase margin is 90° − ωT/2."""
    loop_yaml = ROOT / "tests" / "diagrams" / "first_order_loop.yaml"
    assert main(["analyze", str(loop_yaml), "--set", "batch=2", "--set", "k.K={per_row: [5, 50]}",
                 "--loop", "k.y", "--io", "r.y:y.y", "--out", str(tmp_path)]) == 0
    T = 0.01
    for row, k in enumerate((5.0, 50.0)):
        data = json.loads((tmp_path / f"row{row}" / "analysis.json").read_text())
        loop = data["loop"]
        w = 2 / T * np.arcsin(k * T / 2)
        assert loop["width"] == 2 and loop["wc_phase"] == pytest.approx(w, rel=1e-9)
        assert loop["phase_margin"] == pytest.approx(90.0 - np.degrees(w * T / 2), rel=1e-9)
        # closed loop y[n+1] = (1 − kT) y[n] + kT r: poles 1 − kT, and no offset
        np.testing.assert_allclose([p["z"] for p in loop["closed_loop_poles"]], [[1 - k * T, 0.0]] * 2,
                                   atol=1e-12)
        assert np.allclose(data["io"][0]["dc_gain"], np.eye(2), atol=1e-9)


SUBSYSTEMS = ROOT / "examples" / "subsystems"
PLANT_SUBSYSTEM = """params: {}
blocks:
  u:   {type: Inport, params: {width: 1}}
  lti: {type: LTISystem, params: {A: [[0.99]], B: [[0.01]], C: [[1.0]], D: [[0.0]], domain: discrete}}
  y:   {type: Outport}
wires:
  - u.y -> lti.u
  - lti.y -> y.u
"""


def subsystem_loop_CP():
    """The PI subsystem (K = 2, K_I = 0.5, forward-Euler integrator) and the plant of
    examples/subsystems/loop.yaml, built with python-control alone."""
    T = 0.01
    C = 2.0 + 0.5 * control.tf([T], [1.0, -1.0], T)
    P = control.tf([0.01], [1.0, -0.99], T)
    return C, P


def test_points_take_a_subsystems_port_names_as_record_does(tmp_path):
    """'ctl.u' (the controller subsystem's output) and 'plant.y' (with the plant a subsystem
    too) name the signals in their place, as in `record`."""
    C, P = subsystem_loop_CP()
    z = np.exp(1j * OMEGA[:20] * 0.01)
    d = blocks.load_diagram(SUBSYSTEMS / "loop.yaml")
    G = blocks.to_control(d, inputs=["err.y"], outputs=["ctl.u"])
    np.testing.assert_allclose(np.ravel(G(z)), np.ravel(control.feedback(C, P)(z)), rtol=1e-9)
    G = blocks.to_control(d, inputs=["ctl.e"], outputs=["ctl.u"])   # a subsystem's input
    np.testing.assert_allclose(np.ravel(G(z)), np.ravel(control.feedback(C, P)(z)), rtol=1e-9)
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "controller.yaml").write_text((SUBSYSTEMS / "lib/controller.yaml").read_text())
    (tmp_path / "lib" / "plant.yaml").write_text(PLANT_SUBSYSTEM)
    text = (SUBSYSTEMS / "loop.yaml").read_text()
    text = text.replace("  plant: {type: LTISystem, params: {A: [[0.99]], B: [[0.01]], C: [[1.0]], "
                        "D: [[0.0]], domain: discrete}}",
                        "  plant: {type: Subsystem, params: {diagram: lib/plant.yaml}}")
    assert "lib/plant.yaml" in text
    (tmp_path / "loop.yaml").write_text(text.replace("ctl/i.y]", "ctl/i.y, plant.y]"))
    d = blocks.load_diagram(tmp_path / "loop.yaml")
    assert "plant" in d.subsystems
    G = blocks.to_control(d, inputs=["err.y"], outputs=["plant.y"])
    np.testing.assert_allclose(np.ravel(G(z)), np.ravel(control.feedback(C * P, 1)(z)), rtol=1e-9)
    L = blocks.to_control(d, loop="plant.y")
    np.testing.assert_allclose(np.ravel(L(z)), np.ravel((C * P)(z)), rtol=1e-9)
    with pytest.raises(DiagramError, match="subsystem 'plant' has no port 'x'"):
        blocks.to_control(d, inputs=["err.y"], outputs=["plant.x"])


def test_cli_io_at_a_subsystems_port(tmp_path):
    C, P = subsystem_loop_CP()
    assert main(["analyze", str(SUBSYSTEMS / "loop.yaml"), "--io", "err.y:ctl.u",
                 "--out", str(tmp_path)]) == 0
    (entry,) = json.loads((tmp_path / "analysis.json").read_text())["io"]
    assert (entry["input"], entry["output"]) == ("err.y", "ctl.u")
    # C has its integrator's pole at z = 1, so C/(1 + C·P) there is 1/P(1)
    assert entry["dc_gain"] == pytest.approx(abs(1 / P(1.0)), rel=1e-9)
