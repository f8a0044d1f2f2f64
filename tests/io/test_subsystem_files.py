"""Subsystem files (``type: Subsystem``), their parameters and shared parameters (``params:``
and ``$NAME``), from YAML: values against a hand computation, messages with the chain of files,
and the texts that caches key on."""
from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np
import pytest

from blocks.cli import main
from blocks.core import DiagramError, simulate
from blocks.io import load_diagram
from blocks.io.spec import apply_overrides, load_spec

# the subsystem: y = K·u, late = K·u one tick late; the file runs alone too (it has a T)
FILTER = """\
T: 0.1
params: {K: 2.0}
blocks:
  u: {type: Inport, params: {width: 2}}
  g: {type: Gain, params: {K: $K}}
  d: {type: UnitDelay}
  y: {type: Outport}
  late: {type: Outport}
wires:
  - u.y -> g.u
  - g.y -> y.u, d.u
  - d.y -> late.u
"""

# two filters in series (through a's late port), a's gain passed on from this file's own K
MIDDLE = """\
params: {K: 3.0}
blocks:
  u: {type: Inport, params: {width: 2}}
  a: {type: Subsystem, params: {diagram: parts/filter.yaml, K: $K}}
  b: {type: Subsystem, params: {diagram: parts/filter.yaml}}
  y: {type: Outport}
wires:
  - u.y -> a.u
  - a.late -> b.u
  - b.y -> y.u
"""

TOP = """\
T: 0.1
duration: 0.5
params: {K: 5.0}
blocks:
  c: {type: Constant, params: {value: [1.0, 2.0]}}
  m: {type: Subsystem, params: {diagram: lib/middle.yaml, K: $K}}
wires:
  - c.y -> m.u
record: [m.y, m/a/g.y]
"""


@pytest.fixture
def files(tmp_path):
    (tmp_path / "lib" / "parts").mkdir(parents=True)
    (tmp_path / "lib" / "parts" / "filter.yaml").write_text(FILTER)
    (tmp_path / "lib" / "middle.yaml").write_text(MIDDLE)
    (tmp_path / "top.yaml").write_text(TOP)
    return tmp_path


def _final(diagram, signal):
    return simulate(diagram)[signal][-1, 0]


def test_paths_are_relative_to_the_including_file_and_values_follow_the_parameters(files, tmp_path, monkeypatch):
    monkeypatch.chdir(files / "lib")  # not where top.yaml is
    d = load_diagram(files / "top.yaml")
    # m.K = 5 (top's shared K) -> a.K = 5; b keeps its file's default 2: y = 2·(5·c) one tick late
    assert d.recorded == ("m/b/g.y", "m/a/g.y")
    np.testing.assert_allclose(_final(d, "m/a/g.y"), [5.0, 10.0])
    np.testing.assert_allclose(_final(d, "m/b/g.y"), [10.0, 20.0])


@pytest.mark.parametrize("overrides, a_gain, b_gain", [
    (["K=7"], 7.0, 2.0),                   # the top level's shared parameter
    (["m.K=0.5"], 0.5, 2.0),               # the subsystem's parameter, as its entry gives it
    (["m/b.K=4"], 5.0, 4.0),               # a nested subsystem's parameter
    (["m/a/g.K=-1"], -1.0, 2.0),           # an inner block's parameter, by its path
])
def test_overrides_reach_every_level(files, overrides, a_gain, b_gain):
    d = load_diagram(files / "top.yaml", overrides)
    np.testing.assert_allclose(_final(d, "m/a/g.y"), [a_gain, 2 * a_gain])
    np.testing.assert_allclose(_final(d, "m/b/g.y"), [a_gain * b_gain, 2 * a_gain * b_gain])


def test_every_subsystem_file_is_in_the_texts_and_the_cache_key(files):
    d = load_diagram(files / "top.yaml")
    names = {Path(f).name for f in d.texts}
    assert names == {"top.yaml", "middle.yaml", "filter.yaml"}
    before = d.key_material()
    (files / "lib" / "parts" / "filter.yaml").write_text(FILTER.replace("K: 2.0", "K: 2.5"))
    after = load_diagram(files / "top.yaml").key_material()
    assert before != after
    np.testing.assert_allclose(_final(load_diagram(files / "top.yaml"), "m/b/g.y"), [12.5, 25.0])


