"""TransportDelay against the shifted input, and Function against the formula it is given;
a diagram file cannot name Function's callable, and says so."""
from __future__ import annotations

import numpy as np
import pytest

from blocks.core import DiagramBuilder, DiagramError, Simulator
from blocks.core.errors import SimulationError
from blocks.io import diagram_from_text
from blocks.library import Constant, Function, Sum, TransportDelay

N = 25


def signal(seed, width=2):
    return np.random.default_rng(seed).standard_normal((N, width))


@pytest.mark.parametrize("ticks", [1, 3, 7])
def test_transport_delay_shifts_by_whole_ticks(run_alone, ticks):
    u = signal(1)
    y = run_alone(TransportDelay(ticks=ticks, initial=[0.5, -1.0]), {"u": u}, n=N)["y"][:, 0]
    np.testing.assert_array_equal(y[:ticks], np.tile([0.5, -1.0], (ticks, 1)))
    np.testing.assert_array_equal(y[ticks:], u[:N - ticks])


def test_transport_delay_breaks_an_algebraic_loop():
    # x[k] = x[k - 3] + 1: a loop through the delay alone, which has no feedthrough
    b = DiagramBuilder(0.01)
    b.add("one", Constant(value=1.0))
    b.add("sum", Sum())
    b.add("delay", TransportDelay(ticks=3))
    b.connect("one.y", "sum.u1")
    b.connect("delay.y", "sum.u2")
    b.connect("sum.y", "delay.u")
    y = Simulator(b.build()).run(steps=9)["sum.y"][:, 0, 0]
    np.testing.assert_array_equal(y, [1, 1, 1, 2, 2, 2, 3, 3, 3])


def test_function_computes_its_callable_on_the_inputs(run_alone):
    a, b = signal(2), signal(3, width=1)
    seen = []

    def fn(t, u1, u2):
        seen.append(u1.flags.writeable)
        return u1 * u2 + t, np.sum(u1, axis=1, keepdims=True)

    y = run_alone(Function(fn=fn, input_widths=[2, 1], output_widths=[2, 1]), {"u1": a, "u2": b},
                  n=N)
    t = np.arange(N) * 0.01
    np.testing.assert_allclose(y["y1"][:, 0], a * b + t[:, None], rtol=1e-15)
    np.testing.assert_allclose(y["y2"][:, 0, 0], a[:, 0] + a[:, 1], rtol=1e-15)
    assert not any(seen)  # the inputs are read-only views


def test_function_without_feedthrough_is_its_callable_one_tick_late(run_alone):
    a = signal(4)
    y = run_alone(Function(fn=lambda t, u: 2 * u, input_widths=[2], output_widths=[2],
                           feedthrough=False, initial=9.0), {"u1": a}, n=N)["y"][:, 0]
    np.testing.assert_array_equal(y[0], [9.0, 9.0])
    np.testing.assert_array_equal(y[1:], 2 * a[:-1])
    # no feedthrough: it can close a loop alone (y = f(y) one tick late)
    b = DiagramBuilder(0.01)
    b.add("f", Function(fn=lambda t, u: u + 1.0, feedthrough=False))
    b.connect("f.y", "f.u1")
    np.testing.assert_array_equal(Simulator(b.build()).run(steps=4)["f.y"][:, 0, 0], [0, 1, 2, 3])


def test_function_result_of_the_wrong_shape_names_block_and_output(run_alone):
    with pytest.raises(SimulationError, match=r"block 'blk'.*fn's y has shape \(1, 3\), expected "
                                              r"\(1, 2\) \(batch, width\) or \(2,\)$"):
        run_alone(Function(fn=lambda t, u: np.zeros((1, 3)), output_widths=[2]), {"u1": signal(5, 1)})
    with pytest.raises(SimulationError, match="fn must return a tuple of 2 outputs"):
        run_alone(Function(fn=lambda t, u: u, output_widths=[1, 1]), {"u1": signal(5, 1)})
    with pytest.raises(DiagramError, match="parameter 'fn'.*must be callable"):
        run_alone(Function(fn=3.0), {"u1": signal(5, 1)})


def test_a_diagram_file_cannot_name_function_s_callable():
    with pytest.raises(DiagramError, match="parameter 'fn'.*only be given from Python"):
        diagram_from_text("T: 0.01\nblocks:\n  f: {type: Function, params: {fn: numpy.sin}}\n")
    with pytest.raises(DiagramError, match="parameter 'fn'.*a diagram file names no code.*plugin"):
        diagram_from_text("T: 0.01\nblocks:\n  f: {type: Function}\n")
