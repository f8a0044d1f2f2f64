"""`blocks analyze`: files, keys, and one-line errors with exit code 2 for bad input."""
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import blocks
from blocks.analysis.analyze import analyze, analyze_rows, numbers_only
from blocks.cli import main
from blocks.core import DiagramError

ROOT = Path(__file__).resolve().parents[2]
LOOP = ROOT / "tests" / "diagrams" / "first_order_loop.yaml"  # y[n+1] = (1 − T·k)·y[n] + T·k·r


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


@pytest.mark.study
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


def _without_row(result: dict) -> dict:
    return {k: v for k, v in numbers_only(result).items() if k not in ("row", "per_row")}


@pytest.mark.study
def test_per_row_nn_and_ct_gains_give_each_row_its_own_analysis():
    """K_P of the NN and K_D of computed torque per batch row: one analysis per row, each
    that of the row's configuration alone (its values and its seed)."""
    rows = {"nn.K_P": ["100.0", "80.0"], "ct.K_D": ["20.0", "[15, 20, 25]"]}
    overrides = [f"{k}={{per_row: [{', '.join(v)}]}}" for k, v in rows.items()] + ["seed=[0, 3]"]
    d = blocks.load_diagram(ROOT / "diagrams/scheme_b.yaml", overrides)
    with pytest.raises(DiagramError, match=r"--set nn.K_P=.*'nn', parameter 'K_P': is given per "
                                           r"batch row.*analyze_rows"):
        analyze(d, measure=False)
    results = analyze_rows(d, measure=False, log=io.StringIO())
    assert [r["row"] for r in results] == [0, 1]
    assert results[1]["per_row"] == {"nn.K_P": 80.0, "ct.K_D": [15.0, 20.0, 25.0]}
    for i, result in enumerate(results):
        alone = blocks.load_diagram(ROOT / "diagrams/scheme_b.yaml",
                                    [f"{k}={v[i]}" for k, v in rows.items()] + [f"seed={[0, 3][i]}"])
        assert _without_row(result) == numbers_only(analyze(alone, measure=False))
    # the rows' gains reach their sections: another K_D for joint 1, another K_P in the NN's J
    assert [r["error_dynamics"]["joints"][0]["K_D"] for r in results] == [20.0, 15.0]
    assert [r["eta_limit"]["K_P"][0] for r in results] == [100.0, 80.0]


def test_blocks_analyze_writes_one_folder_per_row(tmp_path, capsys):
    path = str(LOOP)
    assert main(["analyze", path, "--set", "k.K={per_row: [5, 2]}", "--set", "batch=2",
                 "--out", str(tmp_path)]) == 0
    found = [json.loads((tmp_path / f"row{i}" / "analysis.json").read_text())["linearised"]
             for i in range(2)]
    # each row's one-step map is its own: eigenvalues 1 − T·k, T = 0.01 s
    assert [f["spectral_radius"] for f in found] == [pytest.approx(0.95, abs=1e-9), pytest.approx(0.98, abs=1e-9)]
    assert "Batch row 1 of the diagram" in (tmp_path / "row1" / "report.md").read_text()
    out = capsys.readouterr().out
    assert "row 0 (k.K = 5.0, seed 0):" in out and "row 1 (k.K = 2.0, seed 0):" in out
    # as many per-row values as the diagram's batch, or the count is the error
    assert main(["analyze", path, "--set", "k.K={per_row: [5, 2]}", "--out", str(tmp_path / "bad")]) == 2
    assert "'K': has 2 per-row values but the batch has 1 row" in capsys.readouterr().err


@pytest.mark.study
def test_rows_that_differ_only_in_their_seed_are_analysed_one_by_one():
    from blocks.analysis.analyze import has_rows
    from blocks.jung_hsia.analysis.learning import hidden_magnitude

    d = blocks.load_diagram(ROOT / "diagrams/scheme_b.yaml", ["seed=[0, 3]"])
    assert has_rows(d)  # blocks analyze then takes analyze_rows
    with pytest.raises(DiagramError, match=r"'seed'.*one seed per batch row \(0, 3\).*analyze_rows"):
        analyze(d, measure=False)
    results = analyze_rows(d, measure=False, log=io.StringIO())
    assert [r["seed"] for r in results] == [0, 3]
    for seed, result in zip((0, 3), results):
        alone = blocks.load_diagram(ROOT / "diagrams/scheme_b.yaml", [f"seed={seed}"])
        assert result["eta_limit"]["rho"] == hidden_magnitude(alone, "nn", "traj")
    assert results[0]["eta_limit"]["rho"] != results[1]["eta_limit"]["rho"]


@pytest.mark.study
def test_eta_zero_gives_a_report_that_says_the_network_does_not_learn(tmp_path):
    """η = 0 used to divide by zero in the report (the edges' distance from the diagram's η)."""
    assert main(["analyze", str(ROOT / "diagrams/scheme_b.yaml"), "--set", "nn.eta=0",
                 "--set", "duration=0.5", "--out", str(tmp_path)]) == 0
    report = (tmp_path / "report.md").read_text()
    assert "With η = 0 the network does not learn" in report
    assert "Why the literal form diverges" not in report
    assert (tmp_path / "eta_limit.png").stat().st_size > 5000


@pytest.mark.study
def test_the_report_places_the_diagrams_eta_against_the_measured_edges(tmp_path):
    from blocks.analysis.report import markdown

    assert main(["analyze", str(ROOT / "diagrams/scheme_b.yaml"), "--set", "duration=0.5",
                 "--out", str(tmp_path)]) == 0
    result = json.loads((tmp_path / "analysis.json").read_text())
    eta = result["eta_limit"]
    lit, res = eta["literal"]["measured"], eta["residual"]["measured"]
    assert lit < eta["diagram_eta"] < res  # the paper's case: between the two edges
    assert "Why the literal form diverges" in markdown(result)
    eta["diagram_eta"] = 2 * res  # above both edges: no claim that the residual form is stable
    text = markdown(result)
    assert "Why the literal form diverges" not in text
    assert "η is 2 times above the residual form's edge" in text
    assert "above the literal form's edge" in text and "(it diverges)" in text


@pytest.mark.filterwarnings("ignore:stability_margins")
def test_a_multirate_diagram_gets_its_points_and_says_why_the_one_step_map_is_left_out(
        tmp_path, capsys):
    """sampled_data: controller 1/(z − 0.9) at 0.1 s on a 0.02 s tick, so the one-step map
    has held outputs as hidden states and is not analysed, while the loop at err.y, lifted to
    0.1 s, is C(z)·P(z) with P the plant c2d'ed (ZOH) at the slow period."""
    import control

    assert main(["analyze", str(ROOT / "diagrams/sampled_data.yaml"), "--loop", "err.y",
                 "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "analysis.json").read_text())
    assert "single-rate" in data["linearised"]["left_out"]
    C = control.tf([1.0], [1.0, -0.9], 0.1)
    P = control.c2d(control.tf([0.5], [0.1, 1.0]), 0.1, "zoh")
    gm, pm, _, w_gm, w_pm, _ = control.stability_margins(C * P)
    loop = data["loop"]
    assert loop["nyquist_frequency"] == pytest.approx(np.pi / 0.1)
    assert [loop["gain_margin"], loop["phase_margin"], loop["wc_gain"], loop["wc_phase"]] == \
        pytest.approx([gm, pm, w_gm, w_pm], rel=1e-6)
    report = (tmp_path / "report.md").read_text()
    assert "single-rate" in report and "## The loop at `err.y`" in report
    assert not (tmp_path / "eigenvalues.png").exists()
    assert "one-step map left out" in capsys.readouterr().out
