"""The block contract for continuous states (blocks.core.continuous), checked against analytic
solutions: live and held signals, zero-crossing and time events, batch rows against lone runs,
divergence of a continuous state, and the engines' refusal."""
import numpy as np
import pytest

from blocks.core import Block, DiagramBuilder, DiagramError, DivergenceError, Param, Simulator
from blocks.core.solver import Solver, check_solver
from blocks.library import Integrator, Sine, UnitDelay


class Oscillator(Block):
    """x'' = −ω² x as the states (position, velocity); y = position."""

    omega = Param(2.0)
    x0 = Param(1.0)

    def setup(self):
        self.add_output("y", 1, depends_on=())
        self.add_continuous_state("p", 1, initial=self.x0)
        self.add_continuous_state("v", 1, initial=0.0)

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.p)

    def derivatives(self, t, ctx, dx):
        np.copyto(dx.p, ctx.v)
        np.multiply(ctx.p, -self.omega ** 2, out=dx.v)


class BouncingBall(Block):
    """A ball falling from h0 under g and bouncing with restitution e (event: h = 0)."""

    h0 = Param(1.0, per_row=True)
    e = Param(0.8)
    g = 9.81

    def setup(self):
        self.add_output("h", 1, depends_on=())
        self.add_continuous_state("x", 2, doc="height, velocity")
        self.add_event_indicators(1)

    def reset(self, ctx):
        ctx.x[:, 0] = np.asarray(self.h0 if not hasattr(self.h0, "values") else self.h0.values,
                                 dtype=float).reshape(-1)
        ctx.x[:, 1] = 0.0

    def outputs(self, t, ctx):
        ctx.h[:, 0] = ctx.x[:, 0]

    def derivatives(self, t, ctx, dx):
        dx.x[:, 0] = ctx.x[:, 1]
        dx.x[:, 1] = -self.g

    def event_indicators(self, t, ctx, out):
        out[:, 0] = ctx.x[:, 0]

    def on_event(self, t, ctx, rows):
        ctx.x[rows, 0] = 0.0
        ctx.x[rows, 1] *= -self.e


def ball_height(t, h0, e, g=9.81):
    """The analytic height of the bouncing ball at times t."""
    out = np.empty_like(t)
    for i, ti in enumerate(t):
        t_land, v = np.sqrt(2 * h0 / g), None
        start, h, vel = 0.0, h0, 0.0
        while True:
            # time to reach h = 0 from (h, vel)
            land = start + (vel + np.sqrt(vel ** 2 + 2 * g * h)) / g
            if ti < land:
                dt = ti - start
                out[i] = h + vel * dt - 0.5 * g * dt ** 2
                break
            v_land = vel - g * (land - start)
            start, h, vel = land, 0.0, -e * v_land
    return out


class Resetting(Block):
    """x' = 1, reset to 0 by a time event every ``period`` s."""

    period = Param(0.25)

    def setup(self):
        self.add_output("y", 1, depends_on=())
        self.add_continuous_state("x", 1)

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.x)

    def derivatives(self, t, ctx, dx):
        dx.x[...] = 1.0

    def next_time_event(self, t, ctx):
        return (np.floor(t / self.period + 1e-9) + 1) * self.period

    def on_event(self, t, ctx, rows):
        ctx.x[rows] = 0.0


class Blowup(Block):
    """x' = x², x(0) = x0: reaches infinity at t = 1/x0."""

    x0 = Param(1.0, per_row=True)

    def setup(self):
        self.add_output("y", 1, depends_on=())
        self.add_continuous_state("x", 1)

    def reset(self, ctx):
        ctx.x[:, 0] = self.x0.values if hasattr(self.x0, "values") else self.x0

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.x)

    def derivatives(self, t, ctx, dx):
        np.multiply(ctx.x, ctx.x, out=dx.x)


def single(block, T=0.1, solver=None, record=("b.y",)):
    b = DiagramBuilder(T, solver=solver)
    b.add("b", block)
    b.record(*record)
    return b.build()


@pytest.mark.parametrize("solver, tol", [({"method": "rk4", "substeps": 20}, 1e-7),
                                         ("RK45", 1e-7), ("DOP853", 1e-9),
                                         ({"method": "Radau", "rtol": 1e-10}, 1e-7)])
def test_oscillator_follows_the_cosine(solver, tol):
    res = Simulator(single(Oscillator()), solver=solver).run(3.0)
    np.testing.assert_allclose(res["b.y"][:, 0, 0], np.cos(2.0 * res.t), atol=tol)


