"""The per-tick finiteness check finds a non-finite value at the tick it appears, whichever
way it is computed (one dot product for small arenas, element-wise for large batches)."""
import numpy as np
import pytest

from blocks.core import DiagramBuilder, DivergenceError, Simulator
from blocks.core.planning import _DOT_CHECK_MAX
from blocks.library import Gain, Inport


WIDTH = 50


@pytest.mark.parametrize("batch", [1, _DOT_CHECK_MAX // (2 * WIDTH) + 1])  # arena 100 or > max values
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nonfinite_value_stops_the_run_at_its_tick(batch, bad):
    b = DiagramBuilder(0.01)
    b.add("u", Inport(width=WIDTH))
    b.add("k", Gain(K=2.0))
    b.connect("u.y", "k.u")
    b.record("k.y")
    sim = Simulator(b.build(), batch=batch)
    assert (sim.arena.size > _DOT_CHECK_MAX) == (batch > 1)
    sim.step(3)
    value = np.zeros((batch, WIDTH))
    value[batch - 1, 7] = bad
    sim.set_input("u.y", value)
    if batch == 1:
        with pytest.raises(DivergenceError) as info:
            sim.run(steps=5)
        assert info.value.time == pytest.approx(0.03) and info.value.batch_index == 0
    else:  # one row of a batch: that row is frozen, the others run on
        (d,) = sim.run(steps=5).divergences
        assert d["time"] == pytest.approx(0.03) and d["row"] == batch - 1 and d["signal"] == "u.y"
