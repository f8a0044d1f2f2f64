"""`blocks analyze`: files, keys, and one-line errors with exit code 2 for bad input."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import blocks
from blocks.analysis.analyze import analyze
from blocks.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_analyze_a_generic_diagram(tmp_path, capsys):
    assert main(["analyze", str(ROOT / "diagrams/example_lqr.yaml"), "--out", str(tmp_path),
                 "--at", "1.0"]) == 0
    data = json.loads((tmp_path / "analysis.json").read_text())
    lin = data["linearised"]
    assert lin["t"] == 1.0 and lin["stable"] and len(lin["eigenvalues"]) == 6
    # the closed loop's poles, as python-control computes them from the exact export
    import control

    exact = blocks.to_control(blocks.load_diagram(ROOT / "diagrams/example_lqr.yaml"), linear=True)
    assert lin["spectral_radius"] == pytest.approx(np.abs(control.poles(exact)).max(), abs=1e-6)
    assert "error_dynamics" not in data and "eta_limit" not in data
    assert (tmp_path / "report.md").read_text().startswith("# Linear analysis of `example_lqr`")
    assert (tmp_path / "eigenvalues.png").stat().st_size > 5000
    assert "spectral radius" in capsys.readouterr().out


def test_sections_of_a_scheme_diagram_without_the_measured_search():
    d = blocks.load_diagram(ROOT / "diagrams/scheme_b.yaml")
    r = analyze(d, measure=False)
    e = r["error_dynamics"]
    assert (e["wn"], e["zeta"]) == (pytest.approx(10.0), pytest.approx(1.0))
    np.testing.assert_allclose(e["poles_s"], [[-10, 0], [-10, 0]], atol=1e-6)
    assert len(r["payload"]["payload_mass"]) >= 9 and r["arm_loop"]["smooth_points"] >= 50
    assert r["payload"]["payload_mass"][0] == 0.0 and r["payload"]["payload_mass"][-1] == 40.0
    eta = r["eta_limit"]
    assert eta["diagram_eta"] == 0.06
    assert eta["literal"]["predicted"] < 0.06 < eta["residual"]["predicted"]
    assert set(r["sampled_loop"]["matrix_gap_ratio"]) and min(r["sampled_loop"]["matrix_gap_ratio"]) > 3.5


BAD = {
    "no_state.yaml": ("T: 0.01\nduration: 1.0\nblocks:\n  c: {type: Constant, params: {value: [1.0]}}\n"
                      "  g: {type: Gain, params: {K: 2.0}}\nwires:\n  - c.y -> g.u\n", [], "no state"),
    "lqr_at.yaml": (None, ["--at", "99"], "outside the run"),
    # x[k+1] = 1e200·x[k] overflows at the third tick: no finite state at t = 0.5 s
    "overflow.yaml": ("T: 0.01\nduration: 1.0\nblocks:\n  g: {type: Gain, params: {K: 1.0e200, width: 1}}\n"
                      "  d: {type: UnitDelay, params: {initial: 1.0}}\nwires:\n  - d.y -> g.u\n"
                      "  - g.y -> d.u\n", ["--at", "0.5"], "no finite operating point"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, name):
    text, extra, words = BAD[name]
    path = ROOT / "diagrams/example_lqr.yaml" if text is None else tmp_path / name
    if text is not None:
        path.write_text(text)
    out = subprocess.run([sys.executable, "-m", "blocks.cli", "analyze", str(path), "--out",
                          str(tmp_path / "out"), *extra], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in out.stderr
