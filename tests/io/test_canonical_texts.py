"""A diagram's texts are keyed by one canonical form of each file's path, so the same diagram
reached by a relative path, an absolute one, one with '..' or a symlink is the same diagram to
the run cache and the sweep keys."""
from pathlib import Path

import pytest

from blocks.jung_hsia.experiments.runs import Run, execute, run_key
from blocks.io import load_diagram
from blocks.sweep import make_plan
from blocks.sweep.axes import parse_grid_option

ROOT = Path(__file__).resolve().parents[2]
NAME = "composite_ct_only.yaml"  # extends ct_only.yaml: a child and its parent


@pytest.fixture
def four_paths(tmp_path, monkeypatch):
    """The same diagram file as relative, absolute, '..' and symlinked paths (cwd: the repo)."""
    monkeypatch.chdir(ROOT)
    link_dir = tmp_path / "links"
    link_dir.mkdir()
    (link_dir / "mine.yaml").symlink_to(ROOT / "diagrams" / NAME)
    return [Path("diagrams") / NAME, ROOT / "diagrams" / NAME,
            ROOT / "diagrams" / ".." / "diagrams" / NAME, link_dir / "mine.yaml"]


def test_the_texts_keys_do_not_depend_on_the_path_taken(four_paths):
    keys = [tuple(load_diagram(p).texts) for p in four_paths]
    assert keys[0] == (str(ROOT / "diagrams" / "ct_only.yaml"), str(ROOT / "diagrams" / NAME))
    assert all(k == keys[0] for k in keys)
    assert all(tuple(load_diagram(p).files) == keys[0] for p in four_paths)


def test_errors_still_name_the_file_as_given(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("bad.yaml").write_text("T: 0.01\nblocks:\n  g: {type: Gain, params: {K: 'x'}}\n")
    with pytest.raises(Exception, match=r"^bad\.yaml:3"):
        load_diagram("bad.yaml")


def test_the_run_cache_hits_whatever_the_path(four_paths, tmp_path):
    outcomes = [execute(Run("c", p, ["duration=0.05"]), tmp_path / "runs") for p in four_paths]
    assert [o.cached for o in outcomes] == [False, True, True, True]
    assert len({run_key(Run("c", p, ["duration=0.05"]), load_diagram(p, ["duration=0.05"]))
                for p in four_paths}) == 1


def test_the_sweep_keys_do_not_depend_on_the_path(four_paths):
    grid = [parse_grid_option("seed=0:2")]
    plans = [make_plan(p, grid=grid, overrides=["duration=0.05"]) for p in four_paths]
    assert len({p.diagram_hash for p in plans}) == 1
    assert len({tuple(c.key for c in p.chunks) for p in plans}) == 1
