"""The analysis examples run as scripts and print what they claim."""
import re
import subprocess
import sys
from pathlib import Path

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
