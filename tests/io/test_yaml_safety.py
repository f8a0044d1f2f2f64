"""Hostile YAML that is valid YAML: nested aliases must not expand exponentially."""
import time

import pytest

from blocks import DiagramError
from blocks.io import diagram_from_text


def nested_aliases(levels: int) -> str:
    """A list whose last item has 10**levels leaves if every alias were copied."""
    items = ["&a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for i in range(1, levels + 1):
        items.append(f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    return "[" + ", ".join(items) + "]"


def test_aliases_inside_params_are_shared_not_copied():
    text = "\n".join(["T: 0.01", "blocks:", "  c:", "    type: Constant", "    params:",
                      f"      value: {nested_aliases(8)}"])
    start = time.process_time()  # CPU time: a busy machine does not move it
    with pytest.raises(DiagramError) as info:
        diagram_from_text(text)
    assert "parameter 'value'" in str(info.value)
    assert len(str(info.value)) < 2000  # the message shows a short form, not 10**9 numbers
    assert time.process_time() - start < 5.0  # 0.01 s measured; 10**9 copies would take minutes


# ---------------------------------------------------------------------- YAML 1.2 core schema
@pytest.mark.parametrize("text, value", [
    ("1:30", "1:30"),          # YAML 1.1: sexagesimal 90
    ("017", 17),               # YAML 1.1: octal 15
    ("0o17", 15), ("0x1F", 31),
    ("on", "on"), ("no", "no"), ("yes", "yes"), ("off", "off"),   # YAML 1.1: booleans
    ("true", True), ("False", False),
    ("1e-3", 0.001), ("1.0e3", 1000.0), (".5", 0.5), ("-.inf", float("-inf")),
    ("1_000", "1_000"),        # YAML 1.1: 1000
    ("2024-01-01", "2024-01-01"),  # YAML 1.1: a date
    ("~", None), ("null", None),
    ("<<", "<<"), ("=", "="),   # a merge key only as a key; YAML 1.1: "=" is a value tag
])
def test_plain_scalars_are_read_as_yaml_1_2_core(text, value):
    from blocks.io.located_yaml import load_located

    got = load_located(f"v: {text}")["v"]
    assert got == value and type(got) is type(value)


def test_yaml_1_2_values_reach_parameters_and_overrides():
    text = "T: 0.01\nblocks:\n  c: {type: Constant, params: {value: [017, 1e-3]}}\n"
    d = diagram_from_text(text)
    assert list(d.blocks["c"].value) == [17.0, 0.001]
    with pytest.raises(DiagramError, match="parameter 'value'"):
        diagram_from_text(text, ["c.value=1:30"])  # a string, not 90
    # YAML 1.2: `no` is a string, not false (a registry with a block of a bool parameter: the
    # library has none)
    from blocks import catalog
    from blocks.core import Block, Param
    from blocks.core.registry import Registry
    from blocks.io.spec import apply_overrides, build_diagram, parse_text

    class Switch(Block):
        type_name = "Switch"
        on = Param(True, kind="bool", doc="whether it is on")

        def setup(self):
            self.add_output("y", 1, depends_on=())

    registry = Registry({**catalog.registry().types, "Switch": Switch})
    spec = parse_text("T: 0.01\nblocks:\n  s: {type: Switch, params: {on: false}}\n", "<string>")
    assert build_diagram(spec, registry).blocks["s"].on is False
    with pytest.raises(DiagramError, match="parameter 'on'.*true/false"):
        build_diagram(apply_overrides(spec, ["s.on=no"]), registry)
