"""NonlinearSystem (any control.nlsys as a block) against python-control and scipy: the MRAC
example against python-control's own interconnect, a pendulum under a discrete PD law against
an interval-by-interval solve_ivp, discrete systems, per-row parameters, errors."""
import sys
from pathlib import Path

import control as ct
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from blocks.core import DiagramBuilder, DiagramError, Simulator
from blocks.library import Constant, Gain, NonlinearSystem, Sum

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
import mrac  # noqa: E402

TIGHT = {"rtol": 1e-10, "atol": 1e-12}


def test_mrac_with_a_constant_reference_equals_python_control():
    T, n = 0.1, 150
    t = np.arange(n) * T
    ref = ct.input_output_response(mrac.closed_loop(), t, np.ones_like(t),
                                   solve_ivp_method="RK45", solve_ivp_kwargs=TIGHT)
    res = Simulator(mrac.diagram(T, {"method": "RK45", **TIGHT})).run(steps=n)
    for signal, row in (("plant.y", 0), ("model.y", 1), ("control.y", 2)):
        np.testing.assert_allclose(res.row(signal)[:, 0], ref.outputs[row], atol=1e-8, rtol=0)


def test_mrac_with_a_smooth_reference_equals_python_control():
    """r = sin t: python-control interpolates its input linearly between its time points, so
    they are dense (1 ms) and compared at the ticks; both at rtol 1e-10."""
    T, n = 0.1, 100
    fine = np.arange(n * 100 + 1) * (T / 100)
    ref = ct.input_output_response(mrac.closed_loop(), fine, np.sin(fine),
                                   solve_ivp_method="DOP853", solve_ivp_kwargs=TIGHT)
    res = Simulator(mrac.diagram(T, {"method": "DOP853", **TIGHT}, reference="sine")).run(steps=n)
    np.testing.assert_allclose(res.row("plant.y")[:, 0], ref.outputs[0][::100][:n], atol=1e-6)


def test_per_row_parameters_equal_lone_runs():
    gammas = [0.5, 1.0, 2.0]
    batched = Simulator(mrac.diagram(0.1, {"method": "RK45", **TIGHT},
                                     params={"gam": {"per_row": gammas}}, batch=3)).run(steps=60)
    for row, gam in enumerate(gammas):
        alone = Simulator(mrac.diagram(0.1, {"method": "RK45", **TIGHT},
                                       params={"gam": gam})).run(steps=60)
        np.testing.assert_allclose(batched["control.x"][:, row], alone["control.x"][:, 0],
                                   atol=1e-8)
    assert not np.allclose(batched["control.x"][:, 0], batched["control.x"][:, 2])


G, L, DAMP = 9.81, 0.5, 0.1


def pendulum():
    def f(t, x, u, params):
        return [x[1], -params["g"] / params["l"] * np.sin(x[0]) - DAMP * x[1] + u[0]]

    return ct.nlsys(f, None, inputs="tau", states=("theta", "omega"), outputs=("theta", "omega"),
                    params={"g": G, "l": L}, dt=0)


@pytest.mark.parametrize("solver, tol", [({"method": "DOP853", **TIGHT}, 1e-8),
                                         ({"method": "rk4", "substeps": 20}, 1e-6)])
def test_pendulum_under_a_discrete_pd_law_equals_interval_by_interval_solve_ivp(solver, tol):
    T, n, KP, KD = 0.05, 80, [[-8.0, -2.0]], 1.0
    b = DiagramBuilder(T, solver=solver)
    b.add("ref", Constant(value=[0.5, 0.0]))
    b.add("err", Sum(signs="-+"))
    b.add("pd", Gain(K=KP, every=2))  # the PD law at 2 T, held in between
    b.add("plant", NonlinearSystem(sys=pendulum(), x0=[1.0, 0.0]))
    for src, dst in (("ref.y", "err.u1"), ("plant.y", "err.u2"), ("err.y", "pd.u"),
                     ("pd.y", "plant.u")):
        b.connect(src, dst)
    res = Simulator(b.build()).run(steps=n)
    f = pendulum().updfcn
    x, u, states = np.array([1.0, 0.0]), 0.0, []
    for k in range(n):
        states.append(x)
        if k % 2 == 0:
            u = (np.array(KP) @ (x - [0.5, 0.0])).item()
        sol = solve_ivp(lambda t, s: f(t, s, [u], {"g": G, "l": L}), (k * T, (k + 1) * T), x,
                        method="DOP853", rtol=1e-12, atol=1e-14)
        x = sol.y[:, -1]
    np.testing.assert_allclose(res.row("plant.y"), np.array(states), atol=tol)


def test_a_discrete_system_runs_at_its_own_rate():
    # x[k+1] = 0.5 x + u at dt = 0.3 s on a base tick of 0.1 s: updates at ticks 0, 3, 6, …
    system = ct.nlsys(lambda t, x, u, p: [0.5 * x[0] + u[0]], lambda t, x, u, p: [x[0] + p["c"] * u[0]],
                      inputs=1, outputs=1, states=1, params={"c": 0.0}, dt=0.3)
    b = DiagramBuilder(0.1)
    b.add("u", Constant(value=1.0))
    b.add("s", NonlinearSystem(sys=system, x0=[4.0], params={"c": 0.25}))
    b.connect("u.y", "s.u")
    b.record("s.y", "s.x")
    res = Simulator(b.build()).run(steps=9)
    x = [4.0, 4.0, 4.0, 3.0, 3.0, 3.0, 2.5, 2.5, 2.5]
    np.testing.assert_allclose(res.row("s.y")[:, 0], np.array(x) + 0.25)


def test_errors_name_the_parameter():
    b = DiagramBuilder(0.1)
    with pytest.raises(DiagramError, match="parameter 'sys'.*expected a control.NonlinearIOSystem"):
        b.add("a", NonlinearSystem(sys=ct.tf([1.0], [1.0, 1.0])))
    with pytest.raises(DiagramError, match="parameter 'params'.*no parameter 'k'; its parameters: g, l"):
        b.add("b", NonlinearSystem(sys=pendulum(), params={"k": 1.0}))
    with pytest.raises(DiagramError, match="parameter 'x0'.*has 3 values but the system has 2"):
        b.add("c", NonlinearSystem(sys=pendulum(), x0=[1, 2, 3]))
    slow = ct.nlsys(lambda t, x, u, p: x, None, inputs=1, states=1, dt=0.25)
    with pytest.raises(DiagramError, match="0.25 s is not a whole number of the block's sample time 0.1 s"):
        b.add("d", NonlinearSystem(sys=slow))
