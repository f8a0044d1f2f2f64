"""Eq. 5 numbers: analytic values for the paper's gains and python-control's own functions."""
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
