"""The checked loop runs each phase's output calls as one straight-line function
(blocks.core.rhs.straight_line); an output raising at a tick is still named by its own block
and time, in a single-rate and a multirate diagram, and the loop's numbers are the calls'
own."""
import numpy as np
import pytest

from blocks.core import Block, DiagramBuilder, Param, SimulationError, Simulator
from blocks.core.contract import Clock
from blocks.core.rhs import straight_line
from blocks.library import Constant, Gain


class FailsAt(Block):
    """y = u, raising from the tick at t_fail (s) on."""

    t_fail = Param(0.3, kind="float", doc="first failing tick, s")

    def setup(self):
        self.add_input("u", 1)
        self.add_output("y", 1, depends_on=("u",))

    def outputs(self, t, ctx):
        if t >= self.t_fail - 1e-12:
            raise RuntimeError("output failed")
        np.copyto(ctx.y, ctx.u)


def chain(every: int, t_fail: float):
    b = DiagramBuilder(0.1)
    b.add("c", Constant(value=2.0))
    b.add("g", Gain(K=3.0))
    b.add("bad", FailsAt(t_fail=t_fail, every=every))
    b.add("after", Gain(K=0.5))
    for wire in ("c.y -> g.u", "g.y -> bad.u", "bad.y -> after.u"):
        b.connect(*(s.strip() for s in wire.split("->")))
    b.record("g.y", "bad.y", "after.y")
    return b.build()


@pytest.mark.parametrize("every, t_fail", [(1, 0.3), (2, 0.4)])
def test_an_output_raising_at_a_tick_is_named_with_its_time(every, t_fail):
    with pytest.raises(SimulationError, match=rf"block 'bad' failed at t = {t_fail:g} s: "
                                              r"RuntimeError: output failed") as info:
        Simulator(chain(every, t_fail)).run(steps=10)
    assert info.value.block == "bad"
    res = info.value.results
    assert len(res) == round(t_fail / 0.1)  # the ticks before it, recorded
    np.testing.assert_array_equal(res.row("after.y")[:, 0], 3.0)


def test_straight_line_makes_the_calls_in_order_and_names_the_one_that_raised():
    clock, seen = Clock(), []
    clock.t = 1.5

    def boom():
        raise ValueError("third")

    calls = [lambda: seen.append("a"), lambda: seen.append("b"), boom, lambda: seen.append("d")]
    run, raised_in = straight_line(calls, clock)
    with pytest.raises(ValueError) as info:
        run()
    assert seen == ["a", "b"]
    assert raised_in(info.value) is boom
    assert raised_in(ValueError("elsewhere")) is None


def test_the_generated_functions_are_compiled_once_per_simulator_not_per_solver(monkeypatch):
    """sampled_data.yaml starts a new solver every tick (a discrete controller drives the plant):
    every one of them must reuse the right-hand side compiled with the Simulator (compiling it
    per solver made such runs 60 % slower)."""
    import builtins
    from pathlib import Path

    from blocks.io import load_diagram

    sim = Simulator(load_diagram(Path(__file__).resolve().parents[2] / "diagrams" / "sampled_data.yaml"))
    assert not sim._continuous.carries  # the case where solvers are made tick after tick
    sim.run()
    compiled = []
    real = builtins.compile
    monkeypatch.setattr(builtins, "compile", lambda *a, **k: compiled.append(a[1]) or real(*a, **k))
    sim.reset()
    result = sim.run()
    assert result.meta["tick_loop"] == "python" and len(result["plant.y"]) > 100
    assert compiled == []
