"""to_control / initial_state: python-control reproduces the scheduler; exact ss of linear diagrams."""
from pathlib import Path

import control
import numpy as np
import pytest

import blocks
from blocks.analysis.export import OneStepMap, is_flag
from blocks.analysis.linearize import central_jacobian, linearize, operating_point
from blocks.core.errors import DiagramError
from blocks.io import diagram_from_text

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"


def run_vs_export(name):
    d = blocks.load_diagram(DIAGRAMS / name)
    res = blocks.Simulator(d).run(d.duration)
    sys = blocks.to_control(d)
    t = np.arange(len(res)) * d.T
    out = control.input_output_response(sys, t, 0.0, initial_state=blocks.initial_state(d),
                                        t_eval=t)
    recorded = np.concatenate([res[s][:, 0, :] for s in d.recorded], axis=1).T
    return sys, out.outputs, recorded


def test_example_lqr_export_reproduces_the_run():
    sys, y, recorded = run_vs_export("example_lqr.yaml")
    assert sys.isdtime(strict=True) and sys.dt == 0.005
    assert sys.state_labels[0] == "plant.x[0]" and sys.output_labels[6] == "plant:y[0]"
    assert y.shape == recorded.shape == (15, 1600)
    np.testing.assert_allclose(y, recorded, rtol=0, atol=1e-10)
    assert np.abs(recorded).max() > 0.5    # the comparison is not of zeros


@pytest.mark.slow
@pytest.mark.study
def test_ct_only_export_reproduces_the_robot_run():
    sys, y, recorded = run_vs_export("ct_only.yaml")
    assert sys.nstates == 9 and sys.ninputs == 0
    np.testing.assert_allclose(y, recorded, rtol=0, atol=1e-10)


@pytest.mark.study
def test_initial_state_is_the_trajectory_start():
    d = blocks.load_diagram(DIAGRAMS / "ct_only.yaml")
    x0 = blocks.initial_state(d)
    traj = d.blocks["traj"].trajectory(np.array([0.0]))
    np.testing.assert_allclose(x0[0:3], traj.q[0], atol=1e-15)
    np.testing.assert_allclose(x0[3:6], traj.qd[0], atol=1e-15)
    np.testing.assert_array_equal(x0[6:9], 0.0)


def lqr_closed_loop(d):
    """python-control's own closed loop of the example's plant and gain, r -> (y, K(r − y))."""
    plant = d.blocks["plant"]
    P = control.c2d(control.ss(plant.A, plant.B, plant.C, 0), d.T, method="zoh")
    K = np.asarray(d.blocks["K"].K)
    loop = control.feedback(P * K, np.eye(6))
    return P, K, loop


def test_exact_ss_of_example_lqr_equals_python_control_closed_loop():
    d = blocks.load_diagram(DIAGRAMS / "example_lqr.yaml")
    ss = blocks.to_control(d, linear=True)
    P, K, loop = lqr_closed_loop(d)
    assert ss.input_labels == [f"ref:y[{i}]" for i in range(6)]
    np.testing.assert_allclose(ss.A, loop.A, atol=1e-12)
    np.testing.assert_allclose(ss.B, loop.B, atol=1e-12)
    rows = slice(6, 12)                                   # plant:y
    np.testing.assert_allclose(ss.C[rows], loop.C, atol=1e-12)
    np.testing.assert_allclose(ss.D[rows], loop.D, atol=1e-12)
    np.testing.assert_allclose(ss.C[12:], -K, atol=1e-12)  # K:y = K (r − y)
    np.testing.assert_allclose(ss.D[12:], K, atol=1e-12)
    np.testing.assert_allclose(np.sort_complex(control.poles(ss)),
                               np.sort_complex(control.poles(loop)), atol=1e-12)


def test_linearize_of_the_nonlinear_export_agrees_with_the_exact_ss():
    d = blocks.load_diagram(DIAGRAMS / "example_lqr.yaml")
    exact = blocks.to_control(d, linear=True)
    op = operating_point(d, 2.0)
    lin = linearize(d, op)
    np.testing.assert_allclose(lin.A, exact.A, atol=1e-6)
    np.testing.assert_allclose(lin.C, exact.C, atol=1e-6)


def test_exact_ss_with_differencer_and_integrator_matches_its_linearisation():
    d = diagram_from_text("""
T: 0.01
blocks:
  u:    {type: Sine, params: {amplitude: 1.0, frequency: 0.5}}
  sum:  {type: Sum, params: {signs: "+-"}}
  int:  {type: Integrator, params: {method: forward}}
  dif:  {type: Differencer}
  g:    {type: Gain, params: {K: 0.5}}
  dly:  {type: UnitDelay}
wires:
  - u.y -> sum.u1
  - dly.y -> sum.u2
  - sum.y -> int.u
  - int.y -> dif.u, g.u
  - g.y -> dly.u
record: [int.y, dif.y]
""")
    exact = blocks.to_control(d, linear=True)
    # once the Differencer is primed the exported map is the scheduler's map exactly
    op = operating_point(d, 0.5)
    lin = linearize(d, op)
    smooth = [not is_flag(s.split("[")[0]) for s in exact.state_labels]
    assert exact.state_labels[2] == "dif.primed[0]" and not smooth[2]
    np.testing.assert_allclose(lin.A, exact.A, atol=1e-6)
    np.testing.assert_allclose(lin.C[:, smooth], exact.C[:, smooth], atol=1e-6)
    assert np.max(np.abs(exact.C)) > 10     # the Differencer's 1/T


