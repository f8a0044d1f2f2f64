"""Sweep metrics are what the diagram declares (``sweep: {metrics: ...}``, inherited through
``extends``) or what ``--metric`` gives; there is no default that names the paper's blocks."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from blocks.cli import main
from blocks.core import DiagramError
from blocks.io.spec import load_spec
from blocks.sweep import make_plan, sweep
from blocks.sweep.axes import parse_grid_option

ROOT = Path(__file__).resolve().parents[2]
LQR = ROOT / "diagrams" / "example_lqr.yaml"
SEEDS = [parse_grid_option("seed=0:2")]
PAPER = {"Ep": "traj.q_d - plant.q", "Ev": "traj.qd_d - plant.qd", "Ec": "traj.x_d - wrist.x"}


def lqr_by_hand():
    """E = Σ‖r − x‖² and U = Σ‖u‖² of example_lqr over its 1600 ticks, from the file's numbers
    by a plain recursion on python-control's ZOH discretisation of the plant (x[k+1] = Φx + Γu,
    u = K(r − x), the step r switching at 0.5 s)."""
    import control

    data = yaml.safe_load(LQR.read_text())
    p = data["blocks"]["plant"]["params"]
    plant = control.c2d(control.ss(*(np.array(p[k], float) for k in "ABC"), 0), data["T"], method="zoh")
    K = np.array(data["blocks"]["K"]["params"]["K"], float)
    step = data["blocks"]["ref"]["params"]
    x, E, U = np.zeros(6), 0.0, 0.0
    for k in range(int(round(data["duration"] / data["T"]))):
        r = np.array(step["after"] if k * data["T"] >= step["time"] else step["before"], float)
        u = K @ (r - x)
        E, U = E + (r - x) @ (r - x), U + u @ u
        x = plant.A @ x + plant.B @ u
    return E, U


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    lines = path.read_text().splitlines()
    return lines[0].split(","), np.array([[float(c) if c else np.nan for c in line.split(",")]
                                          for line in lines[1:]])


def test_blocks_sweep_of_example_lqr_measures_what_it_declares(tmp_path, capsys):
    assert main(["sweep", str(LQR), "--grid", "seed=0:2", "--out", str(tmp_path), "--no-progress"]) == 0
    header, rows = read_csv(tmp_path / "summary.csv")
    assert header == ["seed", "E", "U", "diverged_at", "terminated_at", "final_error"]
    E, U = lqr_by_hand()
    np.testing.assert_allclose(rows[:, 1], [E, E], rtol=1e-12)
    np.testing.assert_allclose(rows[:, 2], [U, U], rtol=1e-12)
    assert np.isnan(rows[:, 3]).all()
    assert f"lowest E = {E:.6g} at seed=0" in capsys.readouterr().out
    assert "Metrics over t in [0, 8) s: E = Σ‖ref.y - plant.y‖², U = Σ‖K.y‖²." in \
        (tmp_path / "summary.md").read_text()
    # the Python API: the same numbers
    table = sweep(LQR, grid=["seed=0:2"])
    for j, name in enumerate(header[1:], start=1):
        np.testing.assert_array_equal(np.asarray(table[name], float), rows[:, j])


@pytest.mark.study
def test_the_paper_diagrams_declare_their_metrics_and_children_inherit_them():
    """scheme_a and ct_only declare E_p, E_v, E_c; every diagram that extends them measures
    the same (the second half of its own run: the composite path's second period)."""
    for path in sorted((ROOT / "diagrams").glob("*.yaml")):
        if path.name in ("example_lqr.yaml", "sampled_data.yaml"):  # examples, not the paper's
            continue
        if path.name.startswith("scheme_b_controller"):  # no traj block: the controller alone,
            continue  # and the loop around its FMU, measure E_p and E_v by their own signals
        spec = load_spec(path)
        assert spec.sweep["metrics"] == PAPER, path.name
        if "type: FMU" in path.read_text():
            continue  # needs a built FMU to plan (tests/fmu)
        plan = make_plan(path, grid=SEEDS)
        assert plan.metrics.exprs == tuple(PAPER.items())
        assert (plan.metrics.start, plan.metrics.stop) == (spec.duration / 2, spec.duration)
    assert make_plan(ROOT / "diagrams" / "composite_scheme_b.yaml", grid=SEEDS).metrics.start == 16.0


def test_a_child_that_gives_a_grid_keeps_its_parents_metrics_and_one_that_gives_metrics_replaces_them(tmp_path):
    grid_only = tmp_path / "grid_only.yaml"
    grid_only.write_text(f"extends: {LQR}\nsweep:\n  grid: {{seed: '0:3'}}\n")
    plan = make_plan(grid_only)
    assert plan.names == ["seed"] and len(plan.configs) == 3
    assert plan.metrics.names == ["E", "U"] and (plan.metrics.start, plan.metrics.stop) == (0.0, 8.0)
    own = tmp_path / "own.yaml"
    own.write_text(f"extends: {LQR}\nsweep:\n  metrics: {{X1: plant.y}}\n")
    plan = make_plan(own, grid=SEEDS)
    assert plan.metrics.exprs == (("X1", "plant.y"),) and plan.metrics.start == 0.0  # window inherited


def test_metric_options_replace_the_diagrams_metrics(tmp_path, capsys):
    assert main(["sweep", str(LQR), "--grid", "seed=0:1", "--metric", "U=K.y", "--metric",
                 "Err=ref.y - plant.y", "--out", str(tmp_path), "--no-progress"]) == 0
    header, rows = read_csv(tmp_path / "summary.csv")
    assert header == ["seed", "U", "Err", "diverged_at", "terminated_at", "final_error"]
    E, U = lqr_by_hand()
    np.testing.assert_allclose(rows[0, 1:3], [U, E], rtol=1e-12)
    assert "lowest U = " in capsys.readouterr().out
    # from Python, as a mapping or as the same texts
    assert make_plan(LQR, grid=SEEDS, metrics={"U": "K.y"}).metrics.exprs == (("U", "K.y"),)
    assert make_plan(LQR, grid=SEEDS, metrics=["U=K.y"]).metrics.exprs == (("U", "K.y"),)


def _cli_error(*args) -> str:
    out = subprocess.run([sys.executable, "-m", "blocks.cli", "sweep", *map(str, args)],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    return lines[0]


def test_a_metric_of_an_unknown_signal_names_its_file_and_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"extends: {LQR}\nsweep:\n  metrics:\n    E: ref.y - plant.y\n    Q: traj.q_d - plant.y\n")
    with pytest.raises(DiagramError, match=rf"^{bad}:5:8: metric Q reads 'traj.q_d', but the diagram "
                                           r"has no block 'traj'; blocks are: ref, err, K, plant$"):
        make_plan(bad, grid=SEEDS)
    port = tmp_path / "port.yaml"
    port.write_text(f"extends: {LQR}\nsweep:\n  metrics: {{E: ref.y - plant.x}}\n")
    line = _cli_error(port, "--grid", "seed=0:1", "--out", tmp_path / "o")
    assert line.startswith(f"blocks: error: {port}:3:16: block 'plant', port 'x': unknown output port")
    line = _cli_error(LQR, "--grid", "seed=0:1", "--metric", "E=traj.q_d", "--out", tmp_path / "o")
    assert line == ("blocks: error: --metric E=traj.q_d: metric E reads 'traj.q_d', but the diagram "
                    "has no block 'traj'; blocks are: ref, err, K, plant")


def test_malformed_metrics_are_refused_where_they_are_written(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"extends: {LQR}\nsweep:\n  metrics: {{E: ref.y + plant.y}}\n")
    with pytest.raises(DiagramError, match=rf"^{bad}:3:16: metric E: write E: a.port - b.port"):
        load_spec(bad)
    bad.write_text(f"extends: {LQR}\nsweep:\n  metric: {{E: ref.y}}\n")
    with pytest.raises(DiagramError, match=rf"^{bad}:3:3: unknown key 'metric' in 'sweep'"):
        load_spec(bad)
    line = _cli_error(LQR, "--grid", "seed=0:1", "--metric", "E:ref.y", "--out", tmp_path / "o")
    assert line == "blocks: error: --metric E:ref.y: a metric is written NAME=EXPR, e.g. 'E=ref.y - plant.y'"
    for metric, words in [("seed=K.y", "metric seed has the name of a swept axis"),
                          ("final_error=K.y", "the sweep's table has a column 'final_error'"),
                          ("E=K.y*2", "metric E: write E=a.port - b.port")]:
        assert words in _cli_error(LQR, "--grid", "seed=0:1", "--metric", metric, "--out", tmp_path / "o")
    with pytest.raises(DiagramError, match="metric U is given twice"):
        make_plan(LQR, grid=SEEDS, metrics=["U=K.y", "U=plant.y"])


def test_a_diagram_without_metrics_is_one_line_that_says_how_to_declare_them(tmp_path):
    """No metric is guessed: what the error of a diagram is, only the diagram says."""
    bare = tmp_path / "bare.yaml"
    bare.write_text("\n".join(line for line in LQR.read_text().splitlines()
                              if not line.startswith(("sweep:", "  metrics:", "    E:", "    U:", "  window:"))))
    assert load_spec(bare).sweep is None
    line = _cli_error(bare, "--grid", "seed=0:2", "--out", tmp_path / "o")
    assert line.startswith(f"blocks: error: {bare}: nothing to measure: the diagram declares no metrics")
    assert "'sweep: {metrics: {E: ref.y - plant.y}}'" in line and "--metric" in line
    assert not (tmp_path / "o").exists()
    # --metric is enough
    assert main(["sweep", str(bare), "--grid", "seed=0:1", "--metric", "E=ref.y - plant.y",
                 "--out", str(tmp_path / "ok"), "--no-progress"]) == 0


def test_the_schema_describes_the_sweep_section_as_the_loader_reads_it(tmp_path):
    import jsonschema

    from blocks import catalog
    from blocks.io.located_yaml import load_located
    from blocks.io.schema import diagram_schema
    from blocks.io.spec import _plain

    validator = jsonschema.Draft202012Validator(diagram_schema(catalog.registry()))
    base = _plain(load_located(LQR.read_text(), str(LQR)))  # as the loader reads it (YAML 1.2)
    assert base["sweep"]["metrics"] == {"E": "ref.y - plant.y", "U": "K.y"}
    assert not list(validator.iter_errors(base))
    for section in ({"metrics": {"E": "ref.y + plant.y"}}, {"metrics": {"E": "ref"}},
                    {"metrics": {"2E": "ref.y"}}, {"metrics": {"E": 3}}, {"metric": {"E": "ref.y"}},
                    {"metrics": {"E": "ref.y"}, "window": [0.0]}):
        data = dict(base, sweep=section)
        assert list(validator.iter_errors(data)), section
        path = tmp_path / "d.yaml"
        path.write_text(yaml.safe_dump(data))
        if "window" not in section:  # the window is checked when a sweep is planned
            with pytest.raises(DiagramError):
                load_spec(path)
        else:
            with pytest.raises(DiagramError, match=r"d.yaml:\d+:\d+: 'window' must be \[start, stop\]"):
                make_plan(path, grid=SEEDS)
