"""The run cache and the sweep chunk keys hold what an FMU block reads: the FMU file's resolved
path and its sha256, so a rebuilt or replaced FMU at the same path is a cache miss, and one FMU
reached by a relative and by an absolute path is one key. The run cache is the study's
(blocks.jung_hsia.experiments.runs), the sweep keys the toolkit's."""
from __future__ import annotations

import numpy as np
import pytest

from blocks.fmu.lti import export_lti_fmu
from blocks.io import load_diagram
from blocks.sweep import make_plan
from blocks.sweep.axes import parse_grid_option

DT = 0.01  # s
DIAGRAM = f"""T: {DT}
duration: 0.05
blocks:
  u:   {{type: Constant, params: {{value: [1.0]}}}}
  fmu: {{type: FMU, params: {{path: unset.fmu}}}}
wires:
  - u.y -> fmu.u
record: [fmu.y]
sweep:
  metrics: {{Y: fmu.y}}
"""


def _gain_fmu(path, d: float):
    """A stateless FMU y = d u, written to ``path``."""
    import control

    system = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[d]], DT)
    return export_lti_fmu(system, path, fmi_version=3)


@pytest.fixture
def project(tmp_path, monkeypatch):
    """A diagram and an FMU beside it (y = 2 u); the working folder is the FMU's."""
    monkeypatch.chdir(tmp_path)
    _gain_fmu(tmp_path / "plant.fmu", 2.0)
    (tmp_path / "d.yaml").write_text(DIAGRAM)
    return tmp_path


def _run(project, path):
    from blocks.jung_hsia.experiments.runs import Run

    overrides = [f"fmu.path={path}"]
    return Run("r", project / "d.yaml", overrides), load_diagram(project / "d.yaml", overrides)


@pytest.mark.study
def test_a_replaced_fmu_at_the_same_path_is_a_run_cache_miss(project):
    from blocks.jung_hsia.experiments.runs import execute, run_key

    cache = project / "runs"
    first = execute(_run(project, "plant.fmu")[0], cache)
    assert not first.cached and first.results["fmu.y"][-1, 0, 0] == 2.0
    assert execute(_run(project, "plant.fmu")[0], cache).cached
    key = run_key(*_run(project, "plant.fmu"))
    _gain_fmu(project / "plant.fmu", 3.0)  # rebuilt in place: same path, other bytes
    assert run_key(*_run(project, "plant.fmu")) != key
    second = execute(_run(project, "plant.fmu")[0], cache)
    assert not second.cached and second.results["fmu.y"][-1, 0, 0] == 3.0


@pytest.mark.study
def test_one_fmu_by_a_relative_or_an_absolute_path_is_one_run_key(project, tmp_path_factory, monkeypatch):
    from blocks.jung_hsia.experiments.runs import run_key

    relative, absolute = run_key(*_run(project, "plant.fmu")), run_key(*_run(project, project / "plant.fmu"))
    assert relative == absolute
    elsewhere = tmp_path_factory.mktemp("elsewhere")  # the relative path now names another FMU
    _gain_fmu(elsewhere / "plant.fmu", 2.0)
    monkeypatch.chdir(elsewhere)
    assert run_key(*_run(project, "plant.fmu")) != relative


def _plan(project, path):
    return make_plan(project / "d.yaml", grid=[parse_grid_option("seed=0:2")], overrides=[f"fmu.path={path}"])


def test_a_replaced_fmu_changes_the_sweep_keys_and_its_path_is_resolved_once(project, tmp_path_factory,
                                                                            monkeypatch):
    plan = _plan(project, "plant.fmu")
    same = _plan(project, project / "plant.fmu")
    assert (same.diagram_hash, [c.key for c in same.chunks]) == (plan.diagram_hash, [c.key for c in plan.chunks])
    # the chunks carry the resolved path: a worker in another folder reads the same FMU
    spec, _, _ = plan.chunk_spec(plan.chunks[0])
    assert spec.blocks["fmu"].params["path"] == str((project / "plant.fmu").resolve())
    _gain_fmu(project / "plant.fmu", 3.0)
    replaced = _plan(project, "plant.fmu")
    assert replaced.diagram_hash != plan.diagram_hash
    assert not {c.key for c in replaced.chunks} & {c.key for c in plan.chunks}


def test_a_swept_fmu_path_keys_each_chunk_by_its_own_file(project):
    _gain_fmu(project / "other.fmu", 3.0)
    grid = [parse_grid_option("fmu.path=plant.fmu,other.fmu")]
    plan = make_plan(project / "d.yaml", grid=grid)
    keys = [c.key for c in plan.chunks]
    _gain_fmu(project / "other.fmu", 4.0)
    again = [c.key for c in make_plan(project / "d.yaml", grid=grid).chunks]
    assert len(keys) == 2 and again[0] == keys[0] and again[1] != keys[1]
