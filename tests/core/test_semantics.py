"""Tick semantics of the Simulator against hand-written numpy loops.

At tick k (t = k·T): every output is computed, in dependency order, from the state x[k] and the
inputs of the same tick; then every state advances to x[k+1] at once. No hidden delays.
"""
from __future__ import annotations

import numpy as np
import pytest

from blocks.core import (Block, DiagramBuilder, DiagramError, DivergenceError, Param, Results,
                         SimulationError, Simulator, build)
from blocks.library import (Constant, Differencer, Gain, Inport, Integrator, LTISystem, Sine,
                            Step, Sum, UnitDelay)

T = 0.01


# ---------------------------------------------------------------------- test-only blocks
class Noise(Block):
    """Gaussian noise from the run's per-row generators (tests seeding)."""

    width = Param(1, kind="int", minimum=1)

    def setup(self):
        self.add_output("y", self.width, depends_on=())

    def outputs(self, t, ctx):
        for row, rng in enumerate(ctx.rngs):
            ctx.y[row] = rng.standard_normal(self.width)


class RandomWalk(Block):
    """x[k+1] = x[k] + noise: a state whose initial value is drawn in reset."""

    def setup(self):
        self.add_output("y", 1, depends_on=())
        self.add_state("x", 1)

    def reset(self, ctx):
        for row, rng in enumerate(ctx.rngs):
            ctx.x[row] = rng.uniform(-1, 1)

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.x)

    def update(self, t, ctx):
        for row, rng in enumerate(ctx.rngs):
            ctx.x[row] += rng.standard_normal()


class BadOutput(Block):
    """y = u, except element 1 of batch row ``row`` becomes ``value`` from tick ``tick`` on."""

    tick = Param(3, kind="int")
    row = Param(0, kind="int")
    value = Param(np.nan, kind="object")

    def setup(self):
        self.add_input("u", 2)
        self.add_output("y", 2)

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.u)
        if t >= self.tick * ctx.T - 1e-12 and self.row < ctx.batch:
            ctx.y[self.row, 1] = self.value


class BadState(Block):
    """Output 0 always (finite); its state becomes inf in the update at tick ``tick``."""

    tick = Param(3, kind="int")
    row = Param(0, kind="int")

    def setup(self):
        self.add_output("y", 1, depends_on=())
        self.add_state("s", 3)

    def outputs(self, t, ctx):
        ctx.y[...] = 0.0

    def update(self, t, ctx):
        ctx.s += 1.0
        if abs(t - self.tick * ctx.T) < 1e-12:
            ctx.s[self.row, 2] = np.inf


class Raises(Block):
    """y = u until tick ``tick``, then raises inside ``outputs``."""

    tick = Param(4, kind="int")

    def setup(self):
        self.add_input("u", None)
        self.add_output("y", like="u")

    def outputs(self, t, ctx):
        if t >= self.tick * ctx.T - 1e-12:
            raise ZeroDivisionError("deliberate failure")
        np.copyto(ctx.y, ctx.u)


# ---------------------------------------------------------------------- a feedback loop
K = np.array([[0.8, -0.3], [0.2, 0.5]])
A = np.array([[0.9, 0.1], [-0.05, 0.85]])
B = np.array([[0.1, 0.0], [0.05, 0.2]])
C = np.array([[1.0, 0.5], [0.0, 1.0]])
D = np.array([[0.3, 0.0], [0.1, 0.2]])      # feedthrough: the loop is closed only by the delay
AMP, FREQ, PHASE = np.array([1.0, 0.5]), np.array([0.7, 1.3]), np.array([0.2, -0.4])
X0 = np.array([0.3, -0.2])
DELAY0 = np.array([0.05, -0.1])


