"""Step events (Block.step_completed, after each accepted solver step; an FMU's
completedIntegratorStep): the rows a block names get on_event at the step's end, and a time
event due later in the interval still runs at its own time. And an event that ends rows
(RunTerminated from on_event, an FMU's terminateSimulation): they end at the tick, the others
integrate on."""
import numpy as np
import pytest

from blocks.core import Block, DiagramBuilder, Param, Simulator


class ResetAbove(Block):
    """x' = 1; after a step that leaves x above ``limit`` it asks for a step event, whose
    on_event resets x to 0; a time event at ``t_mark`` does nothing but is recorded."""

    limit = Param(0.26)
    t_mark = Param(0.29)

    def setup(self):
        self.add_output("y", 1, depends_on=())
        self.add_continuous_state("x", 1)
        self.events = []  # (t, kind, rows)

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.x)

    def derivatives(self, t, ctx, dx):
        dx.x[...] = 1.0

    def step_completed(self, t, ctx):
        return np.flatnonzero(ctx.x[:, 0] > self.limit)

    def next_time_event(self, t, ctx):
        return self.t_mark if t < self.t_mark else None

    def on_event(self, t, ctx, rows):
        kind = "step" if (ctx.x[rows, 0] > self.limit).all() else "time"
        self.events.append((round(t, 12), kind, list(rows)))
        ctx.x[rows[ctx.x[rows, 0] > self.limit]] = 0.0


def run(solver, duration=0.5, batch=1):
    b = DiagramBuilder(0.1, solver=solver)
    block = ResetAbove()
    b.add("r", block)
    res = Simulator(b.build(), batch=batch).run(duration)
    return block, res


def test_a_step_event_runs_at_the_end_of_the_step_that_asked_and_a_time_event_at_its_time():
    """rk4 with 4 substeps: over [0.2, 0.29] s (up to the time event) the steps are 0.0225 s,
    and x = 0.2675 > 0.26 at the end of the third: the step event runs there; the time event
    at 0.29 s, in the same sample interval, still runs at 0.29 s, not where the step event
    stopped the integration."""
    block, res = run({"method": "rk4", "substeps": 4})
    assert block.events[:2] == [(0.2675, "step", [0]), (0.29, "time", [0])]
    # after the reset x restarts from 0 at 0.2675 s: 0.0325 at the tick 0.3 s
    np.testing.assert_allclose(res["r.y"][3, 0, 0], 0.3 - 0.2675, atol=1e-12)


def test_adaptive_steps_ask_too_and_rows_are_separate():
    block, res = run("RK45", duration=1.0, batch=2)
    step_events = [e for e in block.events if e[1] == "step"]
    assert step_events and all(rows == [0, 1] for _, _, rows in step_events)
    assert res["r.y"].max() <= 0.26 + 0.1 + 1e-12  # never more than one sample interval above


class EndsRowZero(Block):
    """x' = 1 in every row; the time event at 0.75 s ends row 0 (RunTerminated from on_event),
    which the block keeps still from then on."""

    def setup(self):
        self.add_output("y", 1, depends_on=())
        self.add_continuous_state("x", 1)

    def reset(self, ctx):
        self.still = np.zeros(ctx.batch, dtype=bool)

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.x)

    def derivatives(self, t, ctx, dx):
        dx.x[...] = np.where(self.still, 0.0, 1.0)[:, None]

    def next_time_event(self, t, ctx):
        return 0.75 if t < 0.75 else None

    def on_event(self, t, ctx, rows):
        from blocks.core import RunTerminated

        self.still[0] = True
        raise RunTerminated("row 0 is done", block="e", time=t, rows=[0])


@pytest.mark.parametrize("solver", ["RK45", {"method": "rk4", "substeps": 2}])
def test_an_event_that_ends_a_row_ends_it_at_the_tick_and_the_others_integrate_on(solver):
    b = DiagramBuilder(0.1, solver=solver)
    b.add("e", EndsRowZero())
    res = Simulator(b.build(), batch=2).run(1.5)
    assert [(e["row"], e["time"]) for e in res.terminations] == [(0, 0.75)]
    y = res["e.y"][:, :, 0]
    np.testing.assert_allclose(y[:, 1], res.t, atol=1e-9)  # row 1 never stopped: x = t
    np.testing.assert_allclose(y[8:, 0], 0.7, atol=1e-9)  # row 0 frozen at tick 0.7 s


class StepResetOnly(ResetAbove):
    """ResetAbove without its time event: only step events (an adaptive solver that could run
    on across ticks must still stop at each of its steps for them)."""

    next_time_event = Block.next_time_event  # none


def test_step_events_alone_keep_the_adaptive_solver_stopping_at_its_steps():
    b = DiagramBuilder(0.1, solver="RK45")
    block = StepResetOnly()
    b.add("r", block)
    res = Simulator(b.build()).run(1.0)
    assert [kind for _, kind, _ in block.events] and {kind for _, kind, _ in block.events} == {"step"}
    assert res["r.y"].max() <= 0.26 + 0.1 + 1e-12
