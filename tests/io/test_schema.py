"""The JSON Schema of diagram files (`blocks schema`) against shipped and broken diagrams."""
from __future__ import annotations

import copy
from pathlib import Path

import pytest

import jsonschema

from blocks import catalog  # noqa: E402
from blocks.core import DiagramError  # noqa: E402
from blocks.io import diagram_from_text, load_diagram  # noqa: E402
from blocks.io.located_yaml import load_located  # noqa: E402
from blocks.io.schema import diagram_schema  # noqa: E402
from blocks.io.spec import _plain  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
# diagrams with an FMU block need a built FMU (fmu/build/ is not in git): tests/fmu checks them
DIAGRAMS = sorted(p for p in (ROOT / "diagrams").glob("*.yaml") if "type: FMU" not in p.read_text())


@pytest.fixture(scope="module")
def validator():
    schema = diagram_schema(catalog.registry())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def as_json(text: str, file: str = "<test>"):
    """The diagram's data as the loader reads it (YAML 1.2 floats such as 1.0e3 are numbers)."""
    return _plain(load_located(text, file))


def errors(validator, data):
    return sorted(validator.iter_errors(data), key=lambda e: list(e.absolute_path))


def test_schema_is_valid_json_schema_and_covers_registry(validator):
    schema = validator.schema
    assert schema["$schema"].endswith("2020-12/schema")
    for name in catalog.registry():
        assert name in schema["$defs"]
        assert schema["$defs"][name]["properties"]["type"] == {"const": name}
    import json

    assert json.loads(json.dumps(schema)) == schema          # plain JSON


@pytest.mark.parametrize("path", [pytest.param(p, id=p.name, marks=[] if p.name == "example_lqr.yaml" else
                                               [pytest.mark.study]) for p in DIAGRAMS])  # the others: the study's
def test_every_shipped_diagram_validates(validator, path):
    data = as_json(path.read_text(), str(path))
    problems = [f"{list(e.absolute_path)}: {e.message}" for e in errors(validator, data)]
    assert not problems, problems
    # and the loader agrees that it is a good diagram
    load_diagram(path)


GOOD = """
T: 0.01
duration: 1.0
seed: [1, 2]
batch: 2
blocks:
  src: {type: Step, params: {time: 0.5, after: [1.0, 2.0]}}
  g: {type: Gain, params: {K: [[1, 0], [0, 1]]}, every: 2}
  i: {type: Integrator, params: {method: trapezoidal, initial: 0.5}}
wires:
  - src.y -> g.u
  - g.y -> i.u
record: [g.y, i]
limits: {i.y: 1.0e3}
"""


def test_good_diagram_validates_and_loads(validator):
    data = as_json(GOOD)
    assert not errors(validator, data)
    diagram_from_text(GOOD)


def mutate(data, path, value=None, delete=False):
    out = copy.deepcopy(data)
    node = out
    for key in path[:-1]:
        node = node[key]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


@pytest.mark.parametrize("path, value, delete", [
    (("colour",), "red", False),                                   # unknown top-level key
    (("T",), 0, False),                                            # T must be > 0
    (("T",), "fast", False),
    (("batch",), 0, False),
    (("seed",), -1, False),
    (("seed",), [], False),
    (("blocks", "g", "type"), "Gian", False),                      # unknown type
    (("blocks", "g", "params", "gain"), 2.0, False),               # unknown parameter
    (("blocks", "g", "params", "K"), None, True),                  # missing required K
    (("blocks", "g", "params", "K"), "big", False),                # bad parameter type
    (("blocks", "g", "params", "K"), [[[1.0]]], False),            # bad shape (3-d)
    (("blocks", "i", "params", "method"), "euler", False),         # not one of the choices
    (("blocks", "g", "every"), 0, False),
    (("blocks", "g", "colour"), "red", False),                     # unknown block-entry key
    (("blocks", "g", "type"), None, True),                         # no type without extends
    (("wires", 0), "src.y => g.u", False),                         # malformed wire
    (("wires", 0), "src -> g.u", False),
    (("record", 0), "g.y.z", False),
    (("limits", "i.y"), -1.0, False),
    (("blocks", "9g"), {"type": "Sine"}, False),                   # block name not an identifier
    (("remove",), ["g"], False),                                   # remove without extends
])
def test_bad_diagrams_are_rejected(validator, path, value, delete):
    data = mutate(as_json(GOOD), path, value, delete)
    assert errors(validator, data), f"schema accepted {path} = {value!r}"


def test_schema_rejections_agree_with_loader(validator, tmp_path):
    """Each rejected variant that is a complete diagram is also refused by the loader."""
    import yaml

    base = as_json(GOOD)
    for path, value in [(("blocks", "g", "type"), "Gian"), (("blocks", "g", "params", "gain"), 2.0),
                        (("blocks", "i", "params", "method"), "euler"), (("T",), 0),
                        (("wires", 0), "src.y => g.u"), (("colour",), "red")]:
        data = mutate(base, path, value)
        assert errors(validator, data)
        with pytest.raises(DiagramError):
            diagram_from_text(yaml.safe_dump(data))


def test_partial_block_entries_only_with_extends(validator):
    child = {"extends": "base.yaml", "blocks": {"g": {"params": {"K": 3.0}}}}
    assert not errors(validator, child)
    assert errors(validator, {"blocks": {"g": {"params": {"K": 3.0}}}})
    # a partial entry cannot carry unknown keys either
    assert errors(validator, {"extends": "base.yaml", "blocks": {"g": {"parms": {"K": 3.0}}}})
    # an entry with a type is checked against that type, also in a child
    assert errors(validator, {"extends": "b.yaml", "blocks": {"g": {"type": "Gain", "params": {"Q": 1}}}})
    assert not errors(validator, {"extends": "b.yaml", "remove": ["x"]})


def test_object_parameters_are_not_in_the_schema(validator):
    data = as_json(GOOD)
    data["blocks"]["p"] = {"type": "LTISystem", "params": {"sys": "anything"}}
    assert errors(validator, data)
    data["blocks"]["p"] = {"type": "LTISystem", "params": {"num": [1.0], "den": [1.0, 1.0]}}
    assert not errors(validator, data)