def test_rk4_is_fourth_order():
    errors = []
    for substeps in (2, 4, 8):
        res = Simulator(single(Oscillator()), solver={"method": "rk4", "substeps": substeps}).run(2.0)
        errors.append(abs(res["b.y"][-1, 0, 0] - np.cos(2.0 * res.t[-1])))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 3.8) & (orders < 4.2)), orders


def test_adaptive_error_follows_the_tolerance():
    errors = []
    for rtol in (1e-5, 1e-7, 1e-9):
        res = Simulator(single(Oscillator()), solver={"method": "RK45", "rtol": rtol,
                                                      "atol": rtol * 1e-2}).run(3.0)
        errors.append(abs(res["b.y"][:, 0, 0] - np.cos(2.0 * res.t)).max())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-7 and errors[0] < 1e-3


def test_a_time_source_is_live_a_discrete_block_is_held():
    b = DiagramBuilder(0.1)
    b.add("s", Sine(frequency=0.5))
    b.add("live", Integrator(method="continuous"))
    b.add("delay", UnitDelay())
    b.add("held", Integrator(method="continuous"))
    b.connect("s.y", "live.u")
    b.connect("s.y", "delay.u")
    b.connect("delay.y", "held.u")
    b.record("live.y", "held.y", "delay.y")
    res = Simulator(b.build()).run(4.0)
    w = 2 * np.pi * 0.5
    np.testing.assert_allclose(res["live.y"][:, 0, 0], (1 - np.cos(w * res.t)) / w, atol=1e-8)
    # the delay's output is held over each interval: the integral is a sum of rectangles
    rectangles = np.concatenate([[0.0], np.cumsum(0.1 * res["delay.y"][:-1, 0, 0])])
    np.testing.assert_allclose(res["held.y"][:, 0, 0], rectangles, atol=1e-10)


@pytest.mark.parametrize("solver", [{"method": "rk4", "substeps": 50}, "RK45"])
def test_bouncing_ball_bounces_where_the_analytic_one_does(solver):
    res = Simulator(single(BouncingBall(h0=1.0), T=0.05, solver=solver,
                           record=("b.h",))).run(2.0)
    exact = ball_height(res.t, 1.0, 0.8)
    np.testing.assert_allclose(res["b.h"][:, 0, 0], exact, atol=1e-6)
    assert (res["b.h"] > -1e-9).all()


def test_time_events_stop_the_integration_where_asked():
    res = Simulator(single(Resetting(period=0.25), T=0.1), solver="RK45").run(1.0)
    np.testing.assert_allclose(res["b.y"][:, 0, 0], np.mod(res.t + 1e-12, 0.25), atol=1e-9)


@pytest.mark.parametrize("solver, tol", [("rk4", 1e-14), ("RK45", 1e-7)])
def test_batch_rows_agree_with_their_lone_runs(solver, tol):
    heights = [1.0, 0.7, 2.0]
    batched = Simulator(single(BouncingBall(h0={"per_row": heights}), T=0.05,
                               solver={"method": solver} if solver != "rk4" else
                               {"method": "rk4", "substeps": 4}, record=("b.h",)),
                        batch=3).run(1.5)
    for row, h0 in enumerate(heights):
        alone = Simulator(single(BouncingBall(h0=h0), T=0.05,
                                 solver=batched.meta["solver"], record=("b.h",))).run(1.5)
        # an event of another row shortens the steps of all: rows agree to the solver's accuracy
        np.testing.assert_allclose(batched["b.h"][:, row, 0], alone["b.h"][:, 0, 0],
                                   atol=1e-6 if solver == "rk4" else tol)


@pytest.mark.parametrize("solver", ["rk4", "RK45"])
def test_a_diverging_row_is_frozen_and_named(solver):
    sim = Simulator(single(Blowup(x0={"per_row": [2.0, 0.1]}), T=0.1, solver=solver), batch=2)
    res = sim.run(2.0)
    (d,) = res.meta["diverged_rows"]
    assert d["row"] == 0 and d["signal"] == "b.x" and d["block"] == "b"
    assert 0.5 <= d["time"] <= 1.0  # rk4 steps past the pole until the values overflow
    np.testing.assert_allclose(res["b.y"][:, 1, 0], 0.1 / (1 - 0.1 * res.t), rtol=1e-6)
    lone = Simulator(single(Blowup(x0=2.0), T=0.1, solver=solver))
    with pytest.raises(DivergenceError, match="state 'b.x' of block 'b'"):
        lone.run(2.0)


def test_a_continuous_state_may_carry_a_limit():
    b = DiagramBuilder(0.1)
    b.add("b", Blowup(x0=0.5))
    b.limit("b.x", 3.0)
    with pytest.raises(DivergenceError, match=r"\|b.x\| = .* exceeds its limit 3"):
        Simulator(b.build()).run(2.0)


