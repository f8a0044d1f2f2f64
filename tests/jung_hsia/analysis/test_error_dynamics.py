"""Eq. 5 numbers: analytic values for the paper's gains and python-control's own functions."""
from pathlib import Path
import control
import numpy as np
import pytest

from blocks.jung_hsia.analysis.error_dynamics import (error_dynamics, error_system, gains_for,
                                            joint_error_dynamics, sampled_loop_gain)

T = 0.005


def test_paper_gains_give_a_critically_damped_double_pole_at_minus_ten():
    e = joint_error_dynamics(100.0, 20.0, T)
    np.testing.assert_allclose(e["poles_s"], [[-10.0, 0.0], [-10.0, 0.0]], atol=1e-6)
    assert e["wn"] == pytest.approx(10.0, abs=1e-9)
    assert e["zeta"] == pytest.approx(1.0, abs=1e-9)
    # ZOH maps s = −10 to z = e^(−10T); the DC gain w -> ε is 1/K_P
    np.testing.assert_allclose(e["poles_z"], [[np.exp(-10 * T), 0.0]] * 2, atol=1e-6)
    assert e["dc_gain"] == pytest.approx(0.01, rel=1e-12)
    assert e["overshoot"] == pytest.approx(0.0, abs=1e-9)
    # a critically damped pair: 2 % settling at t with (1 + 10 t) e^(−10 t) = 0.02
    t = e["settling_time"]
    assert (1 + 10 * t) * np.exp(-10 * t) == pytest.approx(0.02, abs=2e-3)
    # the README's numbers
    assert e["poles_z"][0][0] == pytest.approx(0.951229, abs=5e-7)
    assert t == pytest.approx(0.586, abs=5e-4)
    assert e["phase_margin_deg"] == pytest.approx(76.3, abs=0.05)
    assert e["sampled_loop"]["phase_margin_deg"] == pytest.approx(73.4, abs=0.05)


@pytest.mark.parametrize("kp, kd", [(100.0, 20.0), (400.0, 28.0), (25.0, 4.0)])
def test_every_number_is_python_controls_own(kp, kd):
    e = joint_error_dynamics(kp, kd, T)
    sys_c = error_system(kp, kd)
    sys_d = control.c2d(sys_c, T, method="zoh")
    wn, zeta, poles = control.damp(sys_c, doprint=False)
    assert e["wn"] == wn[0] and e["zeta"] == zeta[0]
    np.testing.assert_array_equal(np.array(e["poles_s"])[:, 0], np.real(poles))
    np.testing.assert_array_equal(np.array(e["poles_z"])[:, 0], np.real(control.poles(sys_d)))
    info = control.step_info(sys_c)
    assert e["settling_time"] == info["SettlingTime"] and e["overshoot"] == info["Overshoot"]
    assert e["settling_time_discrete"] == control.step_info(sys_d)["SettlingTime"]
    assert e["bandwidth"] == control.bandwidth(sys_c)
    gm, pm, _, _, wc, _ = control.stability_margins(control.tf([kd, kp], [1, 0, 0]))
    assert e["phase_margin_deg"] == pm and e["crossover"] == wc
    _, pm_d, _, _, wc_d, _ = control.stability_margins(sampled_loop_gain(kp, kd, T))
    assert e["sampled_loop"]["phase_margin_deg"] == pm_d
    # the hold costs phase: about ω_c·T/2
    assert pm - pm_d == pytest.approx(np.degrees(wc * T / 2), rel=0.05)


@pytest.mark.parametrize("wn, zeta", [(10.0, 1.0), (20.0, 0.7), (5.0, 0.5)])
def test_gains_for_give_back_wn_and_zeta(wn, zeta):
    e = joint_error_dynamics(*gains_for(wn, zeta), T)
    assert e["wn"] == pytest.approx(wn, rel=1e-9)
    assert e["zeta"] == pytest.approx(zeta, rel=1e-9)


def test_per_joint_gains():
    e = error_dynamics([100.0, 400.0, 100.0], [20.0, 40.0, 20.0], T)
    assert not e["same_gains"]
    assert [j["wn"] for j in e["joints"]] == pytest.approx([10.0, 20.0, 10.0])


@pytest.mark.parametrize("name, at", [("ct_only", 0.0), ("scheme_b", 1.0)])
def test_eq5_comes_out_of_the_analysis_points_with_the_reports_numbers(name, at):
    """The ComputedTorque law linearised at analysis points (references -> τ) at the run's
    operating point gives D̂, D̂K_P, D̂K_D, whence the block's gains and eq. 5's numbers
    (ω_n = 10, ζ = 1, settling 0.586 s) as the section computes them from the parameters."""
    from pathlib import Path

    import blocks
    from blocks.analysis.points import feedthrough
    from blocks.jung_hsia.analysis.error_dynamics import law_linearisation

    d = blocks.load_diagram(Path(__file__).resolve().parents[3] / "diagrams" / f"{name}.yaml")
    p = law_linearisation(d, "ct", at=at)
    np.testing.assert_allclose(p["K_P"], 100.0, rtol=1e-12)
    np.testing.assert_allclose(p["K_D"], 20.0, rtol=1e-12)
    assert p["coupling"] < 1e-12
    analytic = joint_error_dynamics(100.0, 20.0, T)
    assert p["wn"][0] == pytest.approx(10.0, rel=1e-6) and p["zeta"][0] == pytest.approx(1.0, abs=1e-9)
    assert p["settling_time"][0] == pytest.approx(analytic["settling_time"], rel=1e-6)
    assert p["settling_time"][0] == pytest.approx(0.586, abs=5e-4)
    # the law's mass matrix D̂(q) is the plant model's at the operating point: not the identity
    D = feedthrough(d, ["ct.qdd_r"], ["ct.tau"], at=at, step=1.0)
    assert np.abs(D - np.diag(np.diag(D))).max() > 1e-3


def test_the_section_reports_eq5_from_the_points():
    import io
    from pathlib import Path

    import blocks
    from blocks.analysis.sections import AnalysisContext
    from blocks.jung_hsia.analysis.report import error_dynamics_report
    from blocks.jung_hsia.analysis.sections import section_error_dynamics

    d = blocks.load_diagram(Path(__file__).resolve().parents[3] / "diagrams" / "ct_only.yaml")
    ctx = AnalysisContext(0.0, 0, False, io.StringIO(), {"linearised": {"t": 0.0}})
    e = section_error_dynamics(d, ctx)["error_dynamics"]
    assert e["wn"] == 10.0 and e["from_points"]["wn"][0] == pytest.approx(e["wn"], rel=1e-9)
    text = "\n".join(error_dynamics_report({"error_dynamics": e}))
    assert "The same equation from the toolkit's analysis points" in text
    assert "K_P = 100, 100, 100 1/s²" in text and "ω_n = 10 rad/s, ζ = 1" in text


def test_a_multirate_paper_diagram_leaves_the_papers_sections_out_and_says_why(tmp_path):
    """scheme_b with the wrist every 4 ticks: no one-step map, so no section that builds on it,
    with the reason in analysis.json (before: a KeyError from deep inside)."""
    import json
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[3]
    proc = subprocess.run([sys.executable, "-m", "blocks", "analyze", str(root / "diagrams" / "scheme_b.yaml"),
                           "--set", "wrist.every=4", "--out", str(tmp_path)], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    result = json.loads((tmp_path / "analysis.json").read_text())
    assert "single-rate" in result["linearised"]["left_out"]
    assert "error_dynamics" in result["left_out_sections"]
    assert all("single-rate" in why for why in result["left_out_sections"].values())
    assert "error_dynamics" not in result
