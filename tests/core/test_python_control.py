"""Linear diagrams simulated by the Simulator equal python-control's own simulation (1e-12)."""
from __future__ import annotations

import numpy as np
import pytest

import control

from blocks.core import DiagramBuilder, Simulator  # noqa: E402
from blocks.io import diagram_from_text  # noqa: E402
from blocks.library import Constant, Gain, LTISystem, Step, Sum  # noqa: E402

T = 0.02
ATOL = 1e-12


def mass_spring_damper():
    """Continuous plant: m x'' + c x' + k x = u, y = [x] (SISO) — open-loop stable."""
    m, c, k = 1.5, 0.4, 2.0
    return control.ss([[0.0, 1.0], [-k / m, -c / m]], [[0.0], [1.0 / m]], [[1.0, 0.0]], [[0.0]])


def test_closed_loop_siso_equals_control_feedback():
    plant = mass_spring_damper()
    kp = 3.0
    n = 600
    b = DiagramBuilder(T)
    b.add("ref", Step(time=0.4, before=0.0, after=1.5))
    b.add("err", Sum(signs="+-"))
    b.add("K", Gain(K=kp))
    b.add("plant", LTISystem(sys=plant))          # continuous: c2d (ZOH) inside the block
    b.connect("ref.y", "err.u1")
    b.connect("plant.y", "err.u2")
    b.connect("err.y", "K.u")
    b.connect("K.y", "plant.u")
    b.record("ref.y", "plant.y", "K.y")
    res = Simulator(b.build()).run(steps=n)

    t = np.arange(n) * T
    r = np.where(t >= 0.4 - 1e-9 * T, 1.5, 0.0)
    np.testing.assert_array_equal(res.get("ref.y")[:, 0], r)
    plant_d = control.c2d(plant, T, method="zoh")
    closed = control.feedback(kp * plant_d, 1)                 # r -> y
    y_ref = control.forced_response(closed, T=t, U=r).outputs
    np.testing.assert_allclose(res.get("plant.y")[:, 0], y_ref, rtol=0, atol=ATOL)
    # and the control effort u = K (r - y)
    np.testing.assert_allclose(res.get("K.y")[:, 0], kp * (r - y_ref), rtol=0, atol=ATOL)
    assert np.max(np.abs(y_ref)) > 0.5            # the comparison is not of zeros


def test_closed_loop_mimo_equals_control_interconnect():
    """Two coupled masses, 2×2 gain matrix, constant reference; via control.interconnect."""
    A = np.array([[0, 1, 0, 0], [-2, -0.5, 1, 0], [0, 0, 0, 1], [1, 0, -3, -0.3]], float)
    B = np.array([[0, 0], [1, 0], [0, 0], [0, 0.5]], float)
    C = np.array([[1, 0, 0, 0], [0, 0, 1, 0]], float)
    plant = control.ss(A, B, C, np.zeros((2, 2)))
    Kmat = np.array([[2.0, 0.3], [-0.2, 1.5]])
    ref = np.array([0.7, -0.4])
    n = 500
    b = DiagramBuilder(T)
    b.add("ref", Constant(value=ref))
    b.add("err", Sum(signs="+-"))
    b.add("K", Gain(K=Kmat))
    b.add("plant", LTISystem(sys=plant, x0=[0.1, 0.0, -0.2, 0.05]))
    b.connect("ref.y", "err.u1")
    b.connect("plant.y", "err.u2")
    b.connect("err.y", "K.u")
    b.connect("K.y", "plant.u")
    res = Simulator(b.build()).run(steps=n)

    plant_d = control.c2d(plant, T, method="zoh")
    # signals connected by name: r - y -> e, K e -> u, P u -> y
    P = control.ss(plant_d.A, plant_d.B, plant_d.C, plant_d.D, T,
                   inputs=["u[0]", "u[1]"], outputs=["y[0]", "y[1]"], name="P")
    Kd = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), Kmat, T,
                    inputs=["e[0]", "e[1]"], outputs=["u[0]", "u[1]"], name="K")
    E = control.summing_junction(inputs=["r", "-y"], outputs="e", dimension=2, dt=T, name="E")
    closed = control.interconnect([P, Kd, E], inplist=["r[0]", "r[1]"], outlist=["y[0]", "y[1]"])
    assert closed.nstates == 4
    t = np.arange(n) * T
    U = np.tile(ref[:, None], (1, n))
    # the interconnect's state is the plant's state (the gain and the sum have none)
    y_ref = control.forced_response(closed, T=t, U=U, X0=[0.1, 0.0, -0.2, 0.05]).outputs
    np.testing.assert_allclose(res.get("plant.y").T, y_ref, rtol=0, atol=ATOL)
    # the same closed loop from control.feedback
    y_fb = control.forced_response(control.feedback(plant_d * Kmat, np.eye(2)), T=t, U=U,
                                   X0=[0.1, 0.0, -0.2, 0.05]).outputs
    np.testing.assert_allclose(res.get("plant.y").T, y_fb, rtol=0, atol=ATOL)
    assert np.max(np.abs(y_ref)) > 0.2


def open_loop(block, u):
    b = DiagramBuilder(T)
    b.add("u", Step(time=0.1, before=0.0, after=u))
    b.add("p", block)
    b.connect("u.y", "p.u")
    return b.build()


