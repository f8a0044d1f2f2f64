"""The analysis examples run as scripts and print what they claim."""
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def run(script, *args):
    out = subprocess.run([sys.executable, f"examples/{script}", *args], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.mark.slow
@pytest.mark.study  # the study's example
def test_error_dynamics_gains_are_checked_by_blocks_analyze(tmp_path):
    text = run("error_dynamics_gains.py", "20", "0.7", str(tmp_path / "a"))
    assert "K_P = 400 1/s^2, K_D = 28 1/s" in text
    wn, zeta = re.search(r"blocks analyze: wn = (\S+) rad/s, zeta = (\S+),", text).groups()
    assert float(wn) == pytest.approx(20.0, rel=1e-6) and float(zeta) == pytest.approx(0.7, rel=1e-6)
    assert (tmp_path / "a" / "report.md").is_file()


def test_lqr_example_exports_and_matches_the_scheduler():
    text = run("lqr_to_control.py")
    gap = float(re.search(r"vs the scheduler: max \|difference\| = (\S+)", text).group(1))
    assert gap < 1e-10
    assert float(re.search(r"dlqr K\| = (\S+)", text).group(1)) < 1e-4   # the gain is dlqr's, rounded


@pytest.mark.slow
@pytest.mark.study  # the study's example
def test_payload_robustness_finds_where_computed_torque_alone_fails():
    text = run("payload_robustness.py")
    radius = {float(m): float(r) for m, r in re.findall(r"payload\s+(\S+) kg: max spectral radius (\S+)", text)}
    assert radius[10.0] < radius[50.0] < 1.0 < radius[100.0]
    assert radius[100.0] == pytest.approx(1.0038, abs=1e-4)     # the README's number
    assert "loses stability at 100 kg" in text


def test_dc_motor_example_from_python_matches_the_loop_by_hand(tmp_path):
    text = run("dc_motor_pi.py", str(tmp_path))
    gap = float(re.search(r"against C\(z\)P\(z\) by hand: max relative gap (\S+)", text).group(1))
    assert gap < 1e-9
    assert "gain margin 34.01 (30.6 dB) at 44.43 rad/s, phase margin 60.58 deg at 5.301 rad/s" in text
    assert "ref -> speed: settling 0.78 s, overshoot 8.02 %" in text
    assert "at t = 0.12 s the supply is saturated: loop gain zero" in text
    for name in ("report.md", "analysis.json", "bode.png", "nyquist.png", "step.png"):
        assert (tmp_path / name).is_file(), name


def test_dc_motor_example_from_the_cli(tmp_path):
    """The command the YAML's header gives."""
    out = subprocess.run([sys.executable, "-m", "blocks", "analyze", "examples/dc_motor_pi.yaml",
                          "--loop", "motor.u", "--io", "ref.y:motor.y", "--io", "ref.y:err.y",
                          "--out", str(tmp_path)], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert "loop at motor.u: gain margin 34.01 at 44.43 rad/s, phase margin 60.58° at 5.301 rad/s; " \
           "closed loop stable" in out.stdout
    assert "ref.y -> motor.y: rise 0.25 s, settling 0.78 s, overshoot 8.015 %" in out.stdout
    assert (tmp_path / "bode.png").is_file()


def test_readme_bode_figure_is_what_the_example_draws(tmp_path):
    """examples/figures/dc_motor_bode.png (shown in the README) regenerated: the same pixels."""
    import runpy

    from matplotlib.image import imread

    example = runpy.run_path(str(ROOT / "examples" / "dc_motor_pi.py"), run_name="figure")
    fresh = example["readme_figure"](tmp_path / "bode.png")
    committed = ROOT / "examples" / "figures" / "dc_motor_bode.png"
    assert committed.stat().st_size < 60_000
    a, b = imread(committed), imread(fresh)
    assert a.shape == b.shape == (320, 448, 4)
    np.testing.assert_array_equal(a, b)
    assert a[..., :3].std() > 0.05   # a drawing, not a blank canvas
