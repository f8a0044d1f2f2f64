"""Running sweeps: metrics against recorded runs, resume after SIGKILL and Ctrl-C (one thread
and several), Dask, changed diagrams."""
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import dask.distributed  # noqa: F401  (a declared test dependency: imported, never skipped)
import numpy as np
import pytest

import blocks
from blocks.cli import main
from blocks.core import DiagramError
from blocks.sweep import make_plan, run_plan, sweep
from blocks.sweep.axes import parse_grid_option

REPO = Path(__file__).resolve().parents[2]
LOOP = str(REPO / "tests" / "diagrams" / "first_order_loop.yaml")  # library blocks only
# k = 300 /s diverges at tick 7; 1 s runs (100 ticks) keep the tests short
GRID = ["k.K=5.0,300.0,2.0", "seed=0:2"]
SHORT = ["duration=1.0"]


def plan(chunk=2, diagram=LOOP, overrides=SHORT):
    return make_plan(diagram, grid=[parse_grid_option(g) for g in GRID], overrides=overrides, chunk_size=chunk)


def assert_same_table(a, b):
    assert a.dtype == b.dtype
    for name in a.dtype.names:
        np.testing.assert_array_equal(a[name], b[name])


def test_metrics_in_the_run_equal_the_recorded_history(tmp_path):
    p = plan(chunk=6)
    res = run_plan(p, tmp_path / "s", keep_history=True)
    t = res.table
    assert list(t.dtype.names) == ["k.K", "seed", "E", "U", "diverged_at", "terminated_at", "final_error"]
    diverged = ~np.isnan(t["diverged_at"])
    np.testing.assert_array_equal(diverged, t["k.K"] == 300.0)
    assert np.all(np.isnan(t["E"][diverged])) and np.all(t["diverged_at"][diverged] < 0.1)
    assert all(m.startswith("diverged at t = ") for m, d in zip(res.messages, diverged) if d)
    # the same numbers from the recorded history (e.y = r.y − y.y, and k.y = K·e.y), summed
    # here over the window, the run's second half (samples 50..99)
    (hist_file,) = (tmp_path / "s" / "histories").iterdir()
    hist = blocks.Results.load(hist_file)
    e = hist["e.y"][50:100]
    np.testing.assert_allclose(t["E"][~diverged], (e ** 2).sum(axis=(0, 2))[~diverged], rtol=1e-12)
    np.testing.assert_allclose(t["U"][~diverged], (t["k.K"] ** 2 * (e ** 2).sum(axis=(0, 2)))[~diverged],
                               rtol=1e-12)
    np.testing.assert_allclose(t["final_error"][~diverged], np.linalg.norm(hist["e.y"][-1], axis=1)[~diverged],
                               rtol=1e-12)
    csv = (tmp_path / "s" / "summary.csv").read_text().splitlines()
    assert csv[0] == "k.K,seed,E,U,diverged_at,terminated_at,final_error"
    assert csv[1].startswith("5.0,0,") and csv[1].split(",")[4] == ""       # converged: empty
    assert csv[3].startswith("300.0,0,,,0.07")                                # diverged
    assert (tmp_path / "s" / "plots" / "E_vs_k_K.png").stat().st_size > 1000
    medians = {k: np.median(t["E"][t["k.K"] == k]) for k in (5.0, 2.0)}
    best = min(medians, key=medians.get)
    assert f"Best k.K: {best} (median E {medians[best]:.4g})" in (tmp_path / "s" / "summary.md").read_text()


INTERRUPTED = str(Path(__file__).with_name("interrupted_sweep.py"))


def interrupted_sweep(signal_name: str, when: str, args: list[str], *hooks: str):
    """``blocks sweep args`` in a subprocess that sends itself SIGKILL or SIGINT at ``when``
    (see interrupted_sweep.py): (return code, stderr)."""
    proc = subprocess.run([sys.executable, INTERRUPTED, signal_name, when, *hooks, "--", "sweep", *args],
                          capture_output=True, text=True, cwd=REPO, timeout=300)  # against a hang only
    return proc.returncode, proc.stderr


@pytest.mark.parametrize("when, saved", [("saved:2", 2), ("renaming:3", 2)],
                         ids=["after-a-save", "while-writing"])
def test_resume_after_sigkill_redoes_no_finished_chunk(tmp_path, when, saved):
    """Killed after the second chunk file is in place, or with the third's temporary file
    written but not yet renamed: the resumed sweep reads the finished chunks, runs the rest
    and gives the uninterrupted table."""
    full = run_plan(plan(chunk=1, overrides=["duration=0.5"]), tmp_path / "uninterrupted")
    out = tmp_path / "killed"
    code, err = interrupted_sweep("KILL", when, [LOOP, *(f"--grid={g}" for g in GRID), "--set",
                                                 "duration=0.5", "--chunk", "1", "--out", str(out),
                                                 "--no-progress"])
    assert code == -signal.SIGKILL, err
    done = {f.name: f.stat().st_mtime_ns for f in (out / "chunks").glob("*.npz")}
    assert len(done) == saved
    partial = list((out / "chunks").glob(".*"))
    assert len(partial) == (1 if when.startswith("renaming") else 0), partial
    resumed = run_plan(plan(chunk=1, overrides=["duration=0.5"]), out)
    assert (resumed.reused, resumed.ran) == (saved, 6 - saved)
    for name, mtime in done.items():  # finished chunks were read, not rewritten
        assert (out / "chunks" / name).stat().st_mtime_ns == mtime
    assert_same_table(resumed.table, full.table)
    assert (out / "summary.csv").read_bytes() == (tmp_path / "uninterrupted" / "summary.csv").read_bytes()


