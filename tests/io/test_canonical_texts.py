"""A diagram's texts are keyed by one canonical form of each file's path, so the same diagram
reached by a relative path, an absolute one, one with '..' or a symlink is the same diagram to
the run cache (the study's) and the sweep keys."""
import shutil
from pathlib import Path

import pytest

from blocks.io import load_diagram
from blocks.sweep import make_plan
from blocks.sweep.axes import parse_grid_option

LOOP = Path(__file__).resolve().parents[1] / "diagrams" / "first_order_loop.yaml"
NAME = "child.yaml"  # extends loop.yaml: a child and its parent


@pytest.fixture
def project(tmp_path, monkeypatch):
    """A folder (the working one) with diagrams/loop.yaml and diagrams/child.yaml."""
    root = (tmp_path / "project").resolve()
    (root / "diagrams").mkdir(parents=True)
    shutil.copy(LOOP, root / "diagrams" / "loop.yaml")
    (root / "diagrams" / NAME).write_text("extends: loop.yaml\nblocks:\n  k: {params: {K: 4.0}}\n")
    monkeypatch.chdir(root)
    return root


@pytest.fixture
def four_paths(project, tmp_path):
    """The same diagram file as relative, absolute, '..' and symlinked paths (cwd: the project)."""
    link_dir = tmp_path / "links"
    link_dir.mkdir()
    (link_dir / "mine.yaml").symlink_to(project / "diagrams" / NAME)
    return [Path("diagrams") / NAME, project / "diagrams" / NAME,
            project / "diagrams" / ".." / "diagrams" / NAME, link_dir / "mine.yaml"]


def test_the_texts_keys_do_not_depend_on_the_path_taken(four_paths, project):
    keys = [tuple(load_diagram(p).texts) for p in four_paths]
    assert keys[0] == (str(project / "diagrams" / "loop.yaml"), str(project / "diagrams" / NAME))
    assert all(k == keys[0] for k in keys)
    assert all(tuple(load_diagram(p).files) == keys[0] for p in four_paths)


def test_errors_still_name_the_file_as_given(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("bad.yaml").write_text("T: 0.01\nblocks:\n  g: {type: Gain, params: {K: 'x'}}\n")
    with pytest.raises(Exception, match=r"^bad\.yaml:3"):
        load_diagram("bad.yaml")


@pytest.mark.study
def test_the_run_cache_hits_whatever_the_path(four_paths, tmp_path):
    from blocks.jung_hsia.experiments.runs import Run, execute, run_key

    outcomes = [execute(Run("c", p, ["duration=0.05"]), tmp_path / "runs") for p in four_paths]
    assert [o.cached for o in outcomes] == [False, True, True, True]
    assert len({run_key(Run("c", p, ["duration=0.05"]), load_diagram(p, ["duration=0.05"]))
                for p in four_paths}) == 1


def test_the_sweep_keys_do_not_depend_on_the_path(four_paths):
    grid = [parse_grid_option("seed=0:2")]
    plans = [make_plan(p, grid=grid, overrides=["duration=0.05"]) for p in four_paths]
    assert len({p.diagram_hash for p in plans}) == 1
    assert len({tuple(c.key for c in p.chunks) for p in plans}) == 1
