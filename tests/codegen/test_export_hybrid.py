"""`blocks export-c` of hybrid diagrams: the program integrates the continuous states between
ticks with the compiled engine's own rk4 kernel (blocks_hybrid.c's ``hybrid_rk4``, the live
outputs and the C derivatives at every stage), built with the C99 strict flags (C_FLAGS) and
run from a small C main, against the compiled engine's native run (the same kernels in the
same order: bit for bit) and the Python engine's rk4 (to the 1e-12 the compiled engine is
held to, test_hybrid_rk4.py)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_export_c import build_and_run
from test_hybrid_rk4 import TOL, chain

import blocks
from blocks.codegen.export_c import c_program
from blocks.core import Block, DiagramBuilder, DiagramError, DivergenceError, Simulator
from blocks.library import Constant, LTISystem

ROOT = Path(__file__).resolve().parents[2]
SAMPLED = ROOT / "diagrams" / "sampled_data.yaml"


def _runs(diagram, steps: int) -> dict[str, np.ndarray]:
    """Every recorded signal side by side (ticks × values), per engine."""
    out = {}
    for engine, loop in (("compiled", "native"), ("numpy", "python")):
        res = Simulator(diagram, engine=engine).run(steps=steps, progress=False)
        assert res.meta["tick_loop"] == loop
        out[engine] = np.hstack([res[n][:, 0, :] for n in diagram.recorded])
    return out


@pytest.mark.parametrize("substeps", [1, 3])
def test_sampled_data_with_rk4_equals_the_native_run_bit_for_bit(tmp_path, substeps):
    diagram = blocks.load_diagram(SAMPLED, overrides=["solver.method=rk4",
                                                      f"solver.substeps={substeps}"])
    program = c_program(diagram)
    assert "blocks_hybrid.c" in program.units and program.steps == 200
    body = program.files["sampled_data.c"]
    assert "hybrid_rk4(&m->jobs.hybrid_rk4, m->tick);" in body  # the tick's last kernel
    header = " ".join(program.files["sampled_data.h"].split())
    assert (f"integration of the continuous states (plant.x) from kT to (k+1)T: {substeps} "
            f"classical rk4 step") in header
    c_values, ended = build_and_run(program, tmp_path, program.steps)
    runs = _runs(diagram, program.steps)
    assert ended is None and c_values.shape == runs["compiled"].shape == (200, 3)
    np.testing.assert_array_equal(c_values, runs["compiled"])
    np.testing.assert_allclose(c_values, runs["numpy"], rtol=0, atol=TOL)
    assert np.abs(c_values[:, 2]).max() > 0.5  # the plant moved


def test_a_continuous_controller_and_plant_chain_equals_the_native_run(tmp_path):
    diagram = chain(1, 1.5, [1.0, -0.5])  # live Sine, Sums and Gains, three continuous blocks
    program = c_program(diagram, "chain")
    c_values, ended = build_and_run(program, tmp_path, 80)  # 4 s at 0.05 s
    runs = _runs(diagram, 80)
    assert ended is None and c_values.shape == runs["compiled"].shape == (80, 2)
    np.testing.assert_array_equal(c_values, runs["compiled"])
    np.testing.assert_allclose(c_values, runs["numpy"], rtol=0, atol=TOL)
    # the states start where the blocks put them (the plant's x0, the integrator's initial)
    a, w = program.signals["plant.x"]
    np.testing.assert_array_equal(program.start[a:a + w], [1.0, -0.5])
    a, _ = program.signals["integ.x"]
    assert program.start[a] == 0.1


def test_a_diverging_state_stops_the_program_at_the_tick_the_run_stops(tmp_path):
    b = DiagramBuilder(0.1, solver={"method": "rk4", "substeps": 2})
    b.add("c", Constant(value=0.0))
    b.add("p", LTISystem(A=[[60.0]], B=[[1.0]], C=[[1.0]], method="continuous", x0=[1.0]))
    b.connect("c.y", "p.u")
    b.record("p.y")
    diagram = b.build()
    c_values, ended = build_and_run(c_program(diagram, "blowup"), tmp_path, 200)
    with pytest.raises(DivergenceError) as info:
        Simulator(diagram, engine="compiled").run(steps=200, progress=False)
    native = info.value.results["p.y"][:, 0, :]
    # e^(60 t) overflows at 12.7 s: the program names the first column that is not finite
    assert ended in ("diverged 127 p.y", "diverged 127 p.x") and "p.x" in str(info.value)
    # both hold the tick they stopped at (tick 127, whose p.y is not finite)
    assert len(c_values) == len(native) == 128 and not np.isfinite(c_values[-1]).all()
    np.testing.assert_array_equal(c_values, native)


class _Leak(Block):
    """ẋ = −x, y = x: a continuous block without C derivatives."""

    def setup(self):
        self.add_input("u", 1)
        self.add_output("y", 1, depends_on=())
        self.add_continuous_state("x", 1, initial=1.0)

    def outputs(self, t, ctx):
        np.copyto(ctx.y, ctx.x)

    def derivatives(self, t, ctx, dx):
        np.negative(ctx.x, out=dx.x)


class _Bounce(_Leak):
    """The same with a zero-crossing event indicator (x itself)."""

    def setup(self):
        super().setup()
        self.add_event_indicators(1)

    def event_indicators(self, t, ctx, out):
        np.copyto(out, ctx.x)


def _with(block) -> object:
    b = DiagramBuilder(0.1, solver="rk4")
    b.add("p", LTISystem(num=[1.0], den=[1.0, 1.0], method="continuous"))
    b.add("leak", block)
    b.connect("leak.y", "p.u")
    b.connect("p.y", "leak.u")
    b.record("p.y")
    return b.build()


@pytest.mark.parametrize("block, why", [
    (_Leak(), r"blocks leak have no C for their per-tick calls; blocks leak have no C derivatives"),
    (_Bounce(), r"blocks leak have events, which the compiled rk4 does not locate")])
def test_what_the_compiled_rk4_cannot_integrate_is_one_line_naming_it(block, why):
    with pytest.raises(DiagramError, match=r"export-c: the continuous states of p, leak have no "
                                           r"C form here .*: " + why) as info:
        c_program(_with(block))
    assert "\n" not in str(info.value)


def test_an_adaptive_solver_is_refused_naming_it():
    with pytest.raises(DiagramError, match=r"plant have no C form.*its solver is RK45") as info:
        c_program(blocks.load_diagram(SAMPLED))
    assert "\n" not in str(info.value) and "sampled_data.yaml" in str(info.value)
