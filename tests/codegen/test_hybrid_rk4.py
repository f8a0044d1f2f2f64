"""Hybrid diagrams with fixed-step rk4 on the compiled engine: the native tick loop integrates
(blocks.codegen.hybrid), and gives the Python engine's rk4.

Tolerance: 1e-12 absolute on signals of order 1. The C does the Python rk4's operations in its
order (stage times, step sizes, stage sums; built with -ffp-contract=off), so a diagram of
scalar systems is bit for bit (sampled_data.yaml is checked so); what may differ is where numpy
sums in an order of its own (matmul of a multi-state LTISystem, BLAS or numpy's loops) or takes
another sin than libm's: a few ulps per evaluation, far below 1e-12 over these short runs.
"""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from blocks.codegen.build import compiler
from blocks.core import DiagramBuilder, DiagramError, Simulator
from blocks.io import load_diagram
from blocks.library import Gain, Integrator, LTISystem, Sine, Sum

pytestmark = pytest.mark.skipif(shutil.which(compiler()[0]) is None, reason="no C compiler")

ROOT = Path(__file__).resolve().parents[2]
SAMPLED = ROOT / "diagrams" / "sampled_data.yaml"
TOL = 1e-12


def _runs(diagram, duration=None):
    python = Simulator(diagram, engine="numpy").run(duration)
    compiled = Simulator(diagram, engine="compiled").run(duration)
    assert python.meta["tick_loop"] == "python" and compiled.meta["tick_loop"] == "native"
    return python, compiled


@pytest.mark.parametrize("substeps", [1, 3])
def test_sampled_data_loop_compiled_rk4_equals_python_rk4(substeps):
    d = load_diagram(SAMPLED, ["solver.method=rk4", f"solver.substeps={substeps}",
                               "duration=1.0"])
    python, compiled = _runs(d)
    for sig in ("ref.y", "controller.y", "plant.y"):  # scalar systems: bit for bit
        np.testing.assert_array_equal(compiled[sig], python[sig])
    assert np.abs(python["plant.y"]).max() > 0.1  # the loop moved


def chain(batch: int, kp, x0, substeps: int = 3):
    """A continuous lead controller and a continuous integral path (live Sum and Gain between)
    driving a continuous 2-state plant, tracking a sine: everything live inside the
    integration."""
    b = DiagramBuilder(0.05, solver={"method": "rk4", "substeps": substeps}, batch=batch)
    b.add("ref", Sine(frequency=0.4, amplitude=1.5))
    b.add("err", Sum(signs="+-"))
    b.add("kp", Gain(K=kp))
    b.add("lead", LTISystem(num=[1.0, 2.0], den=[1.0, 0.5], method="continuous"))
    b.add("integ", Integrator(method="continuous", initial=0.1))
    b.add("ki", Gain(K=0.7))
    b.add("u", Sum(signs="++"))
    b.add("plant", LTISystem(A=[[0.0, 1.0], [-4.0, -0.8]], B=[[0.0], [1.0]], C=[[1.0, 0.3]],
                             method="continuous", x0=x0))
    for wire in ("ref.y -> err.u1", "plant.y -> err.u2", "err.y -> kp.u", "kp.y -> lead.u",
                 "err.y -> integ.u", "integ.y -> ki.u", "lead.y -> u.u1", "ki.y -> u.u2",
                 "u.y -> plant.u"):
        b.connect(*wire.split(" -> "))
    b.record("plant.y")
    b.record("u.y")
    return b.build()


KP = [0.5, 1.0, 2.0]
X0 = [[0.0, 0.0], [1.0, -0.5], [0.2, 0.3]]


def test_continuous_chain_batched_per_row_equals_python_and_lone_rows():
    d = chain(3, {"per_row": KP}, {"per_row": X0})
    python, compiled = _runs(d, 2.0)
    for sig in ("plant.y", "u.y"):
        np.testing.assert_allclose(compiled[sig], python[sig], rtol=0, atol=TOL)
    for row in range(3):  # a row is its lone run (the same C per row, bit for bit)
        lone = Simulator(chain(1, KP[row], X0[row]), engine="compiled").run(2.0)
        np.testing.assert_array_equal(lone["plant.y"][:, 0], compiled["plant.y"][:, row])
    assert np.ptp(compiled["plant.y"][-1, :, 0]) > 1e-3  # the rows differ