def test_compiled_engine_by_name_is_refused_auto_runs():
    d = single(Oscillator())
    with pytest.raises(DiagramError, match="cannot run this hybrid diagram: its solver is RK45"):
        Simulator(d, engine="compiled")
    with pytest.raises(DiagramError, match="blocks b have no C derivatives"):
        Simulator(d, engine="compiled", solver="rk4")
    res = Simulator(d, engine="auto", solver="DOP853").run(1.0)
    assert res.meta["tick_loop"] == "python"
    np.testing.assert_allclose(res["b.y"][:, 0, 0], np.cos(2.0 * res.t), atol=1e-9)


def test_solver_settings_are_checked():
    assert check_solver(None) == Solver("RK45", 1e-8, 1e-10, None, 1)
    with pytest.raises(DiagramError, match="'solver.method' must be one of"):
        check_solver("euler")
    with pytest.raises(DiagramError, match="unknown solver setting 'tol'"):
        check_solver({"tol": 1e-3})
    with pytest.raises(DiagramError, match="'solver.rtol' must be a positive number"):
        check_solver({"method": "RK45", "rtol": -1})
    with pytest.raises(DiagramError, match="'solver.substeps' must be a positive integer"):
        check_solver({"method": "rk4", "substeps": 0})


def test_contract_errors_name_the_block():
    class NoDerivatives(Block):
        def setup(self):
            self.add_output("y", 1, depends_on=())
            self.add_continuous_state("x", 1)

        def outputs(self, t, ctx):
            np.copyto(ctx.y, ctx.x)

    with pytest.raises(DiagramError, match="block 'b'.*no derivatives"):
        Simulator(single(NoDerivatives()))
    b = DiagramBuilder(0.1)
    b.add("b", Oscillator(every=2))
    with pytest.raises(DiagramError, match="cannot run 'every' 2"):
        Simulator(b.build())


def test_a_failing_derivative_names_block_and_time():
    class Failing(Oscillator):
        def derivatives(self, t, ctx, dx):
            if t > 0.22:  # rk4 at T = 0.1 evaluates t = 0.2, 0.25, 0.25, 0.3
                raise ValueError("boom")
            super().derivatives(t, ctx, dx)

    from blocks.core import SimulationError
    with pytest.raises(SimulationError, match=r"block 'b' failed at t = 0\.25 s while integrating.*boom"):
        Simulator(single(Failing()), solver="rk4").run(1.0)


def test_an_adaptive_solver_runs_on_across_ticks_until_someone_writes_the_states():
    """Where nothing held feeds the continuous part, one solve spans the ticks (values at the
    ticks from its interpolant); a state written between steps (an analysis, a user) restarts
    it from the new value."""
    sim = Simulator(single(Oscillator()), solver={"method": "RK45", "rtol": 1e-10, "atol": 1e-12})
    assert sim._continuous.carries
    res = sim.run(2.0)
    np.testing.assert_allclose(res["b.y"][:, 0, 0], np.cos(2.0 * res.t), atol=1e-8)
    sim.view("b.p")[...] = 0.5
    sim.view("b.v")[...] = 0.0
    sim.step(10)
    assert sim.signal("b.p")[0, 0] == pytest.approx(0.5 * np.cos(2.0 * 1.0), abs=1e-8)
    sim.reset()
    again = sim.run(2.0)
    np.testing.assert_array_equal(again["b.y"], res["b.y"])
    held = DiagramBuilder(0.1)
    held.add("d", UnitDelay())
    held.add("i", Integrator(method="continuous"))
    held.add("s", Sine())
    held.connect("s.y", "d.u")
    held.connect("d.y", "i.u")
    assert not Simulator(held.build())._continuous.carries  # a held input changes at ticks


def test_chattering_events_are_refused_after_1000_in_an_interval():
    class Chattering(Resetting):
        """q' = 1 from q = −0.05; each crossing of q = 0 puts q back to −1e-6: it crosses again
        1e-6 s later, without end."""

        def setup(self):
            super().setup()
            self.add_event_indicators(1)

        def reset(self, ctx):
            ctx.x[...] = -0.05

        def next_time_event(self, t, ctx):
            return None

        def event_indicators(self, t, ctx, out):
            np.copyto(out, ctx.x)

        def on_event(self, t, ctx, rows):
            ctx.x[rows] = -1e-6

    from blocks.core import SimulationError
    from blocks.core.continuous import _EVENT_TOLERANCE
    assert _EVENT_TOLERANCE == 1e-13  # the README's bisection tolerance
    with pytest.raises(SimulationError, match="more than 1000 events between t = 0 s and 0.1 s"):
        Simulator(single(Chattering()), solver="rk4").run(0.2)
