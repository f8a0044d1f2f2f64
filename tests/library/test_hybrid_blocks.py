"""Continuous-time library blocks (LTISystem and Integrator with method: continuous) in
hybrid diagrams, against python-control and the exact zero-order-hold solution."""
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest

from blocks import Simulator, load_diagram
from blocks.core import DiagramBuilder, DiagramError
from blocks.library import Constant, LTISystem, Sine

ROOT = Path(__file__).resolve().parents[2]
DIAGRAM = ROOT / "diagrams" / "sampled_data.yaml"


def exact_zoh(steps):
    import runpy

    return runpy.run_path(str(ROOT / "examples" / "sampled_data.py"))["exact_zoh"](steps)


@pytest.mark.parametrize("overrides, tol", [
    ([], 1e-9),
    (["solver.method=DOP853"], 1e-8),
    (["solver.method=rk4", "solver.substeps=4"], 1e-6),
    (["solver.method=Radau"], 1e-6),
    (["solver.method=LSODA", "solver.rtol=1e-9"], 1e-6),
])
def test_sampled_data_loop_equals_exact_zoh(overrides, tol):
    res = Simulator(load_diagram(DIAGRAM, overrides)).run()
    y = res.row("plant.y")[:, 0]
    np.testing.assert_allclose(y, exact_zoh(len(y)), atol=tol)


def test_yaml_solver_is_checked_with_its_location(tmp_path):
    text = DIAGRAM.read_text().replace("solver: {method: RK45,", "solver: {method: RK99,")
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(DiagramError, match=r"bad.yaml:\d+:\d+: 'solver.method' must be one of"):
        load_diagram(path)
    with pytest.raises(DiagramError, match=r"--set solver.tol=1: unknown solver setting 'tol'"):
        load_diagram(DIAGRAM, ["solver.tol=1"])


def test_cli_runs_the_hybrid_diagram_compiled_with_rk4_and_refuses_rk45_by_name(tmp_path):
    run = [sys.executable, "-m", "blocks.cli", "run", str(DIAGRAM), "--engine", "compiled",
           "--out", str(tmp_path / "r")]
    out = subprocess.run(run + ["--set", "solver.method=rk4"], capture_output=True, text=True,
                         timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    bad = subprocess.run(run, capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert bad.returncode == 2 and "solver is RK45" in bad.stderr
    assert "fixed-step rk4 only" in bad.stderr and "Traceback" not in bad.stderr


def test_continuous_lti_free_and_forced_response_equal_python_control():
    sys_c = control.ss([[0, 1], [-4, -0.4]], [[0], [1]], [[1, 0]], [[0.5]])
    b = DiagramBuilder(0.05, solver={"method": "DOP853", "rtol": 1e-11, "atol": 1e-13})
    b.add("u", Sine(frequency=0.3, amplitude=2.0))
    b.add("p", LTISystem(sys=sys_c, method="continuous", x0=[1.0, -0.5]))
    b.connect("u.y", "p.u")
    b.record("p.y")
    res = Simulator(b.build()).run(5.0)
    t = np.linspace(0, 5.0, 2001)
    ref = control.forced_response(sys_c, t, 2.0 * np.sin(2 * np.pi * 0.3 * t), X0=[1.0, -0.5])
    # python-control interpolates the input linearly: compare on its fine grid's samples
    y_ref = np.interp(res.t, t, ref.outputs)
    np.testing.assert_allclose(res.row("p.y")[:, 0], y_ref, atol=2e-5)
    # and exactly against the matrix exponential for the free response
    b = DiagramBuilder(0.05, solver={"method": "DOP853", "rtol": 1e-11, "atol": 1e-13})
    b.add("u", Constant(value=0.0))
    b.add("p", LTISystem(sys=sys_c, method="continuous", x0=[1.0, -0.5]))
    b.connect("u.y", "p.u")
    res = Simulator(b.build()).run(5.0)
    from scipy.linalg import expm
    free = [(sys_c.C @ expm(sys_c.A * t) @ [1.0, -0.5]).item() for t in res.t]
    np.testing.assert_allclose(res.row("p.y")[:, 0], free, atol=1e-9)


def test_continuous_method_needs_a_continuous_system():
    b = DiagramBuilder(0.1)
    with pytest.raises(DiagramError, match="parameter 'method'.*needs a continuous-time system"):
        b.add("p", LTISystem(num=[1.0], den=[1.0, -0.5], domain="discrete", method="continuous"))


def test_a_feedthrough_ring_through_a_continuous_lti_is_an_algebraic_loop():
    from blocks.library import Gain
    b = DiagramBuilder(0.1)
    b.add("p", LTISystem(A=[[-1.0]], B=[[1.0]], C=[[1.0]], D=[[0.5]], method="continuous"))
    b.add("k", Gain(K=-1.0))
    b.connect("p.y", "k.u")
    b.connect("k.y", "p.u")
    with pytest.raises(DiagramError, match="algebraic loop.*p.y -> k.u -> k.y -> p.u -> p.y"):
        b.build()
    b = DiagramBuilder(0.1)  # without D the state's output reads no input: no loop
    b.add("p", LTISystem(A=[[-1.0]], B=[[1.0]], C=[[1.0]], method="continuous", x0=[1.0]))
    b.add("k", Gain(K=-1.0))
    b.connect("p.y", "k.u")
    b.connect("k.y", "p.u")
    res = Simulator(b.build()).run(1.0)
    np.testing.assert_allclose(res.row("p.y")[:, 0], np.exp(-2.0 * res.t), atol=1e-8)