def _line_col(text: str, needle: str) -> str:
    for i, line in enumerate(text.splitlines(), 1):
        if needle in line:
            return f"{i}:{line.index(needle) + 1}"
    raise AssertionError(needle)


def test_an_error_inside_names_the_inner_file_line_column_and_the_chain_of_includes(files):
    (files / "lib" / "parts" / "filter.yaml").write_text(FILTER.replace("K: $K}", "K: $Q}"))
    with pytest.raises(DiagramError) as err:
        load_diagram(files / "top.yaml")
    text = str(err.value)
    inner = files / "lib" / "parts" / "filter.yaml"
    middle = files / "lib" / "middle.yaml"
    assert text.startswith(f"{inner}:{_line_col(FILTER, '$K')} (in subsystem 'a' at "
                           f"{middle}:{_line_col(MIDDLE, 'parts/filter.yaml, K')}, in subsystem "
                           f"'m' at {files / 'top.yaml'}:{_line_col(TOP, 'lib/middle.yaml')}): ")
    assert "block 'm/a/g', parameter 'K': $Q names no parameter of subsystem 'm/a'" in text


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("lib/middle.yaml", "lib/nothing.yaml"), r"no such subsystem file: lib/nothing.yaml"),
    (lambda t: t.replace("K: $K}}", "K: $K, Z: 1}}"), r"block 'm', parameter 'Z': unknown parameter of this "
                                                  r"subsystem \(lib/middle.yaml\); known: diagram, K"),
    (lambda t: t.replace("params: {K: 5.0}", "params: {J: 5.0}"), r"\$K names no parameter of the diagram; its params: J"),
    (lambda t: t.replace("T: 0.1", "T: 0.05"), r"the subsystem's file gives T = 0.1 s but the diagram runs at T = 0.05 s"),
    (lambda t: t.replace("diagram: lib/middle.yaml", "diagram: top.yaml"), r"subsystems include themselves"),
    (lambda t: t.replace("c.y -> m.u", "c.y -> m.v"), r"subsystem 'm' has no input 'v' \(inputs: u; outputs: y\)"),
    (lambda t: t.replace("params: {K: 5.0}", "params: {K: $K}"), r"the default of parameter 'K' must be a value"),
])
def test_bad_subsystem_entries_are_located_errors(files, edit, message):
    (files / "top.yaml").write_text(edit(TOP))
    with pytest.raises(DiagramError, match=message) as err:
        load_diagram(files / "top.yaml")
    assert str(err.value).count("\n") == 0


def test_a_reference_may_be_escaped():
    from blocks.io.spec import BlockSpec
    from blocks.io.subsystems import resolved_params

    spec = load_spec.__globals__["DiagramSpec"](name="x")
    values, _ = resolved_params(spec, "b", BlockSpec("b", "Gain", {"note": "$$K"}, {}, None, None))
    assert values == {"note": "$K"}


def test_a_subsystem_file_alone_is_a_python_control_system_of_its_ports(files):
    from blocks.analysis import to_control

    sys = to_control(load_diagram(files / "lib" / "parts" / "filter.yaml"), linear=True)
    assert list(sys.output_labels) == ["y:y[0]", "y:y[1]", "late:y[0]", "late:y[1]"]
    np.testing.assert_allclose(sys.D[:2], 2.0 * np.eye(2))


def test_blocks_check_prints_the_hierarchy(files, capsys):
    assert main(["check", str(files / "top.yaml")]) == 0
    out = capsys.readouterr().out
    assert "  m from lib/middle.yaml: inputs: u; outputs: y; blocks: a, b" in out
    assert "    m/a from parts/filter.yaml: inputs: u; outputs: y, late; blocks: g, d" in out


