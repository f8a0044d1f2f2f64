"""examples/subsystems (the README's subsystem example): the loop with its PI controller as a
subsystem file against the same loop computed by hand, and its shared gain."""
from pathlib import Path

import numpy as np
import pytest

from blocks import load_diagram, simulate
from blocks.core import DiagramError

ROOT = Path(__file__).resolve().parents[2]
LOOP = ROOT / "examples" / "subsystems" / "loop.yaml"


def by_hand(K: float, K_I: float = 0.5, T: float = 0.01, steps: int = 200) -> np.ndarray:
    """x[k+1] = 0.99 x + 0.01 u, y = x; u = K e + i, i[k+1] = i + T·K_I·e (forward Euler), e = 1 − y."""
    x = i = 0.0
    out = []
    for _ in range(steps):
        e = 1.0 - x
        u = K * e + i
        out.append(u)
        x, i = 0.99 * x + 0.01 * u, i + T * K_I * e
    return np.array(out)


@pytest.mark.parametrize("overrides, K, K_I", [([], 2.0, 0.5), (["gain=3"], 3.0, 0.5),
                                               (["ctl.K_I=2"], 2.0, 2.0)])
def test_the_loop_is_the_hand_recursion(overrides, K, K_I):
    d = load_diagram(LOOP, overrides)
    assert d.recorded == ("plant.y", "ctl/s.y", "ctl/i.y")  # ctl.u is the signal in its place
    res = simulate(d)
    np.testing.assert_allclose(res["ctl/s.y"][:, 0, 0], by_hand(K, K_I), rtol=1e-12, atol=1e-14)


def test_the_controller_file_runs_alone_as_the_controller():
    from blocks.analysis import to_control

    sys = to_control(load_diagram(LOOP.parent / "lib" / "controller.yaml", ["T=0.01"]), linear=True)
    # u = K e + i, i[k+1] = i + T K_I e: D = K, and the integrator's state-space
    np.testing.assert_allclose(sys.D, [[1.0]])
    np.testing.assert_allclose((sys.A, sys.B, sys.C), ([[1.0]], [[0.005]], [[1.0]]))


def test_an_error_in_the_controller_names_both_files(tmp_path):
    (tmp_path / "lib").mkdir()
    text = (LOOP.parent / "lib" / "controller.yaml").read_text()
    (tmp_path / "lib" / "controller.yaml").write_text(text.replace("K: $K_I", "K: $KI"))
    (tmp_path / "loop.yaml").write_text(LOOP.read_text())
    with pytest.raises(DiagramError, match=r"lib/controller.yaml:\d+:\d+ \(in subsystem 'ctl' at "
                                           r".*loop.yaml:\d+:\d+\): block 'ctl/ki', parameter 'K'"):
        load_diagram(tmp_path / "loop.yaml")


def test_a_subsystem_file_read_in_python_with_its_parameters_is_the_same_loop():
    """The README's form: the controller file loaded with its parameters, added from Python."""
    import blocks
    from blocks.core import DiagramBuilder
    from blocks.library import LTISystem, Step, Sum

    b = DiagramBuilder(0.01, duration=2.0)
    b.add("ref", Step(time=0.0, after=[1.0]))
    b.add("err", Sum(signs="+-"))
    b.add("ctl", blocks.load_diagram(LOOP.parent / "lib" / "controller.yaml", ["T=0.01", "K=3"]))
    b.add("plant", LTISystem(A=[[0.99]], B=[[0.01]], C=[[1.0]], D=[[0.0]], domain="discrete"))
    for src, dst in [("ref.y", "err.u1"), ("plant.y", "err.u2"), ("err.y", "ctl.e"), ("ctl.u", "plant.u")]:
        b.connect(src, dst)
    b.record("ctl.u")
    res = simulate(b.build())
    np.testing.assert_allclose(res["ctl/s.y"][:, 0, 0], by_hand(3.0), rtol=1e-12, atol=1e-14)
