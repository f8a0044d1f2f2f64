"""The engine registry and the loop-backend protocol, with a fake engine of the test's own.

Core knows no engine but numpy: an engine registers itself, an implementation of a block by
registration, and a loop backend runs the published plan. Here a fake engine, "fake", gives
Gain an implementation (the same product by a kernel of its own) and a loop backend that runs
the plan's steps itself; the tests check what a run asks for, what it runs and records, the
notices, and the protocol's hand-back to the checked loop.
"""
from __future__ import annotations

import dataclasses
from functools import partial

import numpy as np
import pytest

from blocks.core import DiagramBuilder, DiagramError, DivergenceError, Simulator, engines
from blocks.library import Constant, Gain, Sum, UnitDelay

T = 0.01


class CountingLoop:
    """A loop backend running the plan's steps in Python, recording as the checked loop does,
    and handing back every tick where a value is not finite (and every tick with frozen rows)."""

    name = "counting"

    def __init__(self, plan, arena, recorder):
        self.plan, self.arena, self.recorder, self.ticks = plan, arena, recorder, 0

    def run(self, k0, k1, frozen):
        if frozen is not None:
            return k0, k1
        rec, width = self.recorder, self.plan.recorded_width
        for k in range(k0, k1):
            saved = self.arena.copy()
            outs, upds = self.plan.phases[k % len(self.plan.phases)]
            for step in outs:
                step.call()
            if not np.isfinite(self.arena).all():
                self.arena[...] = saved  # outputs are pure: the checked loop computes them again
                return k, k + 1
            rec.reserve(1)
            rec.buffer[rec.n] = self.arena[:, :width]
            rec.n += 1
            for step in upds:
                step.call()
            self.ticks += 1
        return k1, k1


@pytest.fixture
def fake_engine(monkeypatch):
    """Registers "fake" (available) for the test only, with a Gain implementation."""
    monkeypatch.setattr(engines, "_ENGINES", dict(engines._ENGINES))
    monkeypatch.setattr(engines, "_IMPLEMENTATIONS", dict(engines._IMPLEMENTATIONS))
    monkeypatch.setattr(engines, "_NOTICED", set())
    made = []

    def loop(plan, arena, recorder):
        made.append(CountingLoop(plan, arena, recorder))
        return made[-1]

    engine = engines.register_engine(engines.Engine("fake", "a test's engine", lambda: None, loop=loop))

    @engines.implementation(Gain, "fake")
    def fake_gain(block, ctx):
        if ctx._mul is not np.multiply:
            return None  # a matrix gain: not covered, the block runs its numpy code
        return [partial(np.multiply, ctx.u, ctx._KT, ctx.y)], None

    return engine, made


def loop_diagram(gain=0.5, pole=1.0):
    """y[k+1] = pole·y[k] + gain·(1 − y[k]) through Sum, Gain and UnitDelay."""
    b = DiagramBuilder(T)
    b.add("ref", Constant(value=1.0))
    b.add("err", Sum(signs="+-"))
    b.add("K", Gain(K=gain))
    b.add("d", UnitDelay())
    b.add("P", Gain(K=pole))
    b.add("acc", Sum(signs="++"))
    for src, dst in [("ref.y", "err.u1"), ("d.y", "err.u2"), ("err.y", "K.u"), ("K.y", "acc.u1"),
                     ("P.y", "acc.u2"), ("d.y", "P.u"), ("acc.y", "d.u")]:
        b.connect(src, dst)
    b.record("d.y", "K.y")
    return b.build()


def test_a_registered_engine_is_a_choice_and_its_implementation_and_loop_run(fake_engine):
    engine, made = fake_engine
    assert engines.engine_names()[:2] == ("auto", "numpy") and "fake" in engines.engine_names()
    sim = Simulator(loop_diagram(), engine="fake")
    assert dict(sim.plan.engines) == {"K": "fake", "P": "fake"}
    assert sim.meta["engine"] == "fake" and sim.meta["tick_loop"] == "counting"
    res = sim.run(steps=50)
    reference = Simulator(loop_diagram(), engine="numpy").run(steps=50)
    assert made[-1].ticks == 50 and reference.meta["engine"] == "numpy"
    for name in reference.names:
        np.testing.assert_array_equal(res[name], reference[name])


