"""DiagramBuilder and build() live in blocks.core.builder; every path they were imported from
before (blocks, blocks.core, blocks.core.diagram) gives the same objects."""
import pytest

import blocks
import blocks.core
from blocks.core import builder, diagram


def test_the_builder_is_the_same_object_from_every_import_path():
    from blocks.core.diagram import DiagramBuilder, build

    assert DiagramBuilder is builder.DiagramBuilder is blocks.core.DiagramBuilder is blocks.DiagramBuilder
    assert build is builder.build is blocks.core.build is blocks.build
    assert DiagramBuilder.__module__ == "blocks.core.builder"


def test_the_diagram_module_still_refuses_names_it_never_had():
    with pytest.raises(AttributeError, match="has no attribute 'Builder'"):
        diagram.Builder  # noqa: B018


def test_a_builder_from_the_old_path_builds_a_diagram():
    from blocks.core.diagram import DiagramBuilder
    from blocks.library import Constant, Gain

    b = DiagramBuilder(0.1, name="old_path")
    b.add("c", Constant(value=[2.0]))
    b.add("g", Gain(K=3.0))
    b.connect("c.y", "g.u")
    d = b.build()
    assert isinstance(d, diagram.Diagram)
    assert [str(u) for u in d.order] == ["c[y]", "g[y]"]
