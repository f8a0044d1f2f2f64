"""A block's context fields are the diagram's signals: writing them wrongly is an error that says
the right form, never a run that silently records zeros or corrupts another block's signal."""
from __future__ import annotations

import functools

import numpy as np
import pytest

from blocks import simulate
from blocks.core import Block, DiagramBuilder, DiagramError, SimulationError, Simulator
from blocks.library import Constant, Gain, Integrator, Sum

T = 0.1


class SquareRebinding(Block):
    """What a new user writes first: y = u² by rebinding the output."""

    def setup(self):
        self.add_input("u", 1)
        self.add_output("y", 1)

    def outputs(self, t, ctx):
        ctx.y = ctx.u ** 2


class AccumulatorRebinding(Block):
    """x[k+1] = x[k] + u by rebinding the state."""

    def setup(self):
        self.add_input("u", 1)
        self.add_output("y", 1, depends_on=())
        self.add_state("x", 1)

    def outputs(self, t, ctx):
        ctx.y[...] = ctx.x

    def update(self, t, ctx):
        ctx.x = ctx.x + ctx.u


class Accumulator(Block):
    """The same, written as the contract says: in place (augmented and [...] forms)."""

    def setup(self):
        self.add_input("u", 1)
        self.add_output("y", 1, depends_on=())
        self.add_state("x", 1)

    def init(self, ctx):
        ctx._scratch = np.zeros_like(ctx.x)   # private scratch: free to set

    def outputs(self, t, ctx):
        ctx.y[...] = ctx.x

    def update(self, t, ctx):
        np.add(ctx.x, ctx.u, out=ctx._scratch)
        ctx.x[...] = ctx._scratch
        ctx.x *= 1.0


class InputRebinding(Block):
    def setup(self):
        self.add_input("u", 1)
        self.add_output("y", 1)

    def outputs(self, t, ctx):
        ctx.u = ctx.u * 2
        ctx.y[...] = ctx.u


class InputOverwriting(Block):
    """Clips its input in place: that would change the driver's signal for everyone."""

    def setup(self):
        self.add_input("u", 1)
        self.add_output("y", 1)

    def outputs(self, t, ctx):
        np.clip(ctx.u, -1.0, 1.0, out=ctx.u)
        ctx.y[...] = ctx.u


class ReturningOutputs(Block):
    """Returns y instead of writing it."""

    def setup(self):
        self.add_input("u", 1)
        self.add_output("y", 1)

    def outputs(self, t, ctx):
        return ctx.u ** 2


class ReturningPartialCompute(Block):
    """Its output's compute= is a functools.partial (no __name__), and returns y."""

    def setup(self):
        self.add_input("u", 1)
        self.add_output("y", 1, compute=functools.partial(self._power, 2))

    @staticmethod
    def _power(n, t, ctx):
        return ctx.u ** n


def loop(block) -> DiagramBuilder:
    b = DiagramBuilder(T, name="user", duration=0.5)
    b.add("c", Constant(value=[3.0]))
    b.add("blk", block)
    b.connect("c.y", "blk.u")
    return b


@pytest.mark.parametrize("block, field, kind", [
    (SquareRebinding(), "y", "output"),
    (AccumulatorRebinding(), "x", "state"),
])
def test_rebinding_an_output_or_state_is_refused_with_the_right_form(block, field, kind):
    with pytest.raises(SimulationError) as info:
        simulate(loop(block).build())
    message = str(info.value)
    assert "block 'blk'" in message and f"{kind} '{field}'" in message, message
    assert f"ctx.{field}[...] = ..." in message, message
    assert info.value.block == "blk" and info.value.time == 0.0


def test_rebinding_is_refused_at_the_assignment_itself():
    sim = Simulator(loop(SquareRebinding()).build())
    ctx = sim.contexts["blk"]
    before = ctx.y
    with pytest.raises(AttributeError, match=r"block 'blk'.*output 'y'.*ctx\.y\[\.\.\.\] = \.\.\."):
        ctx.y = np.ones((1, 1))
    assert ctx.y is before
    with pytest.raises(AttributeError, match="output 'y'"):
        del ctx.y