def test_a_configuration_the_implementation_does_not_cover_runs_numpy_and_is_recorded(fake_engine):
    b = DiagramBuilder(T)
    b.add("u", Constant(value=[1.0, 2.0]))
    b.add("M", Gain(K=[[1.0, 2.0], [3.0, 4.0]]))  # a matrix: the fake declines it
    b.add("S", Gain(K=2.0))
    b.connect("u.y", "M.u")
    b.connect("M.y", "S.u")
    sim = Simulator(b.build(), engine="fake")
    assert dict(sim.plan.engines) == {"M": "numpy", "S": "fake"}
    assert sim.meta["engine"] == "mixed" and sim.meta["engines"] == {"M": "numpy", "S": "fake"}


def test_the_loop_hands_a_non_finite_tick_to_the_checked_loop_which_names_it(fake_engine):
    engine, made = fake_engine
    sim = Simulator(loop_diagram(gain=0.5, pole=3.0), engine="fake")  # |3 − 0.5| > 1: diverges
    with pytest.raises(DivergenceError) as info:
        sim.run(steps=2000)
    reference = Simulator(loop_diagram(gain=0.5, pole=3.0), engine="numpy")
    with pytest.raises(DivergenceError) as ref:
        reference.run(steps=2000)
    assert str(info.value) == str(ref.value) and info.value.time == ref.value.time
    assert sim.k == reference.k and made[-1].ticks == sim.k - 1
    np.testing.assert_array_equal(info.value.results["d.y"], ref.value.results["d.y"])


def test_a_backend_that_makes_no_progress_is_a_bug_not_a_hang(fake_engine, monkeypatch):
    monkeypatch.setattr(CountingLoop, "run", lambda self, k0, k1, frozen: (k0, k0))
    with pytest.raises(RuntimeError, match="returned"):
        Simulator(loop_diagram(), engine="fake").run(steps=5)


def test_unavailable_engines_fall_back_with_a_notice_only_when_asked_for_by_name(fake_engine, capsys):
    engine, _ = fake_engine
    engines.register_engine(dataclasses.replace(engine, unavailable=lambda: "no fake hardware"))
    auto = Simulator(loop_diagram(), engine="auto")
    assert "fake" not in auto.plan.engines.values() and capsys.readouterr().err == ""
    for _ in range(2):
        named = Simulator(loop_diagram(), engine="fake")
        assert set(named.plan.engines.values()) == {"numpy"} and named.meta["engine"] == "numpy"
    assert capsys.readouterr().err == "blocks: fake engine unavailable, using numpy (no fake hardware)\n"
    assert engines.engine_that_runs("fake") == "numpy"


def test_an_implementation_that_cannot_run_here_leaves_its_blocks_on_numpy(fake_engine):
    engines.implementation(Gain, "fake", unavailable=lambda: "no fake library")(lambda b, c: None)
    sim = Simulator(loop_diagram(), engine="fake")
    assert set(sim.plan.engines.values()) == {"numpy"}
    assert engines.engine_that_runs("fake", {Gain, Sum}) == "mixed"  # in the keys: not "fake"
    assert engines.engine_that_runs("fake", {Sum}) == "fake"


def test_engine_names_are_checked_and_reserved(fake_engine):
    with pytest.raises(DiagramError, match="engine must be one of auto, numpy, .*fake.*, got 'cuda'"):
        Simulator(loop_diagram(), engine="cuda")
    for reserved in ("auto", "numpy"):
        with pytest.raises(ValueError, match="not a name an engine can register"):
            engines.register_engine(engines.Engine(reserved, "", lambda: None))


def test_the_plan_is_immutable():
    sim = Simulator(loop_diagram(), engine="numpy")
    with pytest.raises(dataclasses.FrozenInstanceError):
        sim.plan.T = 1.0
    with pytest.raises(TypeError):
        sim.plan.engines["K"] = "fake"
    step = sim.plan.steps()[0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        step.call = None