def test_linear_export_names_a_nonlinear_block():
    d = diagram_from_text("T: 0.01\nblocks:\n  s: {type: Sine}\n"
                          "  sat: {type: Saturation, params: {lower: -0.5, upper: 0.5}}\n"
                          "  z: {type: UnitDelay}\nwires:\n  - s.y -> sat.u\n  - sat.y -> z.u\nrecord: [z.y]\n")
    with pytest.raises(DiagramError, match="block 'sat': Saturation is not a linear block"):
        blocks.to_control(d, linear=True)


@pytest.mark.study  # the paper's nonlinear loops
@pytest.mark.parametrize("name, at", [("ct_only.yaml", 1.0), ("scheme_b.yaml", 0.5)])
def test_control_linearize_against_central_differences_of_the_scheduler(name, at):
    d = blocks.load_diagram(DIAGRAMS / name)
    op = operating_point(d, at)
    lin = linearize(d, op)
    n = len(op.x)
    J = central_jacobian(OneStepMap(d, batch=2 * n), op.k, op.x[None])[0]
    scale = np.maximum(1.0, np.abs(J))
    smooth = np.array([not is_flag(s.split("[")[0]) for s in lin.state_labels])
    # python-control uses forward differences (step 1e-6): error O(1e-6) of the curvature;
    # 0/1 flags ('primed') have no derivative and are left out
    err = np.abs(lin.A - J) / scale
    assert np.max(err[:, smooth]) < 1e-4
    assert np.max(np.abs(J)) > 0.5


def test_find_operating_point_applies_to_the_export():
    d = blocks.load_diagram(DIAGRAMS / "example_lqr.yaml")
    sys = blocks.to_control(d)
    # after the step (t = 0.5 s) the loop's equilibrium x = f(x) is the reference itself
    op = control.find_operating_point(sys, np.full(6, 0.3), [], t=1.0, return_result=True)
    assert op.result.success
    np.testing.assert_allclose(op.states, [1, 0, -0.5, 0, 0.25, 0], atol=1e-9)


@pytest.mark.study  # the paper's diagrams (and the network's seeded weights)
def test_initial_state_and_to_control_default_to_the_diagrams_seed():
    d = blocks.load_diagram(DIAGRAMS / "scheme_b.yaml", ["seed=3"])
    sim = blocks.Simulator(d)  # a run of the file: its own seed
    layout = OneStepMap(d).layout
    x0_run = np.concatenate([sim.signal(s)[0] for s in layout.states])
    np.testing.assert_array_equal(blocks.initial_state(d), x0_run)
    assert np.abs(blocks.initial_state(d, seed=0) - x0_run).max() > 0.01  # the seed shows in x0
    res = sim.run(steps=20)
    sys = blocks.to_control(d)
    t = np.arange(20) * d.T
    out = control.input_output_response(sys, t, 0.0, initial_state=blocks.initial_state(d),
                                        t_eval=t)
    recorded = np.concatenate([res[s][:, 0, :] for s in d.recorded], axis=1).T
    np.testing.assert_allclose(out.outputs, recorded, rtol=0, atol=1e-10)


@pytest.mark.study  # the paper's diagrams (and the network's seeded weights)
def test_the_analysis_entry_points_default_to_the_diagrams_seed():
    d = blocks.load_diagram(DIAGRAMS / "scheme_b.yaml", ["seed=3"])
    assert OneStepMap(d).seed == 3
    x3 = blocks.initial_state(d)
    np.testing.assert_array_equal(operating_point(d).x, x3)
    with_seed_0 = blocks.load_diagram(DIAGRAMS / "scheme_b.yaml", ["seed=0"])
    assert np.abs(operating_point(with_seed_0).x - x3).max() > 0.01


def test_rows_with_different_seeds_are_refused_at_the_seed_key(tmp_path):
    path = tmp_path / "two_seeds.yaml"
    path.write_text("T: 0.1\nseed: [1, 2]\nblocks:\n  c: {type: Constant, params: {value: 1.0}}\n"
                    "  z: {type: UnitDelay}\nwires:\n  - c.y -> z.u\nrecord: [z.y]\n")
    d = blocks.load_diagram(path)
    with pytest.raises(DiagramError) as info:
        OneStepMap(d)
    assert info.value.param == "seed" and "one seed per batch row (1, 2)" in str(info.value)
    assert f"{path}:2" in str(info.value)  # the 'seed:' line
    assert OneStepMap(d, seed=5).seed == 5  # a seed given is used as it is