def loop_diagram():
    """r (Sine) -> e = r - z + f -> u = K e -> plant (D != 0) -> w = backward integral
    -> z = delay(w) -> back to e;  f = forward integral of u -> back to e.
    Also a trapezoidal integral of the plant output, recorded."""
    b = DiagramBuilder(T)
    b.add("r", Sine(amplitude=AMP, frequency=FREQ, phase=PHASE))
    b.add("e", Sum(signs="+-+"))
    b.add("g", Gain(K=K))
    b.add("plant", LTISystem(A=A, B=B, C=C, D=D, domain="discrete", x0=X0))
    b.add("w", Integrator(method="backward"))
    b.add("z", UnitDelay(initial=DELAY0))
    b.add("f", Integrator(method="forward", initial=[0.01, 0.02]))
    b.add("trap", Integrator(method="trapezoidal"))
    for src, dst in [("r.y", "e.u1"), ("z.y", "e.u2"), ("f.y", "e.u3"), ("e.y", "g.u"),
                     ("g.y", "plant.u"), ("plant.y", "w.u"), ("w.y", "z.u"), ("g.y", "f.u"),
                     ("plant.y", "trap.u")]:
        b.connect(src, dst)
    b.record("r.y", "e.y", "g.y", "plant.y", "w.y", "z.y", "f.y", "trap.y", "plant.x", "z.x")
    return b.build()


def loop_reference(n):
    """The same diagram as an explicit numpy loop."""
    xp, xw, xz, xf, xt = X0.copy(), np.zeros(2), DELAY0.copy(), np.array([0.01, 0.02]), np.zeros(2)
    out = {k: [] for k in ("r.y", "e.y", "g.y", "plant.y", "w.y", "z.y", "f.y", "trap.y",
                           "plant.x", "z.x")}
    for k in range(n):
        t = k * T
        # outputs at tick k, from x[k] and this tick's inputs, in dependency order
        r = AMP * np.sin(2 * np.pi * FREQ * t + PHASE)
        z = xz.copy()
        f = xf.copy()
        e = r - z + f
        u = K @ e
        yp = C @ xp + D @ u
        started = k > 0  # integrators output their 'initial' at t = 0
        w = xw + T * yp * started
        tr = xt + T / 2 * yp * started
        for key, v in (("r.y", r), ("e.y", e), ("g.y", u), ("plant.y", yp), ("w.y", w),
                       ("z.y", z), ("f.y", f), ("trap.y", tr), ("plant.x", xp), ("z.x", xz)):
            out[key].append(v.copy())
        # all states x[k] -> x[k+1] together
        xp, xw, xz, xf, xt = A @ xp + B @ u, w, w.copy(), xf + T * u, tr + T / 2 * yp
    return {k: np.array(v) for k, v in out.items()}


def test_feedback_loop_matches_numpy_loop():
    d = loop_diagram()
    n = 300
    res = Simulator(d).run(steps=n)
    ref = loop_reference(n)
    assert len(res) == n
    np.testing.assert_allclose(res.t, np.arange(n) * T, rtol=0, atol=1e-15)
    for name, expected in ref.items():
        assert res[name].shape == (n, 1, 2), name
        np.testing.assert_allclose(res.row(name), expected, rtol=1e-12, atol=1e-12, err_msg=name)
    # the loop really moves: not a trivially zero comparison
    assert np.ptp(res.row("plant.y")) > 0.1


def test_schedule_respects_feedthrough_and_breaks_loop_at_delay():
    d = loop_diagram()
    pos = {u.block: i for i, u in enumerate(d.order)}
    # feedthrough chain of the same tick
    assert pos["r"] < pos["e"] < pos["g"] < pos["plant"] < pos["w"]
    assert pos["plant"] < pos["trap"]
    # z and f read nothing at the same tick: the sum can run after them
    assert pos["z"] < pos["e"] and pos["f"] < pos["e"]


def test_hidden_delay_would_be_caught():
    """Sanity of the reference: shifting the plant output one tick changes it by much more than
    the tolerance, so a hidden delay in the simulator could not pass the loop test."""
    ref = loop_reference(100)
    assert np.max(np.abs(ref["plant.y"][1:] - ref["plant.y"][:-1])) > 1e-3