def test_in_place_writes_and_private_scratch_work():
    res = simulate(loop(Accumulator()).build())
    np.testing.assert_array_equal(res.row("blk.y")[:, 0], 3.0 * np.arange(5))


def test_rebinding_an_input_is_refused():
    with pytest.raises(SimulationError, match=r"block 'blk'.*input 'u'"):
        simulate(loop(InputRebinding()).build())


def test_writing_into_an_input_is_refused():
    b = loop(InputOverwriting())
    b.add("g", Gain(K=1.0))
    b.connect("c.y", "g.u")
    with pytest.raises(SimulationError, match=r"block 'blk'.*read-only.*its inputs u are read-only"):
        simulate(b.build())


def test_returning_the_output_instead_of_writing_it_is_refused():
    with pytest.raises(SimulationError, match=r"block 'blk'.*returned.*ctx\.y\[\.\.\.\] = \.\.\."):
        simulate(loop(ReturningOutputs()).build())


def test_a_partial_compute_that_returns_a_value_is_refused_with_its_name():
    with pytest.raises(SimulationError, match=r"block 'blk'.*_power\(\) returned a value.*"
                                              r"ctx\.y\[\.\.\.\] = \.\.\."):
        simulate(loop(ReturningPartialCompute()).build())


def test_library_blocks_still_run_with_in_place_updates():
    # Integrator's outputs and update are in-place augmented assignments on its views
    b = DiagramBuilder(T, duration=0.5)
    b.add("c", Constant(value=[1.0, 2.0]))
    b.add("s", Sum(signs="++"))
    b.add("i", Integrator(method="trapezoidal"))
    b.connect("c.y", "s.u1")
    b.connect("c.y", "s.u2")
    b.connect("s.y", "i.u")
    y = simulate(b.build()).row("i.y")
    np.testing.assert_allclose(y, np.outer(np.arange(5) * T, [2.0, 4.0]), rtol=0, atol=1e-15)


def test_rebinding_in_init_is_refused_with_the_block_named():
    class RebindsInInit(Block):
        def setup(self):
            self.add_output("y", 1, depends_on=())

        def init(self, ctx):
            ctx.y = np.zeros((ctx.batch, 1))

    b = DiagramBuilder(T)
    b.add("r", RebindsInInit())
    with pytest.raises(DiagramError, match=r"block 'r'.*output 'y'"):
        Simulator(b.build())


def test_outputs_that_nothing_ever_writes_are_refused():
    class Misspelt(Block):
        """``output`` for ``outputs``: the run would record zeros for ever."""

        def setup(self):
            self.add_input("u", 1)
            self.add_output("y", 1)

        def output(self, t, ctx):
            ctx.y[...] = ctx.u

    with pytest.raises(DiagramError, match=r"block 'blk'.*outputs y.*nothing writes them.*"
                                           r"no outputs\(\) method"):
        Simulator(loop(Misspelt()).build())


def test_values_written_in_init_which_reset_would_zero_are_refused():
    class WritesInInit(Block):
        def setup(self):
            self.add_output("y", 1, depends_on=())
            self.add_state("x", 1)

        def init(self, ctx):
            ctx.x[...] = 5.0   # lost: reset sets every signal to zero, then x[0]

        def outputs(self, t, ctx):
            ctx.y[...] = ctx.x

    b = DiagramBuilder(T)
    b.add("w", WritesInInit())
    with pytest.raises(DiagramError, match=r"block 'w'.*init\(\) wrote into state 'x'.*reset\(\)"):
        Simulator(b.build())


@pytest.mark.parametrize("name", ["batch", "inputs_known_at_start"])
def test_a_port_named_as_a_context_attribute_is_refused(name):
    class Named(Block):
        def setup(self):
            self.add_input(name, 1)
            self.add_output("y", 1)

        def outputs(self, t, ctx):
            ctx.y[...] = 0.0

    with pytest.raises(DiagramError, match=f"'{name}' is reserved"):
        loop(Named()).build()
