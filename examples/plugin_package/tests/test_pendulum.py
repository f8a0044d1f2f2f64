"""The plugin's Pendulum (the user's control.nlsys as a registered block type) under a discrete
PD law, against scipy's solve_ivp run interval by interval with the law's torque held over each
of its samples: from Python, per batch row, and from the example YAML file."""
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import blocks_ema
from blocks import load_diagram, simulate
from blocks.core import DiagramBuilder, DiagramError
from blocks.library import Constant, Gain, Sum

HERE = Path(__file__).resolve().parents[1]
TIGHT = {"method": "DOP853", "rtol": 1e-10, "atol": 1e-12}
REF, X0 = np.array([0.5, 0.0]), np.array([1.0, 0.0])


def reference(n: int, T: float, every: int, K, mass=1.0, length=0.5, damping=0.1, gravity=9.81):
    """θ, ω at ticks 0..n−1: m·l²·θ̈ = τ − c·θ̇ − m·g·l·sin θ, with τ = K·(ref − x) computed at
    every ``every``-th tick and held until the next one, integrated one tick at a time."""
    def rates(t, x, tau):
        return [x[1], (tau - damping * x[1] - mass * gravity * length * np.sin(x[0]))
                / (mass * length ** 2)]

    x, tau, states = X0.copy(), 0.0, []
    for k in range(n):
        states.append(x)
        if k % every == 0:
            tau = (np.asarray(K) @ (REF - x)).item()
        x = solve_ivp(rates, (k * T, (k + 1) * T), x, args=(tau,), method="DOP853",
                      rtol=1e-12, atol=1e-14).y[:, -1]
    return np.array(states)


def pd_loop(plant, T=0.01, every=5, K=((8.0, 1.5),), duration=1.0, batch=1):
    b = DiagramBuilder(T, name="pd", duration=duration, batch=batch, solver=TIGHT)
    b.add("ref", Constant(value=REF.tolist()))
    b.add("err", Sum(signs="+-"))
    b.add("pd", Gain(K=[list(row) for row in K], every=every))
    b.add("plant", plant)
    for src, dst in (("ref.y", "err.u1"), ("plant.y", "err.u2"), ("err.y", "pd.u"),
                     ("pd.y", "plant.u")):
        b.connect(src, dst)
    b.record("plant.y")
    return simulate(b.build())


# every ≥ 2: a Gain at every tick reading the live pendulum would be live itself, a continuous
# law (README, "Hybrid diagrams: continuous states between ticks"), not a sampled one
@pytest.mark.parametrize("every", [2, 5])
def test_the_pendulum_under_a_held_pd_law_is_interval_by_interval_solve_ivp(every):
    res = pd_loop(blocks_ema.Pendulum(x0=X0.tolist(), mass=2.0, damping=0.3), every=every)
    expected = reference(len(res), 0.01, every, [[8.0, 1.5]], mass=2.0, damping=0.3)
    np.testing.assert_allclose(res.row("plant.y"), expected, atol=1e-8)
    assert abs(expected[-1, 0] - X0[0]) > 0.3  # the law moved it: the comparison means something


def test_one_length_per_batch_row_is_each_rows_own_pendulum():
    lengths = [0.4, 1.2]
    res = pd_loop(blocks_ema.Pendulum(x0=X0.tolist(), length={"per_row": lengths}), batch=2)
    for row, length in enumerate(lengths):
        np.testing.assert_allclose(res.row("plant.y", row),
                                   reference(len(res), 0.01, 5, [[8.0, 1.5]], length=length),
                                   atol=1e-8)
    assert not np.allclose(res.row("plant.y", 0), res.row("plant.y", 1))


def test_the_example_diagram_names_the_type_and_sets_its_length():
    res = simulate(load_diagram(HERE / "pendulum.yaml", ["length=0.8"]))
    assert len(res) == 300
    np.testing.assert_allclose(res.row("plant.y"), reference(300, 0.01, 5, [[8.0, 1.5]], length=0.8),
                               atol=1e-8)


def test_the_system_is_the_users_nlsys_and_stays_fixed():
    import control

    assert isinstance(blocks_ema.pendulum_system(), control.NonlinearIOSystem)
    b = DiagramBuilder(0.01)
    with pytest.raises(DiagramError, match="'sys'.*fixed for Pendulum"):
        b.add("p", blocks_ema.Pendulum(sys=blocks_ema.pendulum_system(length=2.0)))
    with pytest.raises(DiagramError, match="'length'.*must be positive"):
        b.add("q", blocks_ema.Pendulum(length=0.0))