# 4 chunks of 25 rows and 280,000 ticks: some 0.7 s of CPU each on the compiled engine
LONG_GRID = ["k.K=logspace(-2.5,-1.5,25)", "seed=0:4"]
LONG = ["--set", "duration=2800.0", "--chunk", "25", "--engine", "compiled"]


def long_plan():
    return make_plan(LOOP, grid=[parse_grid_option(g) for g in LONG_GRID], overrides=["duration=2800.0"],
                     chunk_size=25, engine="compiled")


@pytest.fixture(scope="module")
def long_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("long") / "uninterrupted"
    return run_plan(long_plan(), out, threads=1), out


@pytest.mark.parametrize("signal_name", ["INT", "KILL"], ids=["ctrl-c", "sigkill"])
def test_a_sweep_on_threads_stopped_half_way_resumes_with_only_what_is_missing(tmp_path, long_sweep,
                                                                               signal_name):
    """Ctrl-C or SIGKILL right after the first chunk is saved, on two threads; the other chunks
    begin once chunk 0 has been run, and run 50 times as long (some 35 s of CPU each), so the
    two begun are running then. A chunk running at Ctrl-C is dropped, not run to its end:
    finished chunks are saved before the sweep exits, so had one run on, its file would be
    there."""
    full, full_out = long_sweep
    out = tmp_path / "stopped"
    code, err = interrupted_sweep(signal_name, "saved:1",
                                  [LOOP, *(f"--grid={g}" for g in LONG_GRID), *LONG, "--threads", "2",
                                   "--out", str(out), "--no-progress"], "--first-ends-first")
    done = {f.name: f.stat().st_mtime_ns for f in (out / "chunks").glob("*.npz")}
    assert len(done) == 1, (code, err)
    if signal_name == "INT":
        assert code == 130 and err.strip().splitlines()[-1] == "blocks: interrupted", err
        assert "Traceback" not in err
        assert not list((out / "chunks").glob(".*"))  # no half-written file
    else:
        assert code == -signal.SIGKILL
    resumed = run_plan(long_plan(), out, threads=2)
    assert (resumed.reused, resumed.ran, resumed.threads) == (1, 3, 2)
    for name, mtime in done.items():  # finished chunks were read, not rewritten
        assert (out / "chunks" / name).stat().st_mtime_ns == mtime
    assert_same_table(resumed.table, full.table)
    assert (out / "summary.csv").read_bytes() == (full_out / "summary.csv").read_bytes()


def test_local_dask_cluster_gives_the_in_process_table(tmp_path):
    here = run_plan(plan(), None)
    there = run_plan(plan(), tmp_path / "dask", workers=1)
    assert there.ran == 3
    assert_same_table(there.table, here.table)


def test_a_changed_diagram_is_detected_and_not_mixed(tmp_path, capsys):
    parent = tmp_path / "loop.yaml"
    shutil.copy(LOOP, parent)
    child = tmp_path / "child.yaml"
    child.write_text("extends: loop.yaml\nblocks:\n  k: {params: {K: 5.0}}\n")
    args = ["sweep", str(child), "--grid", "k.K=5.0,2.0", "--set", "duration=0.5",
            "--out", str(tmp_path / "s")]
    assert main(args) == 0
    first = (tmp_path / "s" / "summary.csv").read_text()
    assert main(args) == 0 and "0 run, 1 already done" in capsys.readouterr().out
    child.write_text(child.read_text().replace("K: 5.0", "K: 4.0"))
    assert main(args) == 2
    assert "another version of the diagram" in capsys.readouterr().err
    # the parent of an extends chain counts too
    child.write_text(child.read_text().replace("K: 4.0", "K: 5.0"))
    assert parent.read_text().count("value: [1.0, -0.5]") == 1
    parent.write_text(parent.read_text().replace("value: [1.0, -0.5]", "value: [1.0, -0.4]"))
    assert main(args) == 2
    assert main(args + ["--restart"]) == 0 and "1 run, 0 already done" in capsys.readouterr().out
    assert (tmp_path / "s" / "summary.csv").read_text() != first


def test_python_api_returns_the_table_on_either_engine():
    grid = {"k.K": [5.0], "y.initial": [0.0, 0.5]}
    table = sweep(LOOP, grid=grid, overrides=["duration=0.5"])
    assert list(table["y.initial"]) == [0.0, 0.5] and np.all(np.isfinite(table["E"]))
    assert table["E"][0] != table["E"][1]
    compiled = sweep(LOOP, grid=grid, overrides=["duration=0.5"], engine="compiled")
    # the tick runner computes what numpy does, bit for bit (tests/codegen/test_runner.py)
    np.testing.assert_array_equal(compiled["E"], table["E"])
    with pytest.raises(DiagramError, match="cannot vary per batch row|one value for the whole batch"):
        blocks.Simulator(blocks.load_diagram(LOOP, ["y.method={per_row: [forward, backward]}"]), batch=2)
