"""Every DiagramError a diagram file can cause: message, block/port/parameter, file:line:column."""
from __future__ import annotations

from pathlib import Path

import pytest

from blocks.core import DiagramError
from blocks.io import load_diagram

BASE = """\
T: 0.01
blocks:
  src: {type: Constant, params: {value: [1.0, 2.0]}}
  g: {type: Gain, params: {K: 2.0}}
wires:
  - src.y -> g.u
"""


def where(text: str, needle: str, occurrence: int = 1) -> tuple[int, int]:
    """1-based (line, column) of the start of the n-th ``needle`` in ``text``."""
    pos = -1
    for _ in range(occurrence):
        pos = text.index(needle, pos + 1)
    line = text.count("\n", 0, pos) + 1
    col = pos - (text.rfind("\n", 0, pos) + 1) + 1
    return line, col


def load_error(tmp_path: Path, text: str, name: str = "d.yaml", overrides=None) -> tuple[DiagramError, Path]:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(DiagramError) as info:
        load_diagram(path, overrides)
    return info.value, path


def assert_at(err: DiagramError, path: Path, text: str, needle: str, occurrence: int = 1):
    line, col = where(text, needle, occurrence)
    assert err.location is not None, str(err)
    assert (err.location.file, err.location.line, err.location.column) == (str(path), line, col), str(err)
    assert str(err).startswith(f"{path}:{line}:{col}: "), str(err)


def test_base_is_valid(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text(BASE)
    d = load_diagram(path)
    assert set(d.blocks) == {"src", "g"}


def test_unknown_block_type_with_suggestion(tmp_path):
    text = BASE.replace("type: Gain", "type: Gian")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "Gian")
    assert err.block == "g"
    assert "unknown block type 'Gian'" in err.message and "did you mean 'Gain'" in err.message


def test_unknown_block_type_without_close_match(tmp_path):
    text = BASE.replace("type: Gain", "type: Zzyzx")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "Zzyzx")
    assert "unknown block type 'Zzyzx'" in err.message and "did you mean" not in err.message


def test_unknown_input_port(tmp_path):
    text = BASE.replace("-> g.u", "-> g.v")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "src.y -> g.v")
    assert (err.block, err.port) == ("g", "v")
    assert "unknown input port of Gain" in err.message and "its inputs are: u" in err.message


def test_unknown_output_port(tmp_path):
    text = BASE.replace("src.y ->", "src.z ->")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "src.z -> g.u")
    assert (err.block, err.port) == ("src", "z")
    assert "unknown output port of Constant" in err.message and "its outputs are: y" in err.message


def test_unknown_block_in_wire(tmp_path):
    text = BASE + "  - src.y -> nobody.u\n"
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "src.y -> nobody.u")
    assert err.block == "nobody" and "unknown block" in err.message and "g, src" in err.message


def test_unknown_parameter(tmp_path):
    text = BASE.replace("{K: 2.0}", "{K: 2.0, gian: 3}")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "3}")                      # the parameter's entry
    assert (err.block, err.param) == ("g", "gian")
    assert "unknown parameter for Gain" in err.message and "known: K, every, width" in err.message


def test_missing_required_parameter(tmp_path):
    text = BASE.replace("{K: 2.0}", "{}")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "g:")                      # the block
    assert (err.block, err.param) == ("g", "K")
    assert "missing required parameter" in err.message and "matrix" in err.message


@pytest.mark.parametrize("bad, needle, fragment", [
    ("{value: hello}", "hello", "expected number or list of numbers, got 'hello'"),
    ("{value: {a: 1}}", "{a: 1}", "expected number or list of numbers"),
    ("{value: true}", "true", "expected number or list of numbers"),
    ("{value: [1, x]}", "[1, x]", "expected number or list of numbers"),
    ("{value: .nan}", ".nan", "finite"),
])
def test_bad_parameter_type(tmp_path, bad, needle, fragment):
    text = BASE.replace("{value: [1.0, 2.0]}", bad)
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, needle)
    assert (err.block, err.param) == ("src", "value")
    assert fragment in err.message