def oscillator(substeps: int):
    """ẋ = [[0, 1], [-w², 0]] x from x0 = (1, 0): y = cos(w t), and its continuous integral
    sin(w t)/w, plus the integral of a live Sine: (1 − cos(2π f t))/(2π f)."""
    w = 3.0
    b = DiagramBuilder(0.1, solver={"method": "rk4", "substeps": substeps})
    b.add("osc", LTISystem(A=[[0.0, 1.0], [-w * w, 0.0]], B=[[0.0], [0.0]], C=[[1.0, 0.0]],
                           method="continuous", x0=[1.0, 0.0]))
    b.add("zero", Gain(K=0.0))
    b.add("int_osc", Integrator(method="continuous"))
    b.add("src", Sine(frequency=0.7))
    b.add("int_src", Integrator(method="continuous"))
    b.connect("osc.y", "zero.u")
    b.connect("zero.y", "osc.u")
    b.connect("osc.y", "int_osc.u")
    b.connect("src.y", "int_src.u")
    b.record("osc.y")
    b.record("int_osc.y")
    b.record("int_src.y")
    return b.build(), w


def test_compiled_rk4_is_fourth_order_on_analytic_solutions():
    errors = []
    for substeps in (1, 2, 4):
        d, w = oscillator(substeps)
        res = Simulator(d, engine="compiled").run(3.0)
        assert res.meta["tick_loop"] == "native"
        t, f = res.t, 0.7
        exact = {"osc.y": np.cos(w * t), "int_osc.y": np.sin(w * t) / w,
                 "int_src.y": (1 - np.cos(2 * np.pi * f * t)) / (2 * np.pi * f)}
        errors.append([np.abs(res.row(s)[:, 0] - exact[s]).max() for s in exact])
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])  # halving the step
    assert np.all((orders > 3.7) & (orders < 4.4)), orders


def test_compiled_by_name_refuses_what_it_cannot_integrate_in_one_line():
    adaptive = load_diagram(SAMPLED)  # RK45
    with pytest.raises(DiagramError, match="solver is RK45.*fixed-step rk4 only") as info:
        Simulator(adaptive, engine="compiled")
    assert "\n" not in str(info.value)
    auto = Simulator(adaptive, engine="auto")  # auto: numpy's loop integrates, as before
    assert auto.meta["tick_loop"] == "python"

    b = DiagramBuilder(0.1, solver="rk4")

    class Decay(LTISystem):  # a continuous block of a type whose C is registered ...
        pass

    from blocks.core import Block

    class Leak(Block):  # ... and one without C derivatives
        def setup(self):
            self.add_input("u", 1)
            self.add_output("y", 1, depends_on=())
            self.add_continuous_state("x", 1, initial=1.0)

        def outputs(self, t, ctx):
            np.copyto(ctx.y, ctx.x)

        def derivatives(self, t, ctx, dx):
            np.negative(ctx.x, out=dx.x)

    b.add("p", Decay(num=[1.0], den=[1.0, 1.0], method="continuous"))
    b.add("leak", Leak())
    b.connect("leak.y", "p.u")
    b.connect("p.y", "leak.u")
    d = b.build()
    with pytest.raises(DiagramError, match=r"blocks leak have no C for their per-tick calls; "
                                           r"blocks leak have no C derivatives") as info:
        Simulator(d, engine="compiled")
    assert "\n" not in str(info.value) and "'p'" not in str(info.value)
    assert Simulator(d, engine="auto").meta["tick_loop"] == "python"


def test_the_docs_state_the_tolerance_these_tests_check(documentation):
    text = " ".join(documentation.split())
    stated = re.search(r"the compiled and the Python engine agree to (\S+) ", text)
    assert stated is not None and float(stated.group(1)) == TOL


def test_a_diverging_row_is_frozen_at_the_same_tick_as_on_the_python_engine():
    from blocks.library import Constant

    b = DiagramBuilder(0.1, solver={"method": "rk4", "substeps": 2}, batch=3)
    b.add("c", Constant(value=0.0))
    b.add("p", LTISystem(A=[[60.0]], B=[[1.0]], C=[[1.0]], method="continuous",
                         x0={"per_row": [[1.0], [0.0], [1e-300]]}))
    b.connect("c.y", "p.u")
    b.record("p.y")
    python, compiled = _runs(b.build(), 14.0)
    assert compiled.meta["diverged_rows"] == python.meta["diverged_rows"]
    (d,) = compiled.meta["diverged_rows"]
    assert (d["row"], d["tick"], d["signal"]) == (0, 127, "p.x")  # e^(60 t) overflows at 12.7 s
    np.testing.assert_array_equal(compiled["p.y"], python["p.y"])  # scalar: bit for bit
