"""The shipped examples run as a user would run them, and say what they claim."""
import subprocess
import sys
from pathlib import Path

import numpy as np

from blocks import Results

ROOT = Path(__file__).resolve().parents[1]


def test_closed_loop_example_runs_and_saves(tmp_path):
    out = subprocess.run([sys.executable, "examples/closed_loop_python.py", str(tmp_path)], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    res = Results.load(tmp_path / "p_control.npz")
    # P control of 1/(s+1) with K = 4 settles at K/(1+K)
    assert abs(res.row("plant.y")[-1, 0] - 0.8) < 1e-3
    assert (tmp_path / "p_control.png").stat().st_size > 1000


def test_batched_eta_sweep_matches_separate_runs():
    out = subprocess.run([sys.executable, "examples/eta_sweep_batched.py"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = [l for l in out.stdout.splitlines() if l.startswith("eta =")]
    assert len(lines) == 3
    # the batched row with the paper's eta is Scheme B's headline E_p (an unbatched run,
    # pinned in tests/experiments/test_headline_numbers.py), to round-off: batched numpy
    # kernels sum in another order than batch-1 ones
    batched = float(lines[2].split("E_p =")[1].split()[0])
    np.testing.assert_allclose(batched, 0.006252845611022085, rtol=1e-7)  # PINNED circle/B
