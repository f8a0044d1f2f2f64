"""A subclass that writes its own ``outputs`` or ``derivatives`` runs its own code: never the
numpy fast path (``kernels``, ``derivative_kernels``) nor the compiled C its library base
class registered for the base's methods. Expected values are worked out by hand."""
from __future__ import annotations

import numpy as np
import pytest

from blocks.core import DiagramBuilder, DiagramError, Simulator
from blocks.library import Constant, Gain, Integrator, LTISystem, Sine


class SquareWave(Sine):
    """sign(sin): the sine's parameters, outputs of its own."""

    def outputs(self, t, ctx):
        super().outputs(t, ctx)
        np.sign(ctx.y, out=ctx.y)


class Drifting(LTISystem):
    """ẋ = A x + B u + 1."""

    def derivatives(self, t, ctx, dx):
        super().derivatives(t, ctx, dx)
        dx.x += 1.0


class Doubling(Integrator):
    """ẋ = 2 u."""

    def derivatives(self, t, ctx, dx):
        np.multiply(ctx.u, 2.0, out=dx.x)


class Negated(Gain):
    """y = -K u."""

    def outputs(self, t, ctx):
        np.multiply(ctx.u, -self.K, out=ctx.y)


def _integrating(source, integrator):
    b = DiagramBuilder(0.1, solver={"method": "rk4"})
    b.add("s", source)
    b.add("i", integrator)
    b.connect("s.y", "i.u")
    b.record("s.y", "i.y")
    return b.build()


@pytest.mark.parametrize("engine", ("numpy", "auto"))
def test_a_sources_own_outputs_are_what_is_integrated(engine):
    d = _integrating(SquareWave(frequency=0.3), Integrator(method="continuous"))
    r = Simulator(d, engine=engine).run(1.0)
    np.testing.assert_array_equal(r["s.y"][1:, 0, 0], 1.0)  # sin > 0 on (0, 1 s]
    # ∫ sign(sin(2π·0.3 t)) dt from 0 to 0.9 s: 0.9 less the half-tick at 0 rk4 sees as 0
    assert r["i.y"][-1, 0, 0] == pytest.approx(0.9 - 0.05 / 3, abs=1e-12)


@pytest.mark.parametrize("cls, params, expected", (
    (Drifting, dict(A=[[0.0]], B=[[1.0]], C=[[1.0]], method="continuous"), 2 * 0.9),
    (Doubling, dict(method="continuous"), 2 * 0.9),
), ids=("LTISystem", "Integrator"))
@pytest.mark.parametrize("engine", ("numpy", "auto"))
def test_a_blocks_own_derivatives_are_integrated(cls, params, expected, engine):
    d = _integrating(Constant(value=1.0), cls(**params))
    r = Simulator(d, engine=engine).run(1.0)
    assert r["i.y"][-1, 0, 0] == pytest.approx(expected, abs=1e-12)


def test_the_compiled_engine_refuses_a_subclass_with_its_own_derivatives_by_name():
    d = _integrating(Constant(value=1.0), Doubling(method="continuous"))
    with pytest.raises(DiagramError, match="blocks i have no C derivatives"):
        Simulator(d, engine="compiled")


@pytest.mark.parametrize("engine", ("numpy", "auto"))
def test_a_discrete_blocks_own_outputs_are_not_its_bases_kernels(engine):
    b = DiagramBuilder(0.1)
    b.add("c", Constant(value=2.0))
    b.add("g", Negated(K=3.0))
    b.connect("c.y", "g.u")
    b.record("g.y")
    r = Simulator(b.build(), engine=engine).run(0.3)
    np.testing.assert_array_equal(r["g.y"][:, 0, 0], -6.0)
