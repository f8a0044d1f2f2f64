"""A replayable diagram runs chunks of ticks with one finiteness check per chunk; when the check
fails the chunk runs again tick by tick. Every result must equal the tick-by-tick loop's."""
import numpy as np
import pytest

from blocks.core import DiagramBuilder, DivergenceError, Simulator
from blocks.core.loops import SpeculativeLoop
from blocks.core.params import PerRow
from blocks.library import Constant, Gain, LTISystem, Sum, UnitDelay

T = 0.01


def loop(pole, gain, batch=1):
    """x[k+1] = pole·x[k] + u[k], u = gain·(1 − x): diverges (to inf, then NaN) for |pole − gain| > 1."""
    b = DiagramBuilder(T, name="spec")
    b.add("ref", Constant(value=1.0))
    b.add("err", Sum(signs="+-"))
    b.add("K", Gain(K=gain))
    b.add("plant", LTISystem(A=[[pole]], B=[[1.0]], C=[[1.0]], D=[[0.0]], domain="discrete"))
    b.add("held", UnitDelay())
    for src, dst in [("ref.y", "err.u1"), ("plant.y", "err.u2"), ("err.y", "K.u"),
                     ("K.y", "plant.u"), ("K.y", "held.u")]:
        b.connect(src, dst)
    b.record("plant.y", "K.y", "held.y")
    return Simulator(b.build(), batch=batch, engine="numpy")  # core's own loops, no engine's


def tick_by_tick(sim):
    sim._backend = None  # the loop that checks every tick
    return sim


def assert_same_results(a, b):
    assert len(a) == len(b) and a.status == b.status and a.divergences == b.divergences
    for sig in a.signals:
        np.testing.assert_array_equal(a[sig], b[sig])


def test_a_stable_run_equals_the_tick_by_tick_loop_bit_for_bit():
    fast, slow = loop(1.0, 0.5), tick_by_tick(loop(1.0, 0.5))
    assert isinstance(fast._backend, SpeculativeLoop)  # else this compares the loop with itself
    for sim in (fast, slow):
        sim.step(3)
        sim.step(300)  # chunks of 256 and a tail
        sim.run(steps=501)
    assert_same_results(fast.results(), slow.results())
    assert fast.k == slow.k == 804
    np.testing.assert_array_equal(fast.signal("plant.x"), slow.signal("plant.x"))


def test_divergence_stops_at_its_tick_with_the_partial_results():
    errors = []
    for sim in (loop(3.0, 0.5), tick_by_tick(loop(3.0, 0.5))):
        with pytest.raises(DivergenceError) as info:
            sim.run(steps=3000)
        errors.append((info.value, sim))
    (fast, fs), (slow, ss) = errors
    assert str(fast) == str(slow) and "plant" in str(fast)
    assert (fast.block, fast.signal, fast.time) == (slow.block, slow.signal, slow.time)
    # 2.5^k passes the largest double near k = 775: far inside the fourth chunk
    assert 700 < fast.time / T < 800
    assert_same_results(fast.results, slow.results)
    assert fs.k == ss.k and len(fast.results) == round(fast.time / T) + 1


def test_in_a_batch_the_diverging_row_is_frozen_and_the_others_run_on():
    gains = PerRow([0.5, -1.6, 0.2])  # row 1: pole − gain = 2.6
    fast, slow = loop(1.0, gains, batch=3), tick_by_tick(loop(1.0, gains, batch=3))
    a, b = fast.run(steps=1200), slow.run(steps=1200)
    assert a.diverged_rows == [1] and a.status == "complete"
    assert_same_results(a, b)
    assert np.isfinite(a["plant.y"][:, [0, 2]]).all()


def test_diagrams_with_a_non_replayable_block_are_checked_every_tick():
    from blocks.library import Integrator

    b = DiagramBuilder(T)
    b.add("c", Constant(value=1.0))
    b.add("i", Integrator(method="forward"))
    b.connect("c.y", "i.u")
    b.record("i.y")
    assert Simulator(b.build(), engine="numpy")._backend is None