def test_the_cli_sets_inner_parameters_and_errors_are_one_line(files, capsys, tmp_path):
    assert main(["run", str(files / "top.yaml"), "--set", "m/a/g.K=1", "--out", str(tmp_path / "o")]) == 0
    assert "m/a/g.y" in capsys.readouterr().out
    assert main(["check", str(files / "top.yaml"), "--set", "m.diagram=x.yaml"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot be changed by an override" in err


def test_sweep_axes_name_shared_subsystem_and_inner_parameters(files):
    from blocks.sweep import sweep

    table = sweep(files / "top.yaml", grid={"K": [1.0, 2.0], "m/b.K": [3.0, 4.0]},
                  metrics={"E": "m.y"})
    # E = Σ‖m.y‖² over the second half of the run, from lone runs with the same overrides
    for k_top, k_b, E in zip(table["K"], table["m/b.K"], table["E"]):
        res = simulate(load_diagram(files / "top.yaml", [f"K={k_top}", f"m/b.K={k_b}"]))
        y, t = res["m/b/g.y"][:, 0], res.t
        # the window [0.25, 0.5) s takes the ticks by index: t = 0.2 (rounded), 0.3 and 0.4
        alone = float(np.sum(y[(t > 0.15) & (t < 0.45)] ** 2))
        assert E == pytest.approx(alone, rel=1e-12) and alone > 0
    assert len(table) == 4


def test_chunk_keys_change_with_a_subsystem_file(files):
    from blocks.sweep import make_plan
    from blocks.sweep.axes import Axis

    def keys():
        plan = make_plan(files / "top.yaml", grid=[Axis("K", (1.0, 2.0))], metrics={"E": "m.y"})
        return [c.key for c in plan.chunks]

    before = keys()
    (files / "lib" / "parts" / "filter.yaml").write_text(FILTER + "# a comment\n")
    assert keys() != before


# ---------------------------------------------------------------------- the JSON Schema
def as_json(text: str):
    from blocks.io.located_yaml import load_located
    from blocks.io.spec import _plain

    return _plain(load_located(text))


@pytest.fixture(scope="module")
def validator():
    import jsonschema

    from blocks import catalog
    from blocks.io.schema import diagram_schema

    return jsonschema.Draft202012Validator(diagram_schema(catalog.registry()))


def test_subsystem_files_validate(validator):
    for text in (FILTER, MIDDLE, TOP):
        assert not list(validator.iter_errors(as_json(text))), text


def test_plugins_and_paths_validate(validator):
    data = as_json(TOP)
    data["plugins"] = ["my_blocks", "pkg.more_blocks"]
    data["record"].append("m/a/g")
    data["wires"].append("m/a/g.y -> c.u")  # the schema checks the form, the loader the ports
    assert not list(validator.iter_errors(data))


@pytest.mark.parametrize("edit", [
    lambda d: d["blocks"]["m"]["params"].pop("diagram"),            # a subsystem needs its file
    lambda d: d["blocks"]["m"].update(every=2),                      # a subsystem has no rate
    lambda d: d["params"].update(K="$K"),                            # a default is a value
    lambda d: d["params"].update({"9K": 1.0}),                       # names are identifiers
    lambda d: d.update(plugins=["./my_blocks.py"]),                  # never a path
    lambda d: d["blocks"]["c"]["params"].update(value="$ K"),        # a reference is $NAME
    lambda d: d["record"].append("m//a.y"),
])
def test_broken_forms_are_refused(validator, edit, files):
    import yaml

    data = as_json(TOP)
    edit(data)
    assert list(validator.iter_errors(data))
    (files / "top.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(DiagramError):
        load_diagram(files / "top.yaml")


def test_a_file_cannot_name_a_block_by_a_path(files):
    (files / "top.yaml").write_text(TOP.replace("blocks:\n", "blocks:\n  m/a/g: {type: Gain, params: {K: 1.0}}\n"))
    with pytest.raises(DiagramError, match=r"top.yaml:5:3: block names must be identifiers, got "
                                           r"'m/a/g' \(a path names a block inside a subsystem"):
        load_diagram(files / "top.yaml")


def test_limits_name_subsystem_ports_and_inner_signals(files):
    from blocks.core import DivergenceError

    for signal in ("m.y", "m/b/g.y"):
        (files / "top.yaml").write_text(TOP + f"limits: {{{signal}: 15.0}}\n")
        d = load_diagram(files / "top.yaml")
        assert d.limits == {"m/b/g.y": 15.0}
        with pytest.raises(DivergenceError) as err:
            simulate(d)
        # m.y = 2·5·c one tick late: 20 > 15 at t = 0.1 s
        assert err.value.signal == "m/b/g.y" and err.value.time == pytest.approx(0.1)
