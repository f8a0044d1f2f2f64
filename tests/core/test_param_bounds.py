"""Integer parameters: exact integers within their bounds, or an error naming the parameter."""
import pytest

from blocks.core import Block, DiagramError
from blocks.core.registry import Registry
from blocks.core.params import Param, ParamError
from blocks.io import load_diagram
from blocks.io.schema import diagram_schema
from blocks import catalog

CT_ONLY = "diagrams/ct_only.yaml"


def test_a_float_too_large_to_be_an_exact_integer_is_not_an_integer():
    p = Param(1, kind="int", minimum=1)
    assert p.coerce(3.0) == 3 and p.coerce(2 ** 53) == 2 ** 53
    for value in (1e300, 2.0 ** 60):
        with pytest.raises(ParamError, match="expected an integer"):
            p.coerce(value)


def test_a_maximum_is_checked_and_in_the_schema():
    p = Param(1, kind="int", minimum=1, maximum=10)
    assert p.coerce(10) == 10
    with pytest.raises(ParamError, match="must be <= 10, got 11"):
        p.coerce(11)

    class Bounded(Block):
        type_name = "Bounded"
        steps = Param(1, kind="int", minimum=1, maximum=10, doc="steps per sample")

        def setup(self):
            self.add_output("y", 1, depends_on=())

    params = diagram_schema(Registry({"Bounded": Bounded}))["$defs"]["Bounded"]["properties"]["params"]
    assert params["properties"]["steps"]["maximum"] == 10


@pytest.mark.study
@pytest.mark.parametrize("value", ["1e300", "1000001"])
def test_plant_substeps_beyond_the_fmus_maximum_are_refused(value):
    # a run of 1e300 RK4 steps per sample never ends; the FMU's substeps go up to 100000
    with pytest.raises(DiagramError, match=r"block 'plant', parameter 'substeps'"):
        load_diagram(CT_ONLY, [f"plant.substeps={value}"])
    plant = diagram_schema(catalog.registry())["$defs"]["PumaPlant"]["properties"]["params"]
    assert plant["properties"]["substeps"]["maximum"] == 100000