def test_bad_scalar_parameter_types(tmp_path):
    text = BASE.replace("  g: {type: Gain, params: {K: 2.0}}\n",
                        "  g: {type: Gain, params: {K: 2.0}}\n  s: {type: Sum, params: {signs: 3}}\n")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "3}}")
    assert (err.block, err.param) == ("s", "signs") and "expected a string, got 3" in err.message
    text = BASE.replace("{K: 2.0}}", "{K: 2.0}, every: 1.5}")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "1.5")
    assert (err.block, err.param) == ("g", "every") and "expected an integer" in err.message
    text = BASE.replace("{K: 2.0}}", "{K: 2.0}, every: 0}")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "0}\n")
    assert "must be >= 1" in err.message


@pytest.mark.parametrize("bad, needle, fragment", [
    ("{K: [[[1.0]]]}", "[[[1.0]]]", "got an array of shape (1, 1, 1)"),
    ("{K: [[1.0, 2.0], [3.0]]}", "[[1.0, 2.0], [3.0]]", "expected number or list of numbers or matrix"),
])
def test_bad_parameter_shape(tmp_path, bad, needle, fragment):
    text = BASE.replace("{K: 2.0}", bad)
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, needle)
    assert (err.block, err.param) == ("g", "K")
    assert fragment in err.message


def test_bad_parameter_shape_for_vector_parameter(tmp_path):
    text = BASE.replace("{value: [1.0, 2.0]}", "{value: [[1.0, 2.0], [3.0, 4.0]]}")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "[[1.0, 2.0]")
    assert "got an array of shape (2, 2)" in err.message


def test_width_mismatch(tmp_path):
    text = BASE.replace("{K: 2.0}", "{K: [[1, 2, 3]]}")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "src.y -> g.u")
    assert (err.block, err.port) == ("g", "u")
    assert "width mismatch: 'src.y' has width 2 but 'g.u' expects 3" in err.message


def test_width_mismatch_through_inherited_widths(tmp_path):
    """A Saturation (y like u) between a width-2 source and a 3-column gain: both of its ports
    get widths from different wires; the mismatch must still be found when building."""
    text = """\
T: 0.01
blocks:
  src: {type: Constant, params: {value: [1.0, 2.0]}}
  sat: {type: Saturation}
  g: {type: Gain, params: {K: [[1, 2, 3]]}}
wires:
  - src.y -> sat.u
  - sat.y -> g.u
"""
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "sat.y -> g.u")
    assert "width mismatch" in err.message and "'sat.y'" in err.message


def test_width_cannot_be_inferred(tmp_path):
    text = """\
T: 0.01
blocks:
  d: {type: UnitDelay}
  s: {type: Saturation}
wires:
  - d.y -> s.u
  - s.y -> d.u
"""
    err, path = load_error(tmp_path, text)
    assert "width cannot be inferred" in err.message
    assert err.location.file == str(path) and err.location.line in (3, 4)


def test_input_without_driver(tmp_path):
    text = BASE.replace("wires:\n  - src.y -> g.u\n", "wires: []\n")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "g:")
    assert (err.block, err.port) == ("g", "u")
    assert "has no driver" in err.message and "'g.u'" in err.message


def test_input_with_two_drivers(tmp_path):
    text = BASE.replace("  g:", "  h: {type: Constant, params: {value: [3.0, 4.0]}}\n  g:") \
        + "  - h.y -> g.u\n"
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "h.y -> g.u")
    line, col = where(text, "src.y -> g.u")
    assert (err.block, err.port) == ("g", "u")
    assert f"two drivers: 'src.y' (at {path}:{line}:{col}) and 'h.y'" in err.message


def test_algebraic_loop_lists_whole_chain(tmp_path):
    text = """\
T: 1
blocks:
  c: {type: Constant, params: {value: 1}}
  a: {type: Gain, params: {K: 1}}
  b: {type: Sum}
  m: {type: Saturation}
  d: {type: UnitDelay}
wires:
  - c.y -> b.u1
  - a.y -> m.u
  - m.y -> b.u2, d.u
  - b.y -> a.u
"""
    err, path = load_error(tmp_path, text)
    assert "algebraic loop" in err.message
    chain = err.message.rsplit(": ", 1)[1]
    rotations = ["a.y -> m.u -> m.y -> b.u2 -> b.y -> a.u -> a.y",
                 "m.y -> b.u2 -> b.y -> a.u -> a.y -> m.u -> m.y",
                 "b.y -> a.u -> a.y -> m.u -> m.y -> b.u2 -> b.y"]
    assert chain in rotations
    first = chain.split(".")[0]
    # located at the first block of the chain: its name, after two spaces of indent
    assert_at(err, path, text, f"{first}: {{type")
    assert err.location.column == 3
    assert err.block == first


