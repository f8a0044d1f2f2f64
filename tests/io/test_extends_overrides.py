"""``extends`` (a diagram built on another file) and ``--set`` overrides."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from blocks.core import DiagramError, Simulator
from blocks.io import load_diagram, load_spec
from blocks.io.loader import diagram_from_text

PARENT = """\
name: parent
description: the base
T: 0.01
duration: 2.0
seed: 4
blocks:
  src: {type: Constant, params: {value: [1.0, 2.0]}}
  g:   {type: Gain, params: {K: 2.0, width: 2}}
  sat: {type: Saturation, params: {lower: -5.0, upper: 5.0}}
  d:   {type: UnitDelay, params: {initial: [0.5, 0.5]}}
wires:
  - src.y -> g.u
  - g.y -> sat.u
  - sat.y -> d.u
record: [g.y, sat.y]
limits: {sat.y: 100.0}
"""


@pytest.fixture
def parent(tmp_path):
    path = tmp_path / "parent.yaml"
    path.write_text(PARENT)
    return path


def child(tmp_path, text, name="child.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_child_without_changes_equals_parent(tmp_path, parent):
    d_parent = load_diagram(parent)
    d = load_diagram(child(tmp_path, "extends: parent.yaml\n"))
    assert d.name == "child"                        # the child's own name (its file name)
    assert d.T == d_parent.T and d.spec.duration == 2.0 and d.spec.seed == 4
    assert d.driver == d_parent.driver
    assert d.recorded == d_parent.recorded and d.limits == d_parent.limits
    assert d.spec.files == [str(parent), str(tmp_path / "child.yaml")]
    assert set(d.spec.texts) == set(d.spec.files)
    r1 = Simulator(d_parent).run(steps=5)
    r2 = Simulator(d).run(steps=5)
    for sig in r1.names:
        np.testing.assert_array_equal(r1[sig], r2[sig])


def test_settings_replace_the_parents(tmp_path, parent):
    d = load_diagram(child(tmp_path, "extends: parent.yaml\nname: kid\nT: 0.02\nduration: 3.0\n"
                                     "seed: [1, 2]\nbatch: 2\ndescription: changed\n"))
    assert (d.name, d.T, d.spec.duration, d.spec.seed, d.spec.batch, d.spec.description) == \
        ("kid", 0.02, 3.0, [1, 2], 2, "changed")


def test_param_merge_keeps_other_params(tmp_path, parent):
    d = load_diagram(child(tmp_path, "extends: parent.yaml\nblocks:\n  g: {params: {K: 3.0}}\n"
                                     "  sat: {type: Saturation, params: {upper: 4.0}}\n"))
    assert float(d.blocks["g"].K) == 3.0 and d.blocks["g"].width == 2   # width kept
    assert float(d.blocks["sat"].upper) == 4.0 and float(d.blocks["sat"].lower) == -5.0
    # the merged parameter is located in the child, the kept one in the parent
    assert d.blocks["g"].param_locations["K"].file == str(tmp_path / "child.yaml")
    assert d.blocks["g"].param_locations["width"].file == str(parent)
    res = Simulator(d).run(steps=2)
    np.testing.assert_allclose(res.row("sat.y")[0], [3.0, 4.0])


def test_every_can_be_merged(tmp_path, parent):
    d = load_diagram(child(tmp_path, "extends: parent.yaml\nblocks:\n  d: {every: 3}\n"))
    assert d.blocks["d"].every == 3 and np.allclose(d.blocks["d"].initial, 0.5)


def test_type_change_replaces_the_block(tmp_path, parent):
    d = load_diagram(child(tmp_path, "extends: parent.yaml\nblocks:\n"
                                     "  g: {type: Gain, params: {K: [[0, 1], [1, 0]]}}\n"
                                     "  sat: {type: Integrator, params: {method: backward}}\n"))
    assert type(d.blocks["sat"]).__name__ == "Integrator"
    # none of the Saturation's parameters survive
    assert "upper" not in d.spec.blocks["sat"].params and "lower" not in d.spec.blocks["sat"].params
    # same type, new params: merged (the width is kept and matches the 2x2 K)
    assert d.blocks["g"].width == 2
    # a different type with the old params is an error: they do not carry over silently
    with pytest.raises(DiagramError, match="unknown parameter") as info:
        load_diagram(child(tmp_path, "extends: parent.yaml\nblocks:\n"
                                     "  sat: {type: Gain, params: {K: 1.0, upper: 3}}\n", "c2.yaml"))
    assert info.value.param == "upper"


def test_new_block_and_wire(tmp_path, parent):
    d = load_diagram(child(tmp_path, "extends: parent.yaml\nblocks:\n"
                                     "  extra: {type: Gain, params: {K: -1.0}}\n"
                                     "wires: [d.y -> extra.u]\nrecord: [extra.y]\n"))
    assert d.driver[("extra", "u")] == ("d", "y")
    assert d.recorded == ("g.y", "sat.y", "extra.y")


def test_new_block_needs_type(tmp_path, parent):
    with pytest.raises(DiagramError, match="a new block needs a 'type'") as info:
        load_diagram(child(tmp_path, "extends: parent.yaml\nblocks:\n  nova: {params: {K: 1}}\n"))
    assert info.value.block == "nova"
    assert info.value.location.file == str(tmp_path / "child.yaml")
    assert info.value.location.line == 3


def test_child_wire_redrives_an_input(tmp_path, parent):
    d = load_diagram(child(tmp_path, "extends: parent.yaml\nblocks:\n"
                                     "  other: {type: Constant, params: {value: [7.0, -7.0]}}\n"
                                     "wires:\n  - other.y -> sat.u\n"))
    assert d.driver[("sat", "u")] == ("other", "y")            # no 'two drivers' error
    assert d.driver[("g", "u")] == ("src", "y")                 # the rest stays
    assert sum(1 for w in d.wires if (w.dst_block, w.dst_port) == ("sat", "u")) == 1
    res = Simulator(d).run(steps=2)
    np.testing.assert_allclose(res.row("sat.y")[0], [5.0, -5.0])
    # two child wires into one input are still two drivers
    with pytest.raises(DiagramError, match="two drivers"):
        load_diagram(child(tmp_path, "extends: parent.yaml\nwires:\n  - src.y -> sat.u\n"
                                     "  - g.y -> sat.u\n", "c2.yaml"))


def test_remove_drops_block_wires_record_and_limits(tmp_path, parent):
    d = load_diagram(child(tmp_path, "extends: parent.yaml\nremove: [sat]\nblocks:\n"
                                     "  s2: {type: Saturation, params: {lower: -1, upper: 1}}\n"
                                     "wires: [g.y -> s2.u, s2.y -> d.u]\n"))
    assert "sat" not in d.blocks
    assert all("sat" not in (w.src_block, w.dst_block) for w in d.wires)
    assert d.recorded == ("g.y",)
    assert d.limits == {}
    assert d.driver[("d", "u")] == ("s2", "y")


def test_remove_leaves_dangling_input_reported(tmp_path, parent):
    with pytest.raises(DiagramError, match="has no driver") as info:
        load_diagram(child(tmp_path, "extends: parent.yaml\nremove: [sat]\n"))
    assert (info.value.block, info.value.port) == ("d", "u")


def test_remove_unknown_block(tmp_path, parent):
    text = "extends: parent.yaml\nremove: [nothing]\n"
    with pytest.raises(DiagramError, match="cannot remove 'nothing'") as info:
        load_diagram(child(tmp_path, text))
    loc = info.value.location
    assert (loc.file, loc.line, loc.column) == (str(tmp_path / "child.yaml"), 2, 10)


def test_record_union_and_limits_merge(tmp_path, parent):
    d = load_diagram(child(tmp_path, "extends: parent.yaml\nrecord: [sat.y, d.y, src.y]\n"
                                     "limits: {sat.y: 3.0, g.y: 50.0}\n"))
    assert d.recorded == ("g.y", "sat.y", "d.y", "src.y")   # parent's first, no duplicates
    assert d.limits == {"sat.y": 3.0, "g.y": 50.0}


def test_relative_paths_are_relative_to_each_file(tmp_path, monkeypatch):
    (tmp_path / "base").mkdir()
    (tmp_path / "runs" / "deep").mkdir(parents=True)
    (tmp_path / "base" / "root.yaml").write_text(PARENT)
    (tmp_path / "runs" / "mid.yaml").write_text("extends: ../base/root.yaml\nT: 0.05\n")
    (tmp_path / "runs" / "deep" / "leaf.yaml").write_text(
        "extends: ../mid.yaml\nblocks:\n  g: {params: {K: 9.0}}\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)                     # the working directory does not matter
    d = load_diagram(tmp_path / "runs" / "deep" / "leaf.yaml")
    assert d.T == 0.05 and float(d.blocks["g"].K) == 9.0
    assert [Path(f).name for f in d.spec.files] == ["root.yaml", "mid.yaml", "leaf.yaml"]
    # a relative path given on the command line works from the working directory
    monkeypatch.chdir(tmp_path / "runs")
    assert load_diagram(os.path.join("deep", "leaf.yaml")).T == 0.05


def test_diagram_from_text_extends_relative_to_cwd(tmp_path, parent, monkeypatch):
    monkeypatch.chdir(tmp_path)
    d = diagram_from_text("extends: parent.yaml\nT: 0.5\n")
    assert d.T == 0.5 and "g" in d.blocks


def test_extends_depth_limit(tmp_path, parent):
    prev = "parent.yaml"
    for i in range(20):
        child(tmp_path, f"extends: {prev}\n", f"c{i}.yaml")
        prev = f"c{i}.yaml"
    with pytest.raises(DiagramError, match="nested more than"):
        load_diagram(tmp_path / prev)
    assert load_diagram(tmp_path / "c10.yaml").T == 0.01


def test_parent_spec_is_not_changed_by_merge(tmp_path, parent):
    spec = load_spec(parent)
    before = {k: dict(v.params) for k, v in spec.blocks.items()}
    load_diagram(child(tmp_path, "extends: parent.yaml\nblocks:\n  g: {params: {K: 5.0}}\n"))
    assert {k: dict(v.params) for k, v in load_spec(parent).blocks.items()} == before


# ---------------------------------------------------------------------- --set
def test_set_block_param_and_settings(parent):
    d = load_diagram(parent, ["g.K=4", "T=0.002", "duration=7", "seed=11", "batch=3"])
    assert float(d.blocks["g"].K) == 4.0
    assert (d.T, d.spec.duration, d.spec.seed, d.spec.batch) == (0.002, 7.0, 11, 3)
    assert d.spec.overrides == ["g.K=4", "T=0.002", "duration=7", "seed=11", "batch=3"]
    # the parameter's location is the override
    assert str(d.blocks["g"].param_locations["K"]).startswith("--set g.K=4")


@pytest.mark.parametrize("override, check", [
    ("T=1e-3", lambda d: d.T == 0.001),                                 # YAML 1.2 float
    ("T=5.0e-3", lambda d: d.T == 0.005),
    ("duration=2", lambda d: d.spec.duration == 2.0 and isinstance(d.spec.duration, float)),
    ("seed=[3, 4]", lambda d: d.seed == (3, 4) and d.batch == 2),
    ("g.K=[[0, 1], [2, 0]]", lambda d: np.array_equal(d.blocks["g"].K, [[0, 1], [2, 0]])),
    ("src.value=[1e-3, -2]", lambda d: np.array_equal(d.blocks["src"].value, [0.001, -2.0])),
    ("sat.upper=1.5e0", lambda d: float(d.blocks["sat"].upper) == 1.5),
    ("d.every=2", lambda d: d.blocks["d"].every == 2),
    ("d.width=2", lambda d: d.blocks["d"].width == 2),
    ("g.width=null", lambda d: d.blocks["g"].width is None),
    ("g.width=", lambda d: d.blocks["g"].width is None),                # empty value: null
    ("g.K = 3", lambda d: float(d.blocks["g"].K) == 3.0),               # spaces around '='
])
def test_set_values_are_yaml_typed(parent, override, check):
    assert check(load_diagram(parent, [override]))


def test_set_string_values(tmp_path):
    path = child(tmp_path, "T: 1\nblocks:\n  a: {type: Constant, params: {value: 1}}\n"
                           "  b: {type: Constant, params: {value: 2}}\n  s: {type: Sum}\n"
                           "wires: [a.y -> s.u1, b.y -> s.u2]\n", "sum.yaml")
    d = load_diagram(path, ["s.signs=+-"])
    assert d.blocks["s"].signs == "+-"
    assert Simulator(d).run(steps=1).row("s.y")[0, 0] == -1.0
    d = load_diagram(path, ["s.signs='-+'"])
    assert Simulator(d).run(steps=1).row("s.y")[0, 0] == 1.0


def test_set_later_override_wins_and_applies_after_extends(tmp_path, parent):
    path = child(tmp_path, "extends: parent.yaml\nblocks:\n  g: {params: {K: 3.0}}\n")
    d = load_diagram(path, ["g.K=5", "g.K=6"])
    assert float(d.blocks["g"].K) == 6.0


def test_set_wrongly_typed_value_is_an_error(parent):
    with pytest.raises(DiagramError, match="expected an integer") as info:
        load_diagram(parent, ["d.every=two"])
    assert info.value.param == "every"
    with pytest.raises(DiagramError, match="'T' must be a positive number"):
        load_diagram(parent, ["T=[1]"])
    with pytest.raises(DiagramError, match="positive number"):
        load_diagram(parent, ["duration=.inf"])


def test_set_does_not_change_the_loaded_spec(parent):
    from blocks.io import apply_overrides

    spec = load_spec(parent)
    new = apply_overrides(spec, ["g.K=8", "T=0.5"])
    assert new.T == 0.5 and new.blocks["g"].params["K"] == 8
    assert spec.T == 0.01 and spec.blocks["g"].params["K"] == 2.0
    assert apply_overrides(spec, None) is spec
