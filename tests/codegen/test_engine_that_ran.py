"""Results say which engine ran (not the one asked for), and the run caches are keyed on it:
a numpy fallback made without a compiler is never served as a compiled run, nor the reverse.
The study's diagrams are those with compiled implementations of blocks (a diagram of library
blocks runs their numpy code, in the native tick runner or not), and the run cache is the
study's."""
from __future__ import annotations

import ctypes
import json
from pathlib import Path

import numpy as np
import pytest

from blocks.codegen import build
from blocks.core import Simulator, SimulationError
from blocks.io import load_diagram
from blocks.sweep import make_plan, run_plan
from blocks.sweep.axes import parse_grid_option

ROOT = Path(__file__).resolve().parents[2]
DIAGRAMS = ROOT / "diagrams"
LOOP = ROOT / "tests" / "diagrams" / "first_order_loop.yaml"


@pytest.fixture
def no_compiler(monkeypatch, tmp_path):
    """A machine without a C compiler: $CC missing and an empty library cache."""
    def without():
        monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
        monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path / "empty-cache"))
        monkeypatch.setattr(build, "_noticed", set())

    def with_one():
        monkeypatch.undo()
    return without, with_one


def _meta(name, engine, overrides=(), steps=20):
    sim = Simulator(load_diagram(DIAGRAMS / f"{name}.yaml", list(overrides)), engine=engine)
    return sim.run(steps=steps, progress=False).meta


@pytest.mark.study
def test_a_compiled_run_without_a_compiler_says_it_ran_numpy(no_compiler, capsys):
    without, _ = no_compiler
    without()
    meta = _meta("ct_only", "compiled")
    assert meta["engine"] == "numpy" and meta["engine_requested"] == "compiled"
    assert meta["tick_loop"] == "python" and "engines" not in meta
    assert "compiled engine unavailable, using numpy" in capsys.readouterr().err


@pytest.mark.study
def test_a_compiled_run_with_a_compiler_says_so():
    meta = _meta("ct_only", "compiled")
    assert meta["engine"] == meta["engine_requested"] == "compiled"
    assert meta["tick_loop"] == "native" and "engines" not in meta
    meta = _meta("ct_only", "numpy")
    assert (meta["engine"], meta["engine_requested"], meta["tick_loop"]) == ("numpy", "numpy", "python")


@pytest.mark.study
def test_blocks_that_fall_back_alone_are_named():
    from blocks.jung_hsia.compiled.nn import MAX_HIDDEN

    # a network too large for the C runs on numpy while the robot blocks run compiled
    meta = _meta("scheme_b", "compiled", [f"nn.hidden={MAX_HIDDEN + 1}"], steps=3)
    assert meta["engine"] == "mixed"
    assert meta["engines"] == {"plant": "compiled", "ct": "compiled", "wrist": "compiled", "nn": "numpy"}
    assert meta["tick_loop"] == "python"


@pytest.mark.study
def test_which_engine_ran_is_read_without_cpython_internals(monkeypatch):
    """A compiled kernel is known by the native form job_call gives it (its documented
    ``native_kernel``), not by ctypes' private ``_CFuncPtr`` class: the same metadata
    without that name (before: AttributeError)."""
    from blocks.jung_hsia.compiled.engine import compiled_library
    from blocks.codegen.native_kernels import kernel_library
    from blocks.jung_hsia.compiled.nn import MAX_HIDDEN
    from blocks.codegen.runner import runner_library

    compiled_library(), runner_library(), kernel_library()  # first: ctypes loads with that class
    monkeypatch.delattr(ctypes, "_CFuncPtr")
    assert _meta("ct_only", "compiled")["engine"] == "compiled"
    assert _meta("scheme_b", "compiled", ["nn.freeze_after=0.01"], steps=3)["engine"] == "compiled"
    meta = _meta("scheme_b", "compiled", [f"nn.hidden={MAX_HIDDEN + 1}"], steps=3)
    assert meta["engines"] == {"plant": "compiled", "ct": "compiled", "wrist": "compiled", "nn": "numpy"}


def _cached(tmp_path):
    from blocks.jung_hsia.experiments.runs import Run, execute

    run = Run("ct", DIAGRAMS / "ct_only.yaml", ["duration=0.1"], engine="compiled")
    return execute(run, tmp_path / "runs")


@pytest.mark.study
def test_the_run_cache_does_not_serve_a_numpy_fallback_as_compiled(no_compiler, tmp_path):
    without, with_one = no_compiler
    without()
    fallback = _cached(tmp_path)
    assert not fallback.cached and fallback.results.meta["engine"] == "numpy"
    assert _cached(tmp_path).cached  # the same machine again: a hit
    with_one()
    compiled = _cached(tmp_path)
    assert not compiled.cached and compiled.results.meta["engine"] == "compiled"
    without()  # and a compiled entry is not served where the run would be numpy
    again = _cached(tmp_path)
    assert again.cached and again.results.meta["engine"] == "numpy"
    assert np.array_equal(again.results["plant.q"], fallback.results["plant.q"])


@pytest.mark.study
def test_sweep_chunks_are_keyed_on_the_engine_that_runs(no_compiler, tmp_path):
    without, with_one = no_compiler
    grid = [parse_grid_option("seed=0:2")]

    def plan():
        return make_plan(DIAGRAMS / "scheme_b.yaml", grid=grid, overrides=["duration=0.05"],
                         engine="compiled")
    without()
    first = run_plan(plan(), tmp_path / "sweep", threads=1)
    assert first.ran == 1 and first.reused == 0
    with_one()
    second = run_plan(plan(), tmp_path / "sweep", threads=1)
    assert second.ran == 1 and second.reused == 0  # the numpy chunk is not reused
    assert run_plan(plan(), tmp_path / "sweep", threads=1).reused == 1
    recorded = {}
    for path in (tmp_path / "sweep" / "chunks").glob("*.npz"):
        with np.load(path) as data:
            meta = json.loads(str(data["meta"]))
        recorded[meta["runs_on"]] = meta["engine"]
    assert recorded == {"numpy": "numpy", "compiled": "compiled"}


def test_a_worker_that_runs_another_engine_is_refused(tmp_path):
    plan = make_plan(LOOP, grid=[parse_grid_option("seed=0:2")], overrides=["duration=0.05"], engine="compiled")
    assert plan.runs_on == "compiled"
    plan.runs_on = "numpy"  # as planned on a machine without a compiler, run on one with one
    with pytest.raises(SimulationError, match="worker runs the compiled engine where this "
                                              "process runs numpy"):
        run_plan(plan, tmp_path / "sweep", threads=1)
    assert not list((tmp_path / "sweep" / "chunks").glob("*.npz"))


@pytest.mark.study
def test_the_reproduction_keys_its_analyses_on_the_engine_they_run_on(no_compiler):
    from blocks.jung_hsia.experiments.analysis_runs import analysis_key

    without, _ = no_compiler
    path = DIAGRAMS / "scheme_b.yaml"
    diagram = load_diagram(path)
    with_c = analysis_key(path, diagram)  # the analysis runs compiled here
    without()
    assert analysis_key(path, diagram) != with_c  # and numpy here: not the same numbers