def test_loop_through_a_delay_is_fine(tmp_path):
    text = """\
T: 1
blocks:
  c: {type: Constant, params: {value: 1}}
  b: {type: Sum}
  d: {type: UnitDelay}
wires:
  - c.y -> b.u1
  - d.y -> b.u2
  - b.y -> d.u
"""
    path = tmp_path / "ok.yaml"
    path.write_text(text)
    assert [u.block for u in load_diagram(path).order][-1] == "b"


def test_unknown_top_level_key(tmp_path):
    text = BASE + "colour: red\n"
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "colour")
    assert "unknown key 'colour'" in err.message and "blocks" in err.message


def test_unknown_block_entry_key(tmp_path):
    text = BASE.replace("{type: Gain,", "{type: Gain, colour: red,")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "colour")
    assert err.block == "g" and "unknown key 'colour' in block entry" in err.message


def test_duplicate_key(tmp_path):
    text = BASE + "T: 0.02\n"
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "T:", 2)
    assert "duplicate key 'T' (first at line 1)" in err.message


def test_duplicate_block_name(tmp_path):
    text = BASE.replace("  g: {type: Gain", "  src: {type: Sine}\n  g: {type: Gain")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "src:", 2)
    assert "duplicate key 'src' (first at line 3)" in err.message


def test_duplicate_parameter(tmp_path):
    text = BASE.replace("{K: 2.0}", "{K: 2.0, K: 3.0}")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "K: 3.0")
    assert "duplicate key 'K'" in err.message


@pytest.mark.parametrize("bad, needle", [
    ("\tfoo: 1\n", "\t"),
    ("wires2: [a, b\n", None),
    ("  - src.y -> g.u: : :\n", None),
])
def test_yaml_syntax_error(tmp_path, bad, needle):
    text = BASE + bad
    err, path = load_error(tmp_path, text)
    assert err.message.startswith("YAML syntax: ")
    assert err.location.file == str(path)
    if needle is not None:
        assert_at(err, path, text, needle)
    else:
        assert err.location.line >= 7


@pytest.mark.parametrize("tag", [
    "!!python/object/apply:os.mkdir [{marker}]",
    "!!python/object/new:os.mkdir [{marker}]",
    "!!python/name:os.mkdir ''",
    "!!python/tuple [1, 2]",
    "!custom {{a: 1}}",
])
def test_python_tags_are_refused_never_constructed(tmp_path, tag):
    marker = tmp_path / "constructed"
    value = tag.format(marker=str(marker))
    text = BASE.replace("{K: 2.0}", "{K: " + value + "}")
    err, path = load_error(tmp_path, text)
    assert not marker.exists(), "the tag was constructed"
    assert_at(err, path, text, value.split(" ")[0])
    assert "not allowed" in err.message or "tag" in err.message


def test_python_tag_would_have_run_with_an_unsafe_loader(tmp_path):
    """The marker check above can fail: an unsafe YAML loader really runs the tag."""
    import yaml
    marker = tmp_path / "constructed"
    yaml.unsafe_load(f"K: !!python/object/apply:os.mkdir [{marker}]")
    assert marker.exists()


@pytest.mark.parametrize("wire, fragment", [
    ("src.y => g.u", "a wire is written 'src.port -> dst.port', got 'src.y => g.u'"),
    ("src.y -> g.u -> g.u", "a wire is written"),
    ("src.y.z -> g.u", "malformed wire source 'src.y.z'"),
    ("src.y -> g.9", "malformed wire destination 'g.9'"),
    ("src -> g.u", "needs 'block.port' at both ends"),
    ("src.y -> g.u,", "malformed wire destination ''"),
    ("[src.y, g.u]", "a wire is written"),
])
def test_malformed_wire_text(tmp_path, wire, fragment):
    text = BASE.replace("src.y -> g.u", wire)
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, wire)
    assert fragment in err.message


def test_wires_not_a_list(tmp_path):
    text = BASE.replace("wires:\n  - src.y -> g.u\n", "wires: src.y -> g.u\n")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "src.y -> g.u")
    assert "'wires' must be a list" in err.message