@pytest.mark.parametrize("method", ["zoh", "tustin", "foh"])
def test_lti_from_continuous_tf(method):
    sys = control.tf([2.0, 1.0], [1.0, 0.8, 3.0])
    n = 400
    res = Simulator(open_loop(LTISystem(sys=sys, method=method), 1.0)).run(steps=n)
    t = np.arange(n) * T
    u = np.where(t >= 0.1 - 1e-9 * T, 1.0, 0.0)
    y_ref = control.forced_response(control.c2d(sys, T, method=method), T=t, U=u).outputs
    np.testing.assert_allclose(res.get("p.y")[:, 0], y_ref, rtol=0, atol=ATOL)
    assert np.max(np.abs(y_ref)) > 0.3


def test_lti_from_discrete_tf_with_feedthrough():
    sysd = control.tf([0.5, -0.2, 0.1], [1.0, -0.6, 0.25], T)
    n = 100
    res = Simulator(open_loop(LTISystem(sys=sysd), 2.0)).run(steps=n)
    t = np.arange(n) * T
    u = np.where(t >= 0.1 - 1e-9 * T, 2.0, 0.0)
    y_ref = control.forced_response(sysd, T=t, U=u).outputs
    np.testing.assert_allclose(res.get("p.y")[:, 0], y_ref, rtol=0, atol=ATOL)


def test_lti_with_other_sample_time_is_refused():
    from blocks.core import DiagramError

    sysd = control.tf([1.0], [1.0, -0.5], 0.1)
    with pytest.raises(DiagramError, match="sample time"):
        Simulator(open_loop(LTISystem(sys=sysd), 1.0))


YAML_ABCD = """
T: {T}
blocks:
  u: {{type: Step, params: {{time: 0.1, after: [1.0, -0.5]}}}}
  p:
    type: LTISystem
    params:
      A: [[0, 1], [-3, -0.7]]
      B: [[0, 0], [1, 0.5]]
      C: [[1, 0], [0.5, 1]]
      D: [[0, 0.2], [0, 0]]
      x0: [0.2, -0.1]
wires: [u.y -> p.u]
record: [p.y, p.x]
"""


def test_lti_from_yaml_abcd():
    n = 300
    d = diagram_from_text(YAML_ABCD.format(T=T))
    res = Simulator(d).run(steps=n)
    sysc = control.ss([[0, 1], [-3, -0.7]], [[0, 0], [1, 0.5]], [[1, 0], [0.5, 1]], [[0, 0.2], [0, 0]])
    sysd = control.c2d(sysc, T, method="zoh")
    t = np.arange(n) * T
    u = np.where(t >= 0.1 - 1e-9 * T, 1.0, 0.0)[None, :] * np.array([[1.0], [-0.5]])
    out = control.forced_response(sysd, T=t, U=u, X0=[0.2, -0.1], return_x=True)
    np.testing.assert_allclose(res.get("p.y").T, out.outputs, rtol=0, atol=ATOL)
    np.testing.assert_allclose(res.get("p.x").T, out.states, rtol=0, atol=ATOL)
    # D != 0: the output reads u at the same tick
    assert d.blocks["p"].output_ports["y"].depends_on == ("u",)


@pytest.mark.parametrize("domain", ["continuous", "discrete"])
def test_lti_from_yaml_num_den(domain):
    num, den = ([1.0, 2.0], [1.0, 1.2, 4.0]) if domain == "continuous" else ([0.3, 0.1], [1.0, -0.9, 0.2])
    text = f"""
T: {T}
blocks:
  u: {{type: Step, params: {{time: 0.1, after: 1.0}}}}
  p: {{type: LTISystem, params: {{num: {num}, den: {den}, domain: {domain}}}}}
wires: [u.y -> p.u]
"""
    n = 250
    res = Simulator(diagram_from_text(text)).run(steps=n)
    sys = control.tf(num, den) if domain == "continuous" else control.tf(num, den, T)
    sysd = control.c2d(sys, T) if domain == "continuous" else sys
    t = np.arange(n) * T
    u = np.where(t >= 0.1 - 1e-9 * T, 1.0, 0.0)
    y_ref = control.forced_response(sysd, T=t, U=u).outputs
    np.testing.assert_allclose(res.get("p.y")[:, 0], y_ref, rtol=0, atol=ATOL)
    assert np.max(np.abs(y_ref)) > 0.1


def test_yaml_plant_in_closed_loop_equals_control():
    text = f"""
T: {T}
blocks:
  ref: {{type: Step, params: {{time: 0.0, after: 1.0}}}}
  err: {{type: Sum, params: {{signs: "+-"}}}}
  K: {{type: Gain, params: {{K: 4.0}}}}
  plant: {{type: LTISystem, params: {{num: [1.0], den: [1.0, 1.0, 0.0]}}}}
wires: [ref.y -> err.u1, plant.y -> err.u2, err.y -> K.u, K.y -> plant.u]
"""
    n = 500
    res = Simulator(diagram_from_text(text)).run(steps=n)
    plant_d = control.c2d(control.ss(control.tf([1.0], [1.0, 1.0, 0.0])), T)
    closed = control.feedback(4.0 * plant_d, 1)
    t = np.arange(n) * T
    y_ref = control.forced_response(closed, T=t, U=np.ones(n)).outputs
    np.testing.assert_allclose(res.get("plant.y")[:, 0], y_ref, rtol=0, atol=ATOL)
    assert y_ref[-1] == pytest.approx(1.0, abs=0.05)