# ---------------------------------------------------------------------- multirate
def test_multirate_holds_outputs_and_updates_on_hits():
    n_every = 3
    b = DiagramBuilder(T)
    b.add("src", Sine(amplitude=2.0, frequency=1.1, phase=0.3))
    b.add("slow", Integrator(method="forward", initial=0.5, every=n_every))
    b.add("dslow", Differencer(every=2))
    b.add("fast", Gain(K=3.0))                     # fast block reading the held slow output
    b.add("trap", Integrator(method="trapezoidal", every=4))
    b.connect("src.y", "slow.u")
    b.connect("src.y", "dslow.u")
    b.connect("slow.y", "fast.u")
    b.connect("src.y", "trap.u")
    b.record("src.y", "slow.y", "slow.x", "dslow.y", "fast.y", "trap.y")
    d = b.build()
    n = 50
    res = Simulator(d).run(steps=n)

    xs, y_slow = 0.5, None
    prev, primed, y_d = 0.0, False, None
    xt, y_t = 0.0, None
    exp = {k: [] for k in ("slow.y", "slow.x", "dslow.y", "fast.y", "trap.y")}
    for k in range(n):
        t = k * T
        u = 2.0 * np.sin(2 * np.pi * 1.1 * t + 0.3)
        if k % n_every == 0:
            y_slow = xs
        if k % 2 == 0:
            y_d = (u - prev) / (2 * T) if primed else 0.0
        if k % 4 == 0:
            y_t = xt + 4 * T / 2 * u * (k > 0)
        exp["slow.y"].append(y_slow)
        exp["slow.x"].append(xs)
        exp["dslow.y"].append(y_d)
        exp["fast.y"].append(3.0 * y_slow)
        exp["trap.y"].append(y_t)
        if k % n_every == 0:
            xs = xs + n_every * T * u         # dt = n·T, only on hits
        if k % 2 == 0:
            prev, primed = u, True
        if k % 4 == 0:
            xt = y_t + 4 * T / 2 * u
    for name, values in exp.items():
        np.testing.assert_allclose(res.row(name)[:, 0], values, rtol=1e-12, atol=1e-13, err_msg=name)
    # held between hits: exactly constant over each window
    y = res.row("slow.y")[:, 0]
    for k in range(n):
        assert y[k] == y[k - k % n_every]


