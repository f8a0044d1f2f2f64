"""The reproduction machinery: cached runs, the paper's error measures, tables, figures.

Fast tests use 0.5 s runs; the ``slow`` ones run the paper's 8 s circle and the whole
``blocks reproduce``.
"""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blocks.core import Results, Simulator
from blocks.jung_hsia.experiments import figures, paper
from blocks.jung_hsia.experiments.metrics import tracking_metrics
from blocks.jung_hsia.experiments.reproduce import diagnostics, table
from blocks.jung_hsia.experiments.reproduce import plan as reproduce_plan
from blocks.jung_hsia.experiments.runs import Run, execute
from blocks.io import load_diagram

ROOT = Path(__file__).resolve().parents[3]
DIAGRAMS = ROOT / "diagrams"
SHORT = ["duration=0.5"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------------- run cache
def test_execute_writes_the_cache_and_serves_it_back(tmp_path):
    cache = tmp_path / "runs"
    run = Run("circle/B", DIAGRAMS / "scheme_b.yaml", SHORT)
    first = execute(run, cache)
    assert not first.cached and first.diverged_at is None and first.message == ""
    assert len(first.results) == round(0.5 / paper.T)
    summaries, archives = list(cache.glob("circle_B-*.json")), list(cache.glob("circle_B-*.npz"))
    assert len(summaries) == 1 and len(archives) == 1
    assert summaries[0].stem == archives[0].stem
    summary = json.loads(summaries[0].read_text())
    assert summary["run"] == "circle/B" and summary["diverged_at"] is None

    again = execute(run, cache)
    assert again.cached
    assert again.diverged_at is None and again.message == first.message
    assert again.seconds == pytest.approx(first.seconds)
    np.testing.assert_array_equal(again.results.t, first.results.t)
    assert set(again.results.names) == set(first.results.names)
    for name in first.results.names:
        np.testing.assert_array_equal(again.results[name], first.results[name])

    # the numbers are those of a plain simulation of the same diagram
    d = load_diagram(DIAGRAMS / "scheme_b.yaml", SHORT)
    direct = Simulator(d, seed=d.spec.seed, engine=run.engine).run(d.spec.duration)
    for name in direct.names:
        np.testing.assert_array_equal(first.results[name], direct[name])

    # other overrides are another run, not a cache hit
    other = execute(Run("circle/B", DIAGRAMS / "scheme_b.yaml", SHORT + ["nn.eta=0.03"]), cache)
    assert not other.cached
    assert len(list(cache.glob("circle_B-*.json"))) == 2
    assert not np.array_equal(other.results["plant.q"], first.results["plant.q"])


def test_execute_without_cache_and_a_seed_override():
    a = execute(Run("x", DIAGRAMS / "scheme_b.yaml", ["duration=0.1"], seed=3), None)
    b = execute(Run("x", DIAGRAMS / "scheme_b.yaml", ["duration=0.1"], seed=4), None)
    assert not a.cached and not b.cached
    assert not np.array_equal(a.results["nn.phi_p"], b.results["nn.phi_p"])
    assert a.results.meta["seeds"] == [3]


def test_divergence_is_an_outcome_and_is_cached(tmp_path):
    run = Run("literal/A", DIAGRAMS / "scheme_a.yaml", SHORT + ["nn.gradient=literal"])
    first = execute(run, tmp_path)
    assert first.diverged_at is not None and 0 < first.diverged_at < 0.5
    assert first.message.startswith("diverged at t = ")
    # the partial results stop at the divergence
    assert len(first.results) == round(first.diverged_at / paper.T) + 1
    again = execute(run, tmp_path)
    assert again.cached and again.diverged_at == first.diverged_at and again.message == first.message


# ---------------------------------------------------------------------- metrics
def synthetic_results(n=60, batch=2, seed=0, with_x=True):
    rng = np.random.default_rng(seed)
    names = ["traj.q_d", "plant.q", "traj.qd_d", "plant.qd"] + (["traj.x_d", "wrist.x"] if with_x else [])
    return Results(np.arange(n) * paper.T, {k: rng.normal(size=(n, batch, 3)) for k in names})


def test_tracking_metrics_against_numpy():
    res = synthetic_results()
    first, last = 10, 41

    def direct(a, b, row):
        d = res[a][first:last + 1, row] - res[b][first:last + 1, row]
        return float(sum(float(v @ v) for v in d))

    m = tracking_metrics(res, first, last)
    for key, (a, b) in {"Ep": ("traj.q_d", "plant.q"), "Ev": ("traj.qd_d", "plant.qd"),
                        "Ec": ("traj.x_d", "wrist.x")}.items():
        assert m[key] == pytest.approx([direct(a, b, 0), direct(a, b, 1)], rel=1e-12)
        one = tracking_metrics(res, first, last, batch=1)[key]
        assert isinstance(one, float) and one == pytest.approx(direct(a, b, 1), rel=1e-12)
    single = synthetic_results(batch=1, seed=1)
    m1 = tracking_metrics(single, 0, 59)
    assert isinstance(m1["Ep"], list) and len(m1["Ep"]) == 1  # one type whatever the batch
    assert m1["Ep"][0] == pytest.approx(float(np.sum((single["traj.q_d"] - single["plant.q"]) ** 2)))
    assert tracking_metrics(single, 0, 59, batch=0)["Ep"] == m1["Ep"][0]


def test_tracking_metrics_options_and_errors():
    res = synthetic_results(with_x=False)
    assert set(tracking_metrics(res, 0, 9)) == {"Ep", "Ev"}  # no wrist signals recorded
    with pytest.raises(ValueError, match="window"):
        tracking_metrics(res, 0, len(res))
    # other signal names: comparing a signal with itself gives 0
    m = tracking_metrics(res, 0, 9, q_d="plant.q", qd_d="plant.qd", batch=0)
    assert m == {"Ep": 0.0, "Ev": 0.0}


def test_paper_window_is_the_second_period():
    assert paper.second_period(paper.CIRCLE_PERIOD) == (800, 1599)
    assert paper.second_period(paper.COMPOSITE_PERIOD) == (3200, 6399)


# ---------------------------------------------------------------------- tables
def cells(markdown: str, label: str) -> list[str]:
    for line in markdown.splitlines():
        parts = [c.strip() for c in line.strip().strip("|").split("|")]
        if parts[0] == label:
            return parts[1:]
    raise AssertionError(f"no row {label!r} in\n{markdown}")


def test_table_formats_values_and_divergence():
    ours = {"CT": {"Ep": 61.91140646, "Ev": 20.16, "Ec": 20.62},
            "A": {"Ep": 0.0105313868, "Ev": 0.44324, "Ec": 0.0020425},
            "B": {"diverged_at": 0.015, "message": "diverged at t = 0.015 s (tick 3): ..."},
            "C": {"Ep": 0.027352, "Ev": 7.38175, "Ec": 0.006129}}
    md = table(ours, paper.TABLE1, ("Ep", "Ev", "Ec"), "Table 1")
    assert md.startswith("# Table 1")
    ep = cells(md, "E_p")
    assert ep == ["61.91", "0.01053", str(paper.TABLE1["A"]["Ep"]), "diverged at t = 0.015 s",
                  str(paper.TABLE1["B"]["Ep"]), "0.02735", str(paper.TABLE1["C"]["Ep"])]
    for key in ("E_v", "E_c"):
        assert cells(md, key)[3] == "diverged at t = 0.015 s"
    assert cells(md, "η")[1:] == [str(paper.TABLE1[s]["eta"]) for s in "AABBCC"]
    # Table 2 prints no E_v: the paper's cells are dashes, ours are numbers
    md2 = table(ours, paper.TABLE2, ("Ep", "Ev"), "Table 2")
    ev = cells(md2, "E_v")
    assert ev[2] == ev[4] == ev[6] == "–"
    assert ev[1] == f"{ours['A']['Ev']:.4g}"


def test_diagnostics_formats_divergence():
    div = lambda t: {"diverged_at": t, "message": f"diverged at t = {t:g} s"}  # noqa: E731
    ok = lambda ep: {"Ep": ep, "Ev": 10 * ep, "Ec": ep / 10}  # noqa: E731
    metrics = {
        "literal": {"A": div(0.02), "B": div(0.015), "C": ok(0.5)},
        "frozen_after_cycle_1": {"A": ok(146.0), "B": ok(12.9), "C": div(6.5)},
        "circle": {"CT": ok(61.9), "A": ok(0.0105), "B": ok(0.00625), "C": div(5.075)},
        "scheme_C_seeds": {"0": div(5.075), "1": ok(0.01), "2": div(7.25)},
        "scheme_C_eta": {"0.05": div(5.075), "0.02": ok(0.027)},
        "eps_ddot_differenced": {"B": div(1.5), "B_literal": ok(2.0)},
    }
    md = diagnostics(metrics)
    lines = md.splitlines()
    assert "- Scheme A: diverged at t = 0.02 s" in lines
    assert "- Scheme B: diverged at t = 0.015 s" in lines
    assert "- Scheme C: 0.5 (E_p)" in lines
    assert cells(md, "Scheme C") == ["diverged at t = 6.5 s"] * 3 + ["diverged at t = 5.075 s"]
    assert cells(md, "Scheme A") == ["146", "1460", "14.6", "0.0105"]
    assert cells(md, "2") == ["diverged at t = 7.25 s"] * 3
    assert "2 of 3 seeds diverged (|ε| > the diagram's limit)." in lines
    assert cells(md, "0.02") == ["0.027", "0.27", "0.0027"]
    assert cells(md, "plant q̈ output (default)") == ["0.00625", "0.0625", "0.000625"]
    assert cells(md, "Differencer on q̇") == ["diverged at t = 1.5 s"] * 3
    assert cells(md, "Differencer on q̇, literal form") == ["2", "20", "0.2"]


# ---------------------------------------------------------------------- figures
@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    cache = tmp_path_factory.mktemp("short_runs")
    runs = {"A": Run("circle/A", DIAGRAMS / "scheme_a.yaml", SHORT),
            "B": Run("circle/B", DIAGRAMS / "scheme_b.yaml", SHORT),
            "composite": Run("composite/B", DIAGRAMS / "composite_scheme_b.yaml", SHORT)}
    return {k: execute(r, cache).results for k, r in runs.items()}


def assert_png(path: Path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert width > 300 and height > 200
    assert len(data) > 10_000  # not an empty canvas


def test_figures_write_pngs(short_runs, tmp_path):
    circle = {"A": short_runs["A"], "B": short_runs["B"]}
    p4 = figures.fig4_circle(circle, tmp_path / "fig4.png")
    p5 = figures.fig5_joint_errors(circle, tmp_path / "fig5.png")
    p6 = figures.fig6_composite(short_runs["composite"], tmp_path / "fig6.png")
    for p, name in ((p4, "fig4.png"), (p5, "fig5.png"), (p6, "fig6.png")):
        assert p == tmp_path / name
        assert_png(p)


# ---------------------------------------------------------------------- slow: the paper
# These read the session's one reproduction (conftest.py); its numbers are pinned in
# test_headline_numbers.py.
def ep_or_inf(outcome) -> float:
    if outcome.diverged_at is not None:
        return math.inf
    return tracking_metrics(outcome.results, *paper.second_period(paper.CIRCLE_PERIOD), batch=0)["Ep"]


@pytest.fixture(scope="module")
def circle_runs(reproduction):
    cache = reproduction[0] / "runs"
    planned = {r.name: r for r in reproduce_plan(DIAGRAMS)}  # with the reproduction's engine
    runs = {k: planned[f"circle/{k}"] for k in ("CT", "A", "B", "C")}
    outcomes = {k: execute(r, cache) for k, r in runs.items()}
    assert all(o.cached for o in outcomes.values())  # the reproduction's own runs
    return outcomes


@pytest.mark.slow
def test_table1_ordering(reproduction, circle_runs):
    """Table 1's E_p ordering B < A < C. At the paper's η = 0.05 our Scheme C diverges (seed 0;
    see diagnostics.md), so there the ordering holds only with C's E_p = inf; the real check is
    with C at η = 0.02 (a row of the batched η diagnostic), where it converges."""
    ep = {k: ep_or_inf(o) for k, o in circle_runs.items()}
    c002 = reproduction[1]["scheme_C_eta"]["0.02"]
    for o in circle_runs.values():
        assert o.diverged_at is not None or len(o.results) == round(8.0 / paper.T)
    assert circle_runs["A"].diverged_at is None and circle_runs["B"].diverged_at is None
    assert circle_runs["C"].diverged_at is not None  # if this changes, README's findings must
    assert ep["B"] < ep["A"] < ep["C"]
    assert "diverged_at" not in c002
    ep["C@0.02"] = c002["Ep"]
    assert ep["B"] < ep["A"] < ep["C@0.02"] < math.inf
    # the paper's measures are sums over 800 samples: all three NN schemes track to a few
    # milliradians, far below computed torque alone
    assert ep["CT"] > 100 * ep["C@0.02"]


@pytest.mark.slow
def test_literal_gradient_diverges_at_once_residual_does_not(reproduction, circle_runs):
    for scheme in "AB":
        assert reproduction[1]["literal"][scheme]["diverged_at"] < 0.1
        residual = circle_runs[scheme]
        assert residual.diverged_at is None and len(residual.results) == round(8.0 / paper.T)


@pytest.mark.slow
def test_blocks_reproduce_cli(reproduction):
    """The command itself, on the session's reproduction folder: every run is served from the
    cache (the same key from a fresh process), the tables and figures are written again."""
    out = reproduction[0]
    for name in ("table1.md", "fig4.png", "fig2.svg"):
        (out / name).unlink()
    proc = subprocess.run([sys.executable, "-m", "blocks", "reproduce", "--out", str(out),
                           "--no-progress"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    progress = [l for l in proc.stdout.splitlines() if l.startswith("[")]
    runs = [l for l in progress if re.match(r"^\[\s*\d+/22\]", l)]
    sweeps = [l for l in progress if l.startswith("[sweep]")]
    assert len(runs) == 22 and len(sweeps) == 13, proc.stdout
    assert all("cached" in l for l in progress), proc.stdout
    for name in ("table1.md", "table2.md", "diagnostics.md", "metrics.json",
                 "fig1.svg", "fig2.svg", "fig3.svg", "fig4.png", "fig5.png", "fig6.png"):
        assert (out / name).is_file(), name
    assert 'id="block-plant"' in (out / "fig2.svg").read_text()  # Figure 2 drawn from scheme_b.yaml
    for name in ("fig4.png", "fig5.png", "fig6.png"):
        assert_png(out / name)
    metrics = json.loads((out / "metrics.json").read_text())
    for group, labels in (("circle", "CT A B C"), ("composite", "CT A B C"), ("literal", "A B C")):
        assert set(labels.split()) <= set(metrics[group]), group
        for label in labels.split():
            m = metrics[group][label]
            if "diverged_at" in m:
                assert isinstance(m["diverged_at"], float)
            else:
                assert {"Ep", "Ev", "Ec"} <= set(m) and all(v >= 0 for v in m.values())
            # the command's numbers are the in-process reproduction's
            assert m == reproduction[1][group][label]
    # the tables show what metrics.json holds
    t1 = (out / "table1.md").read_text()
    b = metrics["circle"]["B"]
    assert cells(t1, "E_p")[3] == f"{b['Ep']:.4g}"
    assert "Table 2" in (out / "table2.md").read_text()
    # the batched η sweep per scheme (README, "Per-row parameters and sweeps")
    eta = metrics["eta_sweep"]
    for s, best in (("A", 0.05), ("B", 0.02), ("C", 0.03)):
        assert best / 1.5 <= eta[s]["best_eta"] <= best * 1.5, (s, eta[s])
        assert not eta[s]["paper_near_best"], s
    assert 2.5 <= eta["A"]["Ep_ratio"] <= 4.5 and 1.4 <= eta["B"]["Ep_ratio"] <= 2.5
    assert eta["C"]["seeds"] == 5 and eta["C"]["paper_diverged"] >= 4  # "four or all five"
    assert "| B | 0.06 |" in (out / "eta_sweep.md").read_text()
    assert_png(out / "fig_eta_sweep.png")
    # Scheme C over seeds 0-9 as one batch (its ranges: test_headline_numbers)
    assert sorted(metrics["scheme_C_seeds"]) == [str(s) for s in range(10)]


# ---------------------------------------------------------------------- cache key
def test_run_key_changes_with_source_parent_diagram_and_versions(tmp_path, monkeypatch):
    """What the README claims: editing the package's source or a parent diagram is another
    run, and so are other numpy/scipy/control versions."""
    import shutil

    from blocks.core import results as results_module
    from blocks.jung_hsia.experiments import runs

    parent, child = tmp_path / "parent.yaml", tmp_path / "child.yaml"
    shutil.copy(DIAGRAMS / "scheme_a.yaml", parent)
    child.write_text("extends: parent.yaml\nblocks:\n  nn: {params: {eta: 0.06}}\n")
    run = Run("x", child)
    key = runs.run_key(run, load_diagram(child))
    assert runs.run_key(run, load_diagram(child)) == key  # deterministic

    parent.write_text(parent.read_text().replace("eta: 0.006", "eta: 0.007"))
    assert runs.run_key(run, load_diagram(child)) != key
    parent.write_text((DIAGRAMS / "scheme_a.yaml").read_text())
    assert runs.run_key(run, load_diagram(child)) == key

    src = tmp_path / "src"
    shutil.copytree(Path(runs.__file__).resolve().parents[2], src / "blocks",
                    ignore=shutil.ignore_patterns("__pycache__"))
    code = runs.code_fingerprint(src / "blocks")
    assert code == runs.code_fingerprint()  # the copy is the package
    target = src / "blocks" / "library" / "math.py"
    target.write_text(target.read_text() + "\n# an edit\n")
    results_module._fingerprint.cache_clear()
    edited = runs.code_fingerprint(src / "blocks")
    assert edited != code
    assert runs.run_key(run, load_diagram(child), code=edited) != key
    template = src / "blocks" / "fmu" / "templates" / "fmu_core.h"  # C shipped as data
    template.write_text(template.read_text() + "\n/* an edit */\n")
    results_module._fingerprint.cache_clear()
    assert runs.code_fingerprint(src / "blocks") not in (code, edited)

    versions = dict(results_module.numerical_versions(), scipy="0.0.1")
    monkeypatch.setattr(runs, "numerical_versions", lambda: versions)
    assert runs.run_key(run, load_diagram(child)) != key