def test_extends_of_missing_file(tmp_path):
    text = "extends: nothere.yaml\n" + BASE
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "nothere.yaml")
    assert "extends a file that does not exist: nothere.yaml" in err.message


def test_extends_cycle(tmp_path):
    (tmp_path / "a.yaml").write_text("extends: b.yaml\n" + BASE)
    text = "extends: a.yaml\n" + BASE
    err, path = load_error(tmp_path, text, name="b.yaml")
    assert "cycle" in err.message
    assert err.location.file in (str(tmp_path / "a.yaml"), str(path))
    assert err.location.line == 1 and err.location.column == 10


def test_error_in_parent_names_parent_file(tmp_path):
    parent = tmp_path / "parent.yaml"
    parent_text = BASE.replace("type: Gain", "type: Gian")
    parent.write_text(parent_text)
    err, _ = load_error(tmp_path, "extends: parent.yaml\nT: 0.02\n", name="child.yaml")
    assert_at(err, parent, parent_text, "Gian")


def test_set_of_unknown_block(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(BASE)
    with pytest.raises(DiagramError) as info:
        load_diagram(path, ["nosuch.K=3"])
    err = info.value
    assert str(err).startswith("--set nosuch.K=3: ")
    assert err.block == "nosuch" and "unknown block" in err.message and "src, g" in err.message


@pytest.mark.parametrize("override, fragment", [
    ("noequals", "key=value"),
    ("=3", "key=value"),
    ("colour=3", "cannot override 'colour'"),
    ("T=-1", "'T' must be a positive number"),
    ("T=fast", "'T' must be a positive number"),
    ("batch=1.5", "'batch' must be a positive integer"),
    ("seed=-2", "'seed' must be a non-negative integer"),
    ("g.K=[1, 2", "cannot read the value"),
    ("g.gian=3", "unknown parameter"),
    ("g.K=[[1, 2, 3]]", "width mismatch"),
])
def test_bad_overrides(tmp_path, override, fragment):
    path = tmp_path / "d.yaml"
    path.write_text(BASE)
    with pytest.raises(DiagramError) as info:
        load_diagram(path, [override])
    assert fragment in str(info.value)


def test_bad_override_value_is_located_at_the_override(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(BASE)
    with pytest.raises(DiagramError) as info:
        load_diagram(path, ["g.K=hello"])
    assert str(info.value).startswith("--set g.K=hello: block 'g', parameter 'K': ")


def test_object_parameter_from_yaml(tmp_path):
    text = BASE.replace("  g: {type: Gain", "  p: {type: LTISystem, params: {sys: 3}}\n  g: {type: Gain")
    err, path = load_error(tmp_path, text)
    assert_at(err, path, text, "3}}")
    assert (err.block, err.param) == ("p", "sys")
    assert "can only be given from Python" in err.message


@pytest.mark.parametrize("text, needle, fragment", [
    ("", None, "the diagram file is empty"),
    ("- a\n- b\n", None, "must be a mapping"),
    ("blocks:\n  g: {type: Sine}\n", None, "needs a sample time 'T'"),
    ("T: 1\n", None, "no 'blocks'"),
    ("T: 0\nblocks: {g: {type: Sine}}\n", "0\n", "'T' (sample time, s) must be a positive number"),
    ("T: .inf\nblocks: {g: {type: Sine}}\n", ".inf", "must be a positive number"),
    ("T: 1" + "0" * 400 + "\nblocks: {g: {type: Sine}}\n", "1000", "must be a positive number"),
    ("T: 1\nduration: -3\nblocks: {g: {type: Sine}}\n", "-3", "'duration' (s) must be a positive"),
    ("T: 1\nbatch: 0\nblocks: {g: {type: Sine}}\n", "0\nblocks", "'batch' must be a positive integer"),
    ("T: 1\nseed: [1, -1]\nblocks: {g: {type: Sine}}\n", "[1, -1]", "'seed' must be"),
    ("T: 1\nblocks: [g]\n", "[g]", "'blocks' must be a mapping"),
    ("T: 1\nblocks: {g: Sine}\n", "Sine", "a block entry must be a mapping"),
    ("T: 1\nblocks: {g: {params: {}}}\n", "g:", "no 'type'"),
    ("T: 1\nblocks: {g: {type: 3}}\n", "3}", "'type' must be a block type name"),
    ("T: 1\nblocks: {g: {type: Sine, params: [1]}}\n", "[1]", "'params' must be a mapping"),
    ("T: 1\nblocks: {9g: {type: Sine}}\n", "9g", "block names must be identifiers"),
    ("T: 1\nblocks: {g: {type: Sine}}\nrecord: [g.q]\n", "g.q", "no output or state of this name"),
    ("T: 1\nblocks: {g: {type: Sine}}\nrecord: [h.y]\n", "h.y", "unknown block in signal"),
    ("T: 1\nblocks: {g: {type: Sine}}\nrecord: g.y\n", "g.y", "'record' must be a list"),
    ("T: 1\nblocks: {g: {type: Sine}}\nlimits: {g.y: 0}\n", "0}", "the limit of 'g.y' must be a positive"),
    ("T: 1\nblocks: {g: {type: Sine}}\nlimits: {g.z: 3}\n", "3}", "no output or state"),
    ("T: 1\nblocks: {g: {type: Sine}}\nremove: [g]\n", "remove", "only makes sense with 'extends'"),
    ("T: 1\nblocks: {g: {type: Sine, every: 5000}}\n", "5000", "rates repeat only every"),
])
def test_other_file_level_errors(tmp_path, text, needle, fragment):
    path = tmp_path / "d.yaml"
    path.write_text(text)
    with pytest.raises(DiagramError) as info:
        d = load_diagram(path)
        from blocks.core import Simulator

        Simulator(d)
    err = info.value
    assert fragment in str(err)
    if needle is not None:
        assert_at(err, path, text, needle)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(DiagramError, match="no such diagram file"):
        load_diagram(tmp_path / "absent.yaml")
    with pytest.raises(DiagramError, match="cannot read diagram file"):
        load_diagram(tmp_path)
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(b"T: 1\nname: caf\xe9\n")
    with pytest.raises(DiagramError, match="cannot read diagram file"):
        load_diagram(bad)


@pytest.mark.parametrize("char", ["\x00", "\x7f", "\x1b"])
def test_unprintable_character_is_located_on_one_line(tmp_path, char):
    text = BASE.replace("K: 2.0", "K: 2" + char + ".0")
    err, path = load_error(tmp_path, text)
    assert "\n" not in str(err)
    assert "unacceptable character" in err.message
    assert_at(err, path, text, char)


def test_extends_with_impossible_file_name(tmp_path):
    text = "extends: " + "x" * 5000 + ".yaml\n" + BASE
    err, path = load_error(tmp_path, text)
    assert "extends a file that does not exist" in err.message
    assert_at(err, path, text, "xxx")


@pytest.mark.parametrize("value", ["1" + "0" * 400, "-1" + "0" * 400, "[1, 1" + "0" * 400 + "]"],
                         ids=["big", "-big", "[big]"])
def test_numbers_too_large_for_a_float(tmp_path, value):
    text = BASE.replace("{value: [1.0, 2.0]}", "{value: " + value + "}")
    err, path = load_error(tmp_path, text)
    assert (err.block, err.param) == ("src", "value")
    assert_at(err, path, text, value)
    # as an integer width it is no float, but still no width that can fit
    load_error(tmp_path, BASE.replace("{K: 2.0}", "{K: 2.0, width: " + value.strip("[]") + "}"))


def test_huge_widths_are_a_diagram_error(tmp_path):
    from blocks.core import Simulator

    text = BASE.replace("{K: 2.0}", "{K: 2.0}}\n  m: {type: Mux, params: {widths: [1" + "0" * 13 + "]}")
    path = tmp_path / "d.yaml"
    path.write_text(text.replace("  - src.y -> g.u\n", "  - src.y -> g.u\n  - g.y -> m.u1\n"))
    with pytest.raises(DiagramError):
        Simulator(load_diagram(path))


def test_every_given_at_block_level_and_in_params(tmp_path):
    text = "T: 0.01\nblocks:\n  g:\n    type: Sine\n    params: {every: 3}\n    every: 2\n"
    err, path = load_error(tmp_path, text)
    assert "'every' is given twice" in str(err) and "line 5" in str(err)
    assert err.block == "g" and err.param == "every"
    assert_at(err, path, text, "every: 2")


def test_an_unknown_top_level_override_names_solver_settings(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(BASE)
    with pytest.raises(DiagramError, match=r"solver\.<setting>"):
        load_diagram(path, ["colour=3"])