def test_multirate_lti_uses_n_times_T():
    import control
    sysc = control.ss([[0.0, 1.0], [-4.0, -0.4]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    b = DiagramBuilder(T)
    b.add("u", Step(time=0.0, after=1.0))
    b.add("p", LTISystem(sys=sysc, every=5))
    b.connect("u.y", "p.u")
    d = b.build()
    n = 200
    y = Simulator(d).run(steps=n).row("p.y")[:, 0]
    sysd = control.c2d(sysc, 5 * T, method="zoh")
    m = n // 5
    ref = control.forced_response(sysd, T=np.arange(m) * 5 * T, U=np.ones(m)).outputs
    np.testing.assert_allclose(y[::5], ref, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.repeat(y[::5], 5), y)


# ---------------------------------------------------------------------- batch and seeds
def noisy_diagram():
    b = DiagramBuilder(T)
    b.add("n", Noise(width=2))
    b.add("walk", RandomWalk())
    b.add("g", Gain(K=[[1.0, -0.5]]))
    b.add("s", Sum(signs="++"))
    b.add("i", Integrator(method="forward"))
    b.connect("n.y", "g.u")
    b.connect("g.y", "s.u1")
    b.connect("walk.y", "s.u2")
    b.connect("s.y", "i.u")
    b.record("n.y", "walk.y", "s.y", "i.y", "walk.x")
    return b.build()


def test_batch_rows_equal_their_own_batch1_runs():
    d = noisy_diagram()
    seeds = [11, 5, 11, 987654]
    res = Simulator(d, batch=len(seeds), seed=seeds).run(steps=40)
    assert res["i.y"].shape == (40, len(seeds), 1)
    for row, seed in enumerate(seeds):
        single = Simulator(d, batch=1, seed=seed).run(steps=40)
        for name in res.names:
            np.testing.assert_array_equal(res[name][:, row, :], single[name][:, 0, :], err_msg=name)
    # per-row seeds: equal seeds give equal rows, different seeds different rows
    np.testing.assert_array_equal(res["i.y"][:, 0], res["i.y"][:, 2])
    assert not np.array_equal(res["n.y"][:, 0], res["n.y"][:, 1])
    assert not np.array_equal(res["walk.x"][0, 0], res["walk.x"][0, 1])
    assert res.meta["seeds"] == seeds


def test_one_int_seed_for_every_row_and_seed_count_checked():
    d = noisy_diagram()
    res = Simulator(d, batch=2, seed=3).run(steps=5)
    np.testing.assert_array_equal(res["n.y"][:, 0], res["n.y"][:, 1])
    with pytest.raises(DiagramError, match="2 seeds for a batch of 3"):
        Simulator(d, batch=3, seed=[1, 2])


def test_reset_with_seed_is_bit_identical():
    d = noisy_diagram()
    sim = Simulator(d, seed=7)
    first = sim.run(steps=60)
    sim.reset(7)
    second = sim.run(steps=60)
    for name in first.names:
        np.testing.assert_array_equal(first[name], second[name])
    sim.reset(8)
    third = sim.run(steps=60)
    assert not np.array_equal(first["n.y"], third["n.y"])
    # reset without a seed keeps the last one
    sim.reset()
    fourth = sim.run(steps=60)
    np.testing.assert_array_equal(third["i.y"], fourth["i.y"])
    # a fresh simulator with the same seed agrees too
    np.testing.assert_array_equal(Simulator(d, seed=7).run(steps=60)["i.y"], first["i.y"])


def test_reset_after_run_restarts_time_and_state():
    d = loop_diagram()
    sim = Simulator(d)
    a = sim.run(steps=30)
    assert sim.k == 30 and sim.t == pytest.approx(30 * T)
    sim.reset()
    assert sim.k == 0
    b = sim.run(steps=30)
    for name in a.names:
        np.testing.assert_array_equal(a[name], b[name])


# ---------------------------------------------------------------------- step vs run
def test_step_equals_run():
    d = loop_diagram()
    whole = Simulator(d).run(steps=57)
    sim = Simulator(d)
    for k in range(57):
        sim.step()
        # signal() is what the last tick computed: the last recorded row
        np.testing.assert_array_equal(sim.signal("plant.y"), whole["plant.y"][k])
    stepped = sim.results()
    for name in whole.names:
        np.testing.assert_array_equal(stepped[name], whole[name])
    # mixing: step(20) then run(37 steps) also equals one run
    sim2 = Simulator(d)
    sim2.step(20)
    mixed = sim2.run(steps=37)
    assert len(mixed) == 57
    for name in whole.names:
        np.testing.assert_array_equal(mixed[name], whole[name])
    # run(duration) is round(duration / T) steps
    assert len(Simulator(d).run(duration=57 * T)) == 57


def test_run_argument_checks():
    sim = Simulator(loop_diagram())
    with pytest.raises(ValueError):
        sim.run()
    with pytest.raises(ValueError):
        sim.run(1.0, steps=3)
    with pytest.raises(ValueError):
        sim.run(steps=-1)


# ---------------------------------------------------------------------- set_input
def test_set_input_on_inport():
    b = DiagramBuilder(T)
    b.add("inp", Inport(width=2, value=[1.0, -1.0]))
    b.add("g", Gain(K=2.0))
    b.add("i", Integrator(method="forward"))
    b.connect("inp.y", "g.u")
    b.connect("g.y", "i.u")
    d = b.build()
    sim = Simulator(d)
    plan = {0: [1.0, -1.0], 3: [0.5, 4.0], 7: [-2.0, 0.0]}   # value emitted from that tick on
    u, x = np.array(plan[0]), np.zeros(2)
    exp_g, exp_i = [], []
    for k in range(12):
        if k in plan and k:
            sim.set_input("inp", plan[k])
            u = np.array(plan[k])
        sim.step()
        exp_g.append(2.0 * u)
        exp_i.append(x.copy())
        x = x + T * 2.0 * u
    res = sim.results()
    np.testing.assert_allclose(res.row("g.y"), exp_g, rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.row("i.y"), exp_i, rtol=1e-13, atol=1e-15)
    sim.set_input("inp.y", [9.0, 9.0])                 # 'block.port' form works too
    sim.step()
    np.testing.assert_array_equal(sim.signal("g.y"), [[18.0, 18.0]])
    with pytest.raises(KeyError):
        sim.set_input("g", [1.0, 1.0])                 # not an Inport
    with pytest.raises(KeyError):
        sim.set_input("nope", 1.0)
    sim.reset()                                         # back to the parameter value
    sim.step()
    np.testing.assert_array_equal(sim.signal("inp.y"), [[1.0, -1.0]])


# ---------------------------------------------------------------------- divergence
def bad_output_diagram(tick, row, value=np.nan):
    b = DiagramBuilder(T)
    b.add("src", Constant(value=[1.0, 2.0]))
    b.add("i", Integrator(method="forward"))
    b.add("bad", BadOutput(tick=tick, row=row, value=value))
    b.add("after", Gain(K=1.0))
    b.connect("src.y", "i.u")
    b.connect("i.y", "bad.u")
    b.connect("bad.y", "after.u")
    b.record("i.y", "bad.y", "after.y")
    return b.build()


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_divergence_on_nonfinite_output(tmp_path, value):
    # batch 1: the run stops with the place of the divergence and keeps what was computed
    d = bad_output_diagram(tick=6, row=0, value=value)
    sim = Simulator(d, meta={"note": "kept"})
    with pytest.raises(DivergenceError) as info:
        sim.run(steps=20)
    err = info.value
    # the first output to go bad, not the one downstream of it
    assert err.block == "bad"
    assert err.signal == "bad.y"
    assert err.time == pytest.approx(6 * T)
    assert err.batch_index == 0
    assert np.isnan(err.value) if np.isnan(value) else err.value == value
    msg = str(err)
    assert "diverged at t = 0.06" in msg and "'bad.y'" in msg and "'bad'" in msg
    assert "batch row 0" in msg and "element 1" in msg
    # partial results: every tick up to and including the failing one
    res = err.results
    assert res.status == "diverged"
    assert len(res) == 7
    clean = Simulator(bad_output_diagram(tick=10**6, row=0)).run(steps=7)
    np.testing.assert_array_equal(res["i.y"], clean["i.y"])
    np.testing.assert_array_equal(res["bad.y"][:6], clean["bad.y"][:6])
    last = res["bad.y"][6]
    assert not np.isfinite(last[0, 1]) and np.isfinite(last[0, 0])
    # saved and reloaded with its metadata
    path = res.save(tmp_path / "diverged.npz")
    back = Results.load(path)
    assert back.status == "diverged" and back.meta["note"] == "kept"
    assert "diverged at t =" in back.meta["message"]
    assert back.meta["diverged_at"] == pytest.approx(6 * T)
    np.testing.assert_array_equal(back["bad.y"], res["bad.y"])
    np.testing.assert_array_equal(back.t, res.t)
    assert sim.status == "diverged"


def test_divergence_on_nonfinite_state():
    b = DiagramBuilder(T)
    b.add("ok", Sine())
    b.add("s", BadState(tick=4, row=0))
    b.record("ok.y", "s.y", "s.s")
    d = b.build()
    with pytest.raises(DivergenceError) as info:
        Simulator(d).run(steps=20)
    err = info.value
    # the update at tick 4 writes x[5] = inf: found at tick 5, where that state is current
    assert (err.block, err.signal, err.batch_index) == ("s", "s.s", 0)
    assert err.time == pytest.approx(5 * T)
    assert err.value == np.inf
    assert "state 's.s'" in str(err) and "batch row 0" in str(err) and "element 2" in str(err)
    res = err.results
    assert len(res) == 6
    np.testing.assert_allclose(res.row("s.s", 0)[:, 0], np.arange(6))
    assert res["s.s"][5, 0, 2] == np.inf
    assert np.all(np.isfinite(res["s.s"][:5]))


def test_limits_stop_the_run():
    b = DiagramBuilder(T)
    b.add("c", Constant(value=[1.0, -3.0]))
    b.add("i", Integrator(method="forward"))
    b.connect("c.y", "i.u")
    b.limit("i.y", 0.1)
    d = b.build()
    with pytest.raises(DivergenceError) as info:
        Simulator(d).run(steps=100)
    err = info.value
    # |i.y[1]| = 3·k·T first exceeds 0.1 at k = 4 (0.12)
    assert err.signal == "i.y" and err.block == "i"
    assert err.time == pytest.approx(4 * T)
    assert err.value == pytest.approx(-0.12)
    assert "exceeds its limit 0.1" in str(err) and "element 1" in str(err)
    assert len(err.results) == 5 and err.results.status == "diverged"
    # below the limit nothing happens
    b2 = DiagramBuilder(T)
    b2.add("c", Constant(value=[1.0, -3.0]))
    b2.add("i", Integrator(method="forward"))
    b2.connect("c.y", "i.u")
    b2.limit("i.y", 1.0)
    assert Simulator(b2.build()).run(steps=30).status == "complete"


def test_block_raising_in_outputs_gives_simulation_error():
    d = build(T, {"c": Sine(), "boom": Raises(tick=4), "g": Gain(K=2.0)},
              ["c.y -> boom.u", "boom.y -> g.u"])
    sim = Simulator(d)
    with pytest.raises(SimulationError) as info:
        sim.run(steps=10)
    err = info.value
    msg = str(err)
    assert "block 'boom'" in msg and "t = 0.04" in msg and "ZeroDivisionError" in msg
    assert isinstance(err.__cause__, ZeroDivisionError)
    res = err.results
    assert res.status == "failed" and len(res) == 4
    np.testing.assert_allclose(res.row("g.y")[:, 0], 2 * np.sin(2 * np.pi * np.arange(4) * T))


def test_block_raising_in_update_is_named():
    class UpdateFails(Block):
        def setup(self):
            self.add_input("u", 1)
            self.add_output("y", 1, depends_on=())
            self.add_state("x", 1)

        def outputs(self, t, ctx):
            np.copyto(ctx.y, ctx.x)

        def update(self, t, ctx):
            if t > 2.5 * ctx.T:
                raise RuntimeError("update failed")
            ctx.x += ctx.u

    class Fine(UpdateFails):
        def update(self, t, ctx):
            ctx.x += ctx.u

    d = build(T, {"c": Constant(value=1.0), "a": Fine(), "b": UpdateFails(), "z": Fine()},
              ["c.y -> a.u", "c.y -> b.u", "c.y -> z.u"])
    with pytest.raises(SimulationError, match=r"block 'b' failed at t = 0\.03"):
        Simulator(d).run(steps=10)


def test_limit_on_a_whole_block_covers_all_its_outputs():
    from blocks.library import Demux

    b = DiagramBuilder(T)
    b.add("c", Constant(value=[0.0, 1.0, -1.0]))
    b.add("i", Integrator(method="forward"))
    b.add("split", Demux(widths=[1, 2]))
    b.connect("c.y", "i.u")
    b.connect("i.y", "split.u")
    b.limit("split", 0.05)
    d = b.build()
    assert d.limits == {"split.y1": 0.05, "split.y2": 0.05}
    with pytest.raises(DivergenceError) as info:
        Simulator(d).run(steps=20)
    assert info.value.signal == "split.y2" and info.value.time == pytest.approx(6 * T)


def test_rerun_after_divergence_is_clean():
    d = bad_output_diagram(tick=3, row=0)
    sim = Simulator(d, meta={"keep": 1})
    with pytest.raises(DivergenceError):
        sim.run(steps=10)
    assert sim.results().meta["diverged_at"] == pytest.approx(3 * T)
    sim.reset()
    res = sim.run(steps=2)
    assert res.status == "complete" and "diverged_at" not in res.meta and res.meta["keep"] == 1


def test_interrupt_keeps_clock_and_record_in_step():
    class Interrupts(Block):
        def setup(self):
            self.add_output("y", 1, depends_on=())

        def outputs(self, t, ctx):
            if abs(t - 5 * ctx.T) < 1e-12 and not getattr(ctx, "_done", False):
                ctx._done = True
                raise KeyboardInterrupt

    d = build(T, {"s": Sine(), "x": Interrupts()}, [])
    sim = Simulator(d)
    with pytest.raises(KeyboardInterrupt):
        sim.run(steps=10)
    assert sim.k == len(sim.results()) == 5
    sim.run(steps=3)                                  # tick 5 again, then 6 and 7
    res = sim.results()
    np.testing.assert_allclose(res.t, np.arange(8) * T)
    np.testing.assert_allclose(res.row("s.y")[:, 0], np.sin(2 * np.pi * np.arange(8) * T), atol=1e-15)


def test_simulation_error_in_update_keeps_clock_and_record_in_step():
    class Once(Block):
        def setup(self):
            self.add_output("y", 1, depends_on=())
            self.add_state("x", 1)

        def outputs(self, t, ctx):
            np.copyto(ctx.y, ctx.x)

        def update(self, t, ctx):
            ctx.x += 1.0
            if ctx.x[0, 0] == 3.0 and not getattr(ctx, "_failed", False):
                ctx._failed = True
                raise RuntimeError("once")

    sim = Simulator(build(T, {"o": Once()}, []))
    with pytest.raises(SimulationError) as info:
        sim.run(steps=10)
    assert info.value.block == "o" and info.value.time == pytest.approx(2 * T)
    # the tick whose update failed was recorded (its outputs were complete)
    assert len(info.value.results) == 3 and sim.k == 3
    res = sim.run(steps=2)
    np.testing.assert_allclose(res.t, np.arange(5) * T)
    np.testing.assert_array_equal(res.row("o.y")[:, 0], [0, 1, 2, 3, 4])


class FromIC(Block):
    """x[0] taken from the input ``x0`` (an initial-condition port); y = x; x[k+1] = x[k] + 1."""

    def setup(self):
        self.add_input("x0", 2)
        self.add_output("y", 2, depends_on=())
        self.add_state("x", 2)

    def initialize(self, ctx):
        np.copyto(ctx.x, ctx.x0)

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.x)

    def update(self, t, ctx):
        ctx.x += 1.0


def test_initial_condition_inputs():
    d = build(T, {"c": Constant(value=[3.0, -1.0]), "g": Gain(K=2.0), "p": FromIC()},
              ["c.y -> g.u", "g.y -> p.x0"])
    res = Simulator(d, batch=2).run(steps=3)
    np.testing.assert_array_equal(res["p.y"][:, 1], [[6.0, -2.0], [7.0, -1.0], [8.0, 0.0]])


def test_failure_while_preparing_initial_conditions_names_the_block():
    d = build(T, {"c": Sine(amplitude=[1.0, 2.0]), "boom": Raises(tick=0), "p": FromIC()},
              ["c.y -> boom.u", "boom.y -> p.x0"])
    with pytest.raises(DiagramError, match="cannot compute the outputs at t = 0 of Raises") as info:
        Simulator(d)
    assert info.value.block == "boom"


# ---------------------------------------------------------------------- initialisation at t = 0
def test_chained_initial_conditions_see_initialised_values():
    """Each of three initial-condition blocks starts from the one before; declared in reverse
    so that declaration order alone would read stale zeros."""
    d = build(T, {"p3": FromIC(), "p2": FromIC(), "p1": FromIC(), "five": Constant(value=[5.0, -5.0])},
              ["five.y -> p1.x0", "p1.y -> p2.x0", "p2.y -> p3.x0"])
    res = Simulator(d).run(steps=2)
    for name in ("p1.y", "p2.y", "p3.y"):
        np.testing.assert_array_equal(res[name][:, 0], [[5.0, -5.0], [6.0, -4.0]])
    from blocks.core.initialization import initialization_order
    assert [b for b, _ in initialization_order(d)] == ["p1", "p2", "p3"]


def test_initial_conditions_that_read_each_other_are_an_error():
    d = build(T, {"a": FromIC(), "b": FromIC()}, ["a.y -> b.x0", "b.y -> a.x0"])
    with pytest.raises(DiagramError, match="initial conditions form a loop"):
        Simulator(d)


def test_initialisation_draws_no_random_numbers():
    """A noise source's sequence is the same with or without a block initialised from it."""
    alone = Simulator(build(T, {"n": Noise(width=2)}, []), batch=2, seed=7).run(steps=5)["n.y"]
    d = build(T, {"n": Noise(width=2), "p": FromIC(), "q": FromIC(), "c": Constant(value=[1.0, 2.0])},
              ["n.y -> p.x0", "c.y -> q.x0"])
    sim = Simulator(d, batch=2, seed=7)
    res = sim.run(steps=5)
    np.testing.assert_array_equal(res["n.y"], alone)
    # p started from the noise value at t = 0, the same draw the run recorded
    np.testing.assert_array_equal(res["p.y"][0], alone[0])
    sim.reset()
    np.testing.assert_array_equal(sim.run(steps=5)["n.y"], alone)


def test_divergence_in_the_last_update_is_not_reported_complete():
    b = DiagramBuilder(T)
    b.add("s", BadState(tick=4))
    d = b.build()
    # the update of the final tick (k = 4) makes x[5] infinite; no tick 5 runs to see it
    with pytest.raises(DivergenceError) as info:
        Simulator(d).run(steps=5)
    assert info.value.signal == "s.s" and info.value.time == pytest.approx(5 * T)
    assert len(info.value.results) == 5
    # one tick earlier everything is finite and the run completes
    assert Simulator(d).run(steps=4).status == "complete"


def test_row_generators_are_made_on_first_use_and_restore_undoes_draws():
    """ctx.rngs draws what np.random.default_rng([row seed, key]) draws; restore() undoes
    draws of generators made before the snapshot and drops those made after it."""
    from blocks.core.block import RowGenerators
    rngs = RowGenerators([3, 4, 5], key=99)
    assert len(rngs) == 3 and rngs.snapshot() == {}
    expected = [np.random.default_rng([s, 99]).standard_normal(4) for s in (3, 4, 5)]
    first = rngs[0].standard_normal(2)
    snapshot = rngs.snapshot()
    assert list(snapshot) == [0]
    rngs[0].standard_normal(5)
    kept = rngs[-1]  # made after the snapshot, and kept by its block
    kept.standard_normal(3)
    rngs.restore(snapshot)
    np.testing.assert_array_equal(np.concatenate([first, rngs[0].standard_normal(2)]), expected[0])
    np.testing.assert_array_equal(kept.standard_normal(4), expected[2])  # fresh again, in place
    assert rngs[2] is kept
    np.testing.assert_array_equal(rngs[1].standard_normal(4), expected[1])
    with pytest.raises(IndexError):
        rngs[3]


class KeptNoise(Noise):
    """Noise from generators the block keeps after its first call (a block may)."""

    def reset(self, ctx):
        ctx._kept = None

    def outputs(self, t, ctx):
        if ctx._kept is None:
            ctx._kept = list(ctx.rngs)
        for row, rng in enumerate(ctx._kept):
            ctx.y[row] = rng.standard_normal(self.width)


def test_initialisation_draws_nothing_from_generators_a_block_keeps():
    alone = Simulator(build(T, {"n": KeptNoise(width=2)}, []), batch=2, seed=[1, 2]).run(steps=4)["n.y"]
    d = build(T, {"n": KeptNoise(width=2), "p": FromIC()}, ["n.y -> p.x0"])
    res = Simulator(d, batch=2, seed=[1, 2]).run(steps=4)
    np.testing.assert_array_equal(res["n.y"], alone)
    np.testing.assert_array_equal(res["p.y"][0], alone[0])
