"""Gain's three forms (as in Simulink): a scalar K scales every element, a 1-D K of the input's
width scales element by element, a 2-D K is a matrix product; any other K is an error naming it.
Each form against numpy written out, on both engines and through to_control."""
from __future__ import annotations

import numpy as np
import pytest

import blocks
from blocks.core import DiagramBuilder, DiagramError, Simulator
from blocks.core.params import PerRow
from blocks.io import diagram_from_text
from blocks.library import Constant, Gain, Inport, Integrator

T = 0.01
U = np.array([1.0, 2.0, 3.0])


def gain_of(K, u=U, batch=1):
    """g.y at the first tick with g.u = u (one vector, or one per batch row)."""
    b = DiagramBuilder(T)
    b.add("c", Constant(value=PerRow(list(u)) if np.ndim(u) == 2 else u))
    b.add("g", Gain(K=K))
    b.connect("c.y", "g.u")
    return Simulator(b.build(), batch=batch).run(steps=1)["g.y"][0]


def test_a_1d_gain_of_the_input_width_is_element_wise():
    # the example: [1, 10, 100] on (1, 2, 3) was the one value 321
    y = gain_of([1, 10, 100])
    np.testing.assert_array_equal(y, [[1.0, 20.0, 300.0]])


def test_a_row_matrix_is_the_inner_product_and_a_scalar_scales():
    np.testing.assert_array_equal(gain_of([[1, 10, 100]]), [[321.0]])
    np.testing.assert_array_equal(gain_of(2.0), [[2.0, 4.0, 6.0]])


def test_per_row_1d_gains_are_element_wise_row_by_row():
    K = [[1.0, -1.0, 0.5], [2.0, 0.0, -3.0]]
    u = [[1.0, 2.0, 3.0], [-4.0, 5.0, 6.0]]
    y = gain_of(PerRow(K), u=u, batch=2)
    np.testing.assert_array_equal(y, np.multiply(K, u))


def test_a_1d_gain_fixes_the_input_width_and_a_mismatch_names_K():
    with pytest.raises(DiagramError) as info:
        gain_of([1.0, 2.0], u=U)
    err = info.value
    assert (err.block, err.port, err.param) == ("g", "u", "K"), str(err)
    assert "width mismatch" in str(err) and "has width 3" in str(err)
    with pytest.raises(DiagramError) as info:
        DiagramBuilder(T).add("g", Gain(K=[1.0, 2.0, 3.0], width=2))
    assert (info.value.block, info.value.param) == ("g", "K")
    assert "3 values" in str(info.value) and "width is 2" in str(info.value)


@pytest.mark.parametrize("K, says", [
    (np.ones((2, 2, 2)), "got an array of shape (2, 2, 2)"),
    ([], "empty"),
    ([[]], "empty"),
])
def test_any_other_shape_is_an_error_naming_K(K, says):
    with pytest.raises(DiagramError) as info:
        DiagramBuilder(T).add("g", Gain(K=K))
    assert (info.value.block, info.value.param) == ("g", "K") and says in str(info.value)


def test_yaml_reads_a_list_as_element_wise(tmp_path):
    d = diagram_from_text("T: 0.01\nblocks:\n  c: {type: Constant, params: {value: [1, 2, 3]}}\n"
                          "  g: {type: Gain, params: {K: [1, 10, 100]}}\nwires:\n  - c.y -> g.u\n")
    assert d.widths["g.y"] == 3
    np.testing.assert_array_equal(blocks.simulate(d, steps=1)["g.y"][0], [[1.0, 20.0, 300.0]])


@pytest.mark.parametrize("K", [PerRow([[1.0, -2.0, 0.5, 3.0, -1.0, 2.0],
                                       [0.25, 4.0, -0.5, 1.0, 2.0, -3.0]]),
                               [1.0, -2.0, 0.5, 3.0, -1.0, 2.0], PerRow([2.0, -3.0]), -2.5])
def test_element_wise_and_scalar_gains_run_natively_bit_for_bit(K):
    """The compiled engine's tick runner (a C product per element) and the Python loop, on
    ramps of another slope per element and row (whose products round)."""
    b = DiagramBuilder(T)
    for name, slope, start in (("a", [[1.0, -0.7, 2.3], [0.2, 1.9, -0.4]], [[0.1, -0.3, 0.0], [0.6, 0.0, -1.1]]),
                               ("b", [[0.3, 1.1, -2.9], [-3.1, 0.45, 0.8]], [[1.7, 0.2, -0.5], [0.25, -2.0, 0.9]])):
        b.add(f"slope_{name}", Constant(value=PerRow(slope)))
        b.add(f"ramp_{name}", Integrator(initial=PerRow(start)))
        b.connect(f"slope_{name}.y", f"ramp_{name}.u")
    b.add("g", Gain(K=K))
    b.add("mux", blocks.library.Mux(widths=[3, 3]))
    b.connect("ramp_a.y", "mux.u1")
    b.connect("ramp_b.y", "mux.u2")
    b.connect("mux.y", "g.u")
    b.record("g.y", "mux.y")
    d = b.build()
    native = Simulator(d, batch=2, engine="compiled")
    assert native.meta["tick_loop"] == "native"
    python = Simulator(d, batch=2, engine="numpy")
    yn, yp = native.run(steps=60)["g.y"], python.run(steps=60)["g.y"]
    np.testing.assert_array_equal(yn, yp)
    u = python.results()["mux.y"]
    expected = np.asarray(K)[None, :, :] * u if np.ndim(K) == 2 else (
        np.asarray(K)[None, :, None] * u if np.ndim(K) == 1 and isinstance(K, PerRow)
        else np.asarray(K) * u)
    np.testing.assert_array_equal(yp, expected)


@pytest.mark.parametrize("K, D", [
    (2.5, 2.5 * np.eye(3)),
    ([1.0, 10.0, 100.0], np.diag([1.0, 10.0, 100.0])),
    ([[1.0, 10.0, 100.0], [0.0, -1.0, 2.0]], np.array([[1.0, 10.0, 100.0], [0.0, -1.0, 2.0]])),
])
def test_the_exact_state_space_of_each_form(K, D):
    b = DiagramBuilder(T)
    b.add("u", Inport(width=3))
    b.add("g", Gain(K=K))
    b.connect("u.y", "g.u")
    b.record("g.y")
    ss = blocks.to_control(b.build(), linear=True)
    assert ss.nstates == 0
    np.testing.assert_array_equal(ss.D, D)


def test_the_schema_takes_the_three_forms_and_says_what_a_list_means():
    import jsonschema

    from blocks import catalog
    from blocks.io.schema import diagram_schema

    schema = diagram_schema(catalog.registry())
    validator = jsonschema.Draft202012Validator(schema)
    for K in (2.0, [1, 10, 100], [[1, 10, 100]], {"per_row": [[1, 2], [3, 4]]}):
        data = {"T": 0.01, "blocks": {"g": {"type": "Gain", "params": {"K": K}}}}
        assert not list(validator.iter_errors(data)), K
    bad = {"T": 0.01, "blocks": {"g": {"type": "Gain", "params": {"K": [[[1.0]]]}}}}
    assert list(validator.iter_errors(bad))
    gain = schema["$defs"]["Gain"]
    assert "element-wise" in gain["properties"]["params"]["properties"]["K"]["description"]
