"""Subsystems from Python: a built Diagram added as a block is flattened when the including
diagram is built (blocks.core.flatten); checked against the same blocks wired flat by hand."""
from __future__ import annotations

import numpy as np
import pytest

from blocks.core import DiagramBuilder, DiagramError, simulate
from blocks.library import Constant, Gain, Inport, Outport, Sine, Sum, UnitDelay

T = 0.1


def _filter(K: float = 3.0, name: str = "filt"):
    """u -> K·u (y, feedthrough) and its delay (late, no feedthrough)."""
    b = DiagramBuilder(T, name=name)
    b.add("u", Inport(width=2))
    b.add("g", Gain(K=K))
    b.add("d", UnitDelay())
    b.add("y", Outport())
    b.add("late", Outport(width=2))
    b.connect("u.y", "g.u")
    b.connect("g.y", "y.u")
    b.connect("g.y", "d.u")
    b.connect("d.y", "late.u")
    return b.build()


def _nested():
    """Two filters in series inside a middle subsystem."""
    b = DiagramBuilder(T, name="mid")
    b.add("u", Inport(width=2))
    b.add("a", _filter(2.0))
    b.add("b", _filter(5.0))
    b.add("y", Outport())
    b.connect("u.y", "a.u")
    b.connect("a.late", "b.u")
    b.connect("b.y", "y.u")
    return b.build()


def test_nested_subsystems_compute_what_the_same_blocks_wired_flat_compute():
    top = DiagramBuilder(T, name="top", duration=1.0)
    top.add("src", Sine(amplitude=[1.0, 2.0], frequency=0.7))
    top.add("m", _nested())
    top.connect("src.y", "m.u")
    top.record("m.y")
    nested = simulate(top.build())

    flat = DiagramBuilder(T, name="flat", duration=1.0)
    flat.add("src", Sine(amplitude=[1.0, 2.0], frequency=0.7))
    flat.add("ga", Gain(K=2.0))
    flat.add("da", UnitDelay())
    flat.add("gb", Gain(K=5.0))
    flat.connect("src.y", "ga.u")
    flat.connect("ga.y", "da.u")
    flat.connect("da.y", "gb.u")
    flat.record("gb.y")
    by_hand = simulate(flat.build())
    np.testing.assert_array_equal(nested["m/b/g.y"], by_hand["gb.y"])
    assert np.abs(by_hand["gb.y"]).max() > 1.0  # something was computed


def test_the_flat_diagram_has_no_port_blocks_and_paths_for_names():
    top = DiagramBuilder(T, name="top")
    top.add("c", Constant(value=[1.0, 2.0]))
    top.add("m", _nested())
    top.connect("c.y", "m.u")
    d = top.build()
    assert sorted(d.blocks) == ["c", "m/a/d", "m/a/g", "m/b/d", "m/b/g"]
    assert {type(b).__name__ for b in d.blocks.values()} == {"Constant", "Gain", "UnitDelay"}
    assert set(d.subsystems) == {"m", "m/a", "m/b"}
    assert d.aliases["m.y"] == "m/b/g.y" and d.aliases["m/b.u"] == "m/a/d.y"
    text = d.describe_schedule()
    assert "subsystems:" in text and "    m/a (from Python): inputs: u; outputs: y, late; blocks: g, d" in text


def test_records_name_subsystem_ports_by_the_signal_in_their_place():
    top = DiagramBuilder(T, name="top", duration=0.3)
    top.add("c", Constant(value=[1.0, 2.0]))
    top.add("f", _filter())
    top.connect("c.y", "f.u")
    top.record("f.y", "f", "f/g.u")
    d = top.build()
    assert d.recorded == ("f/g.y", "f/d.y", "f/g.u")
    res = simulate(d)
    np.testing.assert_array_equal(res["f/g.y"][-1], [[3.0, 6.0]])


def test_per_port_feedthrough_comes_from_inside_a_loop_through_the_late_port_is_no_loop():
    top = DiagramBuilder(T, name="top", duration=0.5)
    top.add("c", Constant(value=[1.0, 1.0]))
    top.add("s", Sum(signs="+-"))
    top.add("f", _filter(0.5))
    top.connect("c.y", "s.u1")
    top.connect("s.y", "f.u")
    top.connect("f.late", "s.u2")  # through the delay: computable
    top.record("s.y")
    res = simulate(top.build())
    # s[k] = 1 - 0.5 s[k-1], s[0] = 1
    expected = [1.0]
    for _ in range(4):
        expected.append(1.0 - 0.5 * expected[-1])
    np.testing.assert_allclose(res["s.y"][:, 0, 0], expected)


