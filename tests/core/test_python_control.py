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
    np.testing.assert_array_equal(res.row("ref.y")[:, 0], r)
    plant_d = control.c2d(plant, T, method="zoh")
    closed = control.feedback(kp * plant_d, 1)                 # r -> y
    y_ref = control.forced_response(closed, T=t, U=r).outputs
    np.testing.assert_allclose(res.row("plant.y")[:, 0], y_ref, rtol=0, atol=ATOL)
    # and the control effort u = K (r - y)
    np.testing.assert_allclose(res.row("K.y")[:, 0], kp * (r - y_ref), rtol=0, atol=ATOL)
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
    np.testing.assert_allclose(res.row("plant.y").T, y_ref, rtol=0, atol=ATOL)
    # the same closed loop from control.feedback
    y_fb = control.forced_response(control.feedback(plant_d * Kmat, np.eye(2)), T=t, U=U,
                                   X0=[0.1, 0.0, -0.2, 0.05]).outputs
    np.testing.assert_allclose(res.row("plant.y").T, y_fb, rtol=0, atol=ATOL)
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
    np.testing.assert_allclose(res.row("p.y")[:, 0], y_ref, rtol=0, atol=ATOL)
    assert np.max(np.abs(y_ref)) > 0.3


def test_lti_from_discrete_tf_with_feedthrough():
    sysd = control.tf([0.5, -0.2, 0.1], [1.0, -0.6, 0.25], T)
    n = 100
    res = Simulator(open_loop(LTISystem(sys=sysd), 2.0)).run(steps=n)
    t = np.arange(n) * T
    u = np.where(t >= 0.1 - 1e-9 * T, 2.0, 0.0)
    y_ref = control.forced_response(sysd, T=t, U=u).outputs
    np.testing.assert_allclose(res.row("p.y")[:, 0], y_ref, rtol=0, atol=ATOL)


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
    np.testing.assert_allclose(res.row("p.y").T, out.outputs, rtol=0, atol=ATOL)
    np.testing.assert_allclose(res.row("p.x").T, out.states, rtol=0, atol=ATOL)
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
    np.testing.assert_allclose(res.row("p.y")[:, 0], y_ref, rtol=0, atol=ATOL)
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
    np.testing.assert_allclose(res.row("plant.y")[:, 0], y_ref, rtol=0, atol=ATOL)
    assert y_ref[-1] == pytest.approx(1.0, abs=0.05)


# ---------------------------------------------------------------------- x0 and c2d methods
OSCILLATOR = control.ss([[0.0, 1.0], [-4.0, -0.4]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
X0 = [1.0, 0.5]


@pytest.mark.parametrize("method, tolerance", [("zoh", 1e-10), ("foh", 1e-10), ("tustin", 5e-4),
                                               ("bilinear", 5e-4), ("euler", 0.03),
                                               ("backward_diff", 0.03), ("impulse", None)])
def test_x0_is_the_continuous_initial_state_for_every_method(method, tolerance):
    """Constant input 0.7 from t = 0 (so u(0) ≠ 0) and x0 ≠ 0: the run starts at
    y(0) = C x0 + D u(0) and follows the continuous response (exact for a held input, which
    python-control's continuous forced_response computes) to the method's accuracy."""
    n = 50
    b = DiagramBuilder(T)
    b.add("u", Constant(value=[0.7]))
    b.add("p", LTISystem(sys=OSCILLATOR, method=method, x0=X0))
    b.connect("u.y", "p.u")
    y = Simulator(b.build()).run(steps=n)["p.y"][:, 0, 0]
    t = np.arange(n) * T
    exact = control.forced_response(OSCILLATOR, T=t, U=np.full(n, 0.7), X0=X0).outputs
    if method == "impulse":  # impulse invariance: x[0] = x(0−), y[0] includes the impulse
        np.testing.assert_allclose(y[0], 1.0 + 0.7 * T * (OSCILLATOR.C @ OSCILLATOR.B)[0, 0], rtol=1e-12)
        return
    assert y[0] == pytest.approx(1.0, rel=1e-12)
    assert np.max(np.abs(y - exact)) < tolerance * np.max(np.abs(exact))


def test_tustin_free_response_of_a_first_order_lag():
    """The issue's case: 1/(s+1) from x0 = 1 under tustin at T = 0.1 s started at 0.952."""
    b = DiagramBuilder(0.1)
    b.add("u", Constant(value=[0.0]))
    b.add("p", LTISystem(sys=control.tf([1.0], [1.0, 1.0]), method="tustin", x0=1.0))
    b.connect("u.y", "p.u")
    y = Simulator(b.build()).run(steps=11)["p.y"][:, 0, 0]
    assert y[0] == pytest.approx(1.0, rel=1e-12)
    assert y[10] == pytest.approx(np.exp(-1.0), rel=1e-3)  # was 4.8 % off


def test_matched_needs_x0_zero():
    from blocks.core import DiagramError

    with pytest.raises(DiagramError, match="parameter 'x0'.*matched"):
        DiagramBuilder(T).add("p", LTISystem(sys=control.tf([1.0], [1.0, 1.0]), method="matched", x0=1.0))
    blk = LTISystem(sys=control.tf([1.0], [1.0, 1.0]), method="matched")
    DiagramBuilder(T).add("p", blk)
    assert blk.discrete(T).dt == T


def test_matrices_are_read_as_control_ss_reads_them():
    from blocks.core import DiagramError

    A, B1, C1 = [[0.0, 1.0], [-2.0, -0.3]], [0.0, 1.0], [1.0, 0.0]
    ours = LTISystem(A=A, B=B1, C=C1)
    DiagramBuilder(T).add("p", ours)
    reference = control.c2d(control.ss(A, B1, C1, 0), T)      # a 1-D B is a column
    np.testing.assert_allclose(ours.discrete(T).B, reference.B, rtol=1e-12)
    for params, name in ((dict(A=A, B=[0.0, 1.0, 2.0], C=C1), "B"),
                         (dict(A=A, B=B1, C=[1.0]), "C"),
                         (dict(A=A, B=B1, C=C1, D=[[1.0, 2.0]]), "D"),
                         (dict(A=[[0.0, 1.0]], B=B1, C=C1), "A")):
        with pytest.raises(DiagramError, match=f"parameter '{name}'"):
            DiagramBuilder(T).add("p", LTISystem(**params))


def test_feedthrough_comes_from_the_discretised_d():
    """A discrete system with D = 0 has no feedthrough whatever 'method' says, so a loop
    through it is no algebraic loop; a continuous one under tustin gets a D and has one."""
    sysd = control.ss(0.9, 1.0, 1.0, 0.0, T)
    for sys, method, deps in ((sysd, "tustin", ()), (control.tf([1.0], [1.0, 1.0]), "tustin", ("u",)),
                              (control.tf([1.0], [1.0, 1.0]), "zoh", ())):
        b = DiagramBuilder(T)
        b.add("err", Sum(signs="+-"))
        b.add("r", Constant(value=[1.0]))
        b.add("p", LTISystem(sys=sys, method=method))
        assert b.blocks["p"].output_ports["y"].depends_on == deps
        if not deps:  # the feedback loop builds
            for src, dst in (("r.y", "err.u1"), ("p.y", "err.u2"), ("err.y", "p.u")):
                b.connect(src, dst)
            assert len(Simulator(b.build()).run(steps=3)) == 3
