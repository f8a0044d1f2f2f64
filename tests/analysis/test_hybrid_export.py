"""to_control of hybrid diagrams: the sampled system (one tick includes the integration) whose
response equals the run, and the continuous export of a purely continuous diagram, whose
input_output_response equals the run to the solvers' tolerance."""
import sys
from pathlib import Path

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm

from blocks import initial_state, to_control
from blocks.core import DiagramBuilder, DiagramError, Simulator
from blocks.library import Gain, LTISystem, Sum, UnitDelay, Constant

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
import mrac  # noqa: E402

TIGHT = {"rtol": 1e-11, "atol": 1e-13}


def sampled_loop(solver):
    """The continuous plant 1/(s + 1) under the discrete gain -2 (single rate, T = 0.1 s)."""
    b = DiagramBuilder(0.1, solver=solver)
    b.add("r", Constant(value=1.0))
    b.add("e", Sum(signs="+-"))
    b.add("k", Gain(K=2.0))
    b.add("hold", UnitDelay())
    b.add("plant", LTISystem(num=[1.0], den=[1.0, 1.0], method="continuous", x0=[0.3]))
    for src, dst in (("r.y", "e.u1"), ("plant.y", "e.u2"), ("e.y", "k.u"), ("k.y", "hold.u"),
                     ("hold.y", "plant.u")):
        b.connect(src, dst)
    b.record("plant.y", "hold.y")
    return b.build()


def test_the_sampled_system_of_a_hybrid_diagram_reproduces_the_run():
    d = sampled_loop({"method": "DOP853", **TIGHT})
    res = Simulator(d).run(steps=40)
    sysd = to_control(d)
    assert sysd.dt == 0.1 and sysd.nstates == 2
    t = np.arange(40) * 0.1
    resp = ct.input_output_response(sysd, t, 0.0, initial_state=initial_state(d))
    np.testing.assert_allclose(resp.outputs[0], res.row("plant.y")[:, 0], atol=1e-12)


def test_the_linear_sampled_system_is_the_exact_zoh_of_the_plant():
    d = sampled_loop({"method": "rk4", "substeps": 20})
    ss = to_control(d, linear=True)
    # states (hold.x, plant.x): plant.x[k+1] = e^{-T} plant.x + (1 - e^{-T}) hold.x
    i_hold = ss.state_labels.index("hold.x[0]")
    i_plant = ss.state_labels.index("plant.x[0]")
    a = np.exp(-0.1)
    assert ss.A[i_plant, i_plant] == pytest.approx(a, abs=1e-9)
    assert ss.A[i_plant, i_hold] == pytest.approx(1 - a, abs=1e-9)
    assert ss.A[i_hold, i_plant] == pytest.approx(-2.0, abs=1e-12)


def test_the_continuous_export_reproduces_the_run():
    d = mrac.diagram(0.1, {"method": "RK45", **TIGHT})
    res = Simulator(d).run(steps=100)
    sysc = to_control(d, continuous=True)
    assert sysc.isctime(strict=True) and sysc.nstates == 4 and sysc.ninputs == 0
    t = np.arange(100) * 0.1
    resp = ct.input_output_response(sysc, t, 0.0, initial_state=initial_state(d),
                                    solve_ivp_method="RK45", solve_ivp_kwargs=TIGHT)
    outputs = {label: row for label, row in zip(sysc.output_labels, resp.outputs)}
    np.testing.assert_allclose(outputs["plant:y[0]"], res.row("plant.y")[:, 0], atol=1e-8)
    np.testing.assert_allclose(outputs["control:x[1]"], res.row("control.x")[:, 1], atol=1e-8)


def test_the_continuous_export_refuses_a_discrete_block():
    with pytest.raises(DiagramError, match="block 'hold'.*discrete states x.*not purely continuous"):
        to_control(sampled_loop("RK45"), continuous=True)


PLANT_YAML = """\
blocks:
  u: {type: Inport, params: {width: 1}}
  p: {type: LTISystem, params: {num: [0.5], den: [0.1, 1.0], method: continuous}}
  y: {type: Outport}
wires: [u.y -> p.u, p.y -> y.u]
"""

GAIN_THEN_PLANT = """\
name: gain_then_plant
T: 0.01
blocks:
  u: {type: Inport, params: {width: 1}}
  k: {type: Gain, params: {K: 2.0}}
  %s
wires: [u.y -> k.u, k.y -> %s.u]
record: [%s.y]
"""


@pytest.mark.parametrize("nested", [False, True], ids=["flat", "subsystem"])
def test_the_continuous_export_reads_its_input_through_a_gain(tmp_path, nested):
    """A Gain between the Inport and the continuous plant is re-evaluated from the given u: the
    response equals python-control's of the exact transfer function 2 * 0.5 / (0.1 s + 1)."""
    from blocks import load_diagram
    (tmp_path / "plant.yaml").write_text(PLANT_YAML)
    plant = "plant: {type: Subsystem, params: {diagram: plant.yaml}}" if nested else \
        "plant: {type: LTISystem, params: {num: [0.5], den: [0.1, 1.0], method: continuous}}"
    (tmp_path / "top.yaml").write_text(GAIN_THEN_PLANT % (plant, "plant", "plant"))
    sysc = to_control(load_diagram(tmp_path / "top.yaml"), continuous=True)
    t = np.linspace(0.0, 2.0, 401)
    u = np.sin(5.0 * t)
    resp = ct.input_output_response(sysc, t, u, solve_ivp_method="RK45", solve_ivp_kwargs=TIGHT)
    expected = ct.forced_response(ct.tf([2.0 * 0.5], [0.1, 1.0]), t, u)
    assert np.max(np.abs(expected.outputs)) > 0.5
    np.testing.assert_allclose(resp.outputs, expected.outputs, atol=1e-6)