def test_a_loop_through_the_feedthrough_port_is_printed_across_the_boundary():
    top = DiagramBuilder(T, name="top")
    top.add("c", Constant(value=[1.0, 1.0]))
    top.add("s", Sum(signs="+-"))
    top.add("m", _nested())
    top.connect("c.y", "s.u1")
    top.connect("s.y", "m.u")
    top.connect("m.y", "s.u2")
    # m.y is b's feedthrough output, but b reads a's late port: no loop
    top.build()
    top2 = DiagramBuilder(T, name="top2")
    top2.add("c", Constant(value=[1.0, 1.0]))
    top2.add("s", Sum(signs="+-"))
    top2.add("f", _filter())
    top2.connect("c.y", "s.u1")
    top2.connect("s.y", "f.u")
    top2.connect("f.y", "s.u2")
    with pytest.raises(DiagramError, match=r"algebraic loop .*: s\.y -> f/g\.u -> f/g\.y -> "
                                           r"s\.u2 -> s\.y"):
        top2.build()


@pytest.mark.parametrize("wire, message", [
    (None, r"input of subsystem 'f' has no driver \(wire something to 'f\.u'\)"),
    ("f.v", r"subsystem 'f' has no input 'v' \(inputs: u; outputs: y, late\)"),
])
def test_subsystem_inputs_must_be_driven_and_exist(wire, message):
    top = DiagramBuilder(T, name="top")
    top.add("c", Constant(value=[1.0, 1.0]))
    top.add("f", _filter())
    top.add("g", Gain(K=1.0))
    top.connect("f.y", "g.u")
    if wire:
        top.connect("c.y", wire)
    with pytest.raises(DiagramError, match=message):
        top.build()


def test_an_unknown_output_of_a_subsystem_names_its_ports():
    top = DiagramBuilder(T, name="top")
    top.add("c", Constant(value=[1.0, 1.0]))
    top.add("f", _filter())
    top.add("g", Gain(K=1.0))
    top.connect("c.y", "f.u")
    top.connect("f.z", "g.u")
    with pytest.raises(DiagramError, match=r"subsystem 'f' has no output 'z'"):
        top.build()


def test_an_inport_width_is_checked_against_its_outer_driver():
    top = DiagramBuilder(T, name="top")
    top.add("c", Constant(value=[1.0, 1.0, 1.0]))
    top.add("f", _filter())
    top.connect("c.y", "f.u")
    with pytest.raises(DiagramError, match=r"width mismatch: 'c\.y' has width 3 but the "
                                           r"subsystem port 'f\.u' has width 2"):
        top.build()


def test_an_outport_left_undriven_inside_is_an_error():
    b = DiagramBuilder(T, name="open")
    b.add("u", Inport(width=1))
    b.add("y", Outport(width=1))
    b.add("g", Gain(K=1.0))
    b.connect("u.y", "g.u")
    with pytest.raises(DiagramError, match=r"input of Outport has no driver"):
        b.build()


def test_a_subsystem_built_with_another_T_is_refused():
    top = DiagramBuilder(0.05, name="top")
    with pytest.raises(DiagramError, match=r"built with T = 0.1 s, the diagram runs at T = 0.05 s"):
        top.add("f", _filter())


def test_a_subsystem_name_is_one_name():
    top = DiagramBuilder(T, name="top")
    top.add("f", _filter())
    with pytest.raises(DiagramError, match="already exists"):
        top.add("f", Gain(K=1.0))


def test_two_instances_draw_their_own_random_numbers():
    """Streams are keyed by the block's path, so two copies of one subsystem differ."""
    from blocks.core.block import stream_key

    assert stream_key("a/g") != stream_key("b/g")


def test_the_subsystem_diagram_itself_is_untouched_and_reusable():
    f = _filter()
    for name in ("one", "two"):
        top = DiagramBuilder(T, name=name, duration=0.2)
        top.add("c", Constant(value=[1.0, 1.0]))
        top.add("f", f)
        top.connect("c.y", "f.u")
        simulate(top.build())
    assert sorted(f.blocks) == ["d", "g", "late", "u", "y"]
    assert f.blocks["g"]._owner == "diagram 'filt'"


def test_a_subsystem_alone_is_a_python_control_system_of_its_ports():
    import control

    from blocks.analysis import to_control

    sys = to_control(_filter(3.0), linear=True)
    assert list(sys.input_labels) == ["u:y[0]", "u:y[1]"]
    assert list(sys.output_labels) == ["y:y[0]", "y:y[1]", "late:y[0]", "late:y[1]"]
    # y = 3u now, late = 3u one tick later: D and the transfer through the delay
    np.testing.assert_allclose(sys.D, [[3, 0], [0, 3], [0, 0], [0, 0]])
    tf = control.ss2tf(sys[2, 0])
    np.testing.assert_allclose(tf(2.0), 3.0 / 2.0)  # 3 z^-1 at z = 2
