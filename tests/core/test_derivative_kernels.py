"""The fast paths of a hybrid run's right-hand side (blocks.core.rhs) against the blocks' own
methods: derivative and output kernels write bit for bit what ``derivatives`` and ``outputs``
write, on random states and inputs; a whole run with every fast path taken away gives the
same numbers; a failing kernel is named as a failing method is."""
import sys
from pathlib import Path
from types import SimpleNamespace

import control as ct
import numpy as np
import pytest

from blocks.core import DiagramBuilder, SimulationError, Simulator, engines
from blocks.library import Constant, LTISystem, Mux, NonlinearSystem, Sine
from blocks.library.lti import LTISystem as _LTI
from blocks.library.math import Demux
from blocks.library.nlsys import NonlinearSystem as _NL

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
import mrac  # noqa: E402


def column_law(t, x, u, params):  # a column array, as some python-control models return
    return np.array([[x[1]], [-params["k"] * np.sin(x[0]) + u[0] - 0.1 * x[1]]])


def two_outputs(t, x, u, params):
    return [x[0] + u[1], x[1] * u[0]]


def pendulum_diagram(batch: int):
    sys_ = ct.nlsys(column_law, two_outputs, inputs=2, outputs=2, states=2, params={"k": 9.0},
                    dt=0)
    b = DiagramBuilder(0.05, solver={"method": "RK45"}, batch=batch)
    b.add("u", Sine(frequency=0.7, amplitude=[1.0, 0.5]))
    b.add("p", NonlinearSystem(sys=sys_, x0={"per_row": [[0.1 * r, -0.2] for r in range(batch)]},
                               params={"k": {"per_row": [9.0 + r for r in range(batch)]}}))
    b.add("lti", LTISystem(A=[[0.0, 1.0], [-4.0, -0.4]], B=[[0.0, 1.0], [1.0, 0.5]],
                           C=[[1.0, 0.0], [0.3, 1.0]], D=[[0.0, 0.2], [0.0, 0.0]],
                           method="continuous"))
    b.connect("u.y", "p.u")
    b.connect("p.y", "lti.u")
    b.record("p.y", "p.x", "lti.y", "lti.x")
    return b.build()


def _dx(sim, bname):
    """A fresh derivative buffer for block bname's continuous states, as the solver passes it."""
    blk = sim.diagram.blocks[bname]
    return SimpleNamespace(**{s: np.full((sim.batch, sim.diagram.widths[f"{bname}.{s}"]), np.nan)
                              for s in blk.continuous_states})


def _call(kernels, t):
    if isinstance(kernels, engines.AtTime):
        kernels.fn(t)
    else:
        for k in kernels:
            k()


@pytest.mark.parametrize("batch", [1, 3])
def test_kernels_write_what_the_methods_write(batch):
    sim = Simulator(pendulum_diagram(batch))
    rng = np.random.default_rng(batch)
    sim.arena[...] = rng.standard_normal(sim.arena.shape)
    for bname in ("p", "lti"):
        blk, ctx = sim.diagram.blocks[bname], sim.contexts[bname]
        fast, slow = _dx(sim, bname), _dx(sim, bname)
        for s in blk.continuous_states:  # the solver zeroes its buffer before the calls
            getattr(fast, s)[...] = 0.0
            getattr(slow, s)[...] = 0.0
        _call(blk.derivative_kernels(ctx, fast), 0.3)
        blk.derivatives(0.3, ctx, slow)
        for s in blk.continuous_states:
            np.testing.assert_array_equal(getattr(fast, s), getattr(slow, s))
            assert np.isfinite(getattr(fast, s)).all()
        outputs, _ = blk.kernels(ctx)
        if outputs is None:  # LTISystem with D != 0 runs its method
            assert bname == "lti"
            continue
        y = {p: sim.view(f"{bname}.{p}") for p in blk.output_ports}
        blk.outputs(0.3, ctx)
        by_method = {p: v.copy() for p, v in y.items()}
        for v in y.values():
            v[...] = np.nan
        _call(outputs, 0.3)
        for p, v in y.items():
            np.testing.assert_array_equal(v, by_method[p])


def test_mux_and_demux_kernels_copy_what_their_outputs_copy():
    b = DiagramBuilder(0.1, batch=2)
    b.add("a", Sine(frequency=1.0, amplitude=[1.0, 2.0]))
    b.add("c", Constant(value=3.0))
    b.add("m", Mux(widths=[2, 1]))
    b.add("d", Demux(widths=[1, 2]))
    b.connect("a.y", "m.u1")
    b.connect("c.y", "m.u2")
    b.connect("m.y", "d.u")
    b.record("m.y", "d.y1", "d.y2")
    sim = Simulator(b.build())
    sim.arena[...] = np.random.default_rng(0).standard_normal(sim.arena.shape)
    for bname, ports in (("m", ["y"]), ("d", ["y1", "y2"])):
        blk, ctx = sim.diagram.blocks[bname], sim.contexts[bname]
        blk.outputs(0.0, ctx)
        expected = [sim.view(f"{bname}.{p}").copy() for p in ports]
        for p in ports:
            sim.view(f"{bname}.{p}")[...] = 0.0
        kernels, _ = blk.kernels(ctx)
        assert len(kernels) == len(blk.tick_ops(ctx)[0])  # one C operation per kernel
        for k in kernels:
            k()
        for p, e in zip(ports, expected):
            np.testing.assert_array_equal(sim.view(f"{bname}.{p}"), e)


@pytest.mark.parametrize("make", [lambda: mrac.diagram(0.1, {"method": "RK45"}),
                                  lambda: mrac.diagram(0.1, {"method": "rk4", "substeps": 2},
                                                       reference="sine"),
                                  lambda: pendulum_diagram(3)])
def test_a_run_without_the_fast_paths_gives_the_same_numbers(make, monkeypatch):
    fast = Simulator(make()).run(steps=40)
    for cls in (_LTI, _NL, Mux, Demux):
        monkeypatch.setattr(cls, "derivative_kernels", lambda self, ctx, dx: None)
        monkeypatch.setattr(cls, "kernels", lambda self, ctx: (None, None))
    slow = Simulator(make()).run(steps=40)
    assert fast.names == slow.names
    for name in fast.names:
        np.testing.assert_array_equal(fast[name], slow[name])


def test_a_failing_derivative_kernel_is_named_with_its_time():
    def law(t, x, u, params):
        if t > 0.25:
            raise ValueError("law broke")
        return [-x[0] + u[0]]

    b = DiagramBuilder(0.1, solver={"method": "rk4"})
    b.add("c", Constant(value=1.0))
    b.add("f", NonlinearSystem(sys=ct.nlsys(law, None, inputs=1, outputs=1, states=1, dt=0)))
    b.connect("c.y", "f.u")
    b.record("f.y")
    with pytest.raises(SimulationError, match=r"block 'f' failed at t = 0\.3 s while "
                                              r"integrating.*derivatives\(\) raised.*law broke"):
        Simulator(b.build()).run(steps=5)


@pytest.mark.parametrize("make, names", [(lambda: pendulum_diagram(1), ("p", "lti")),
                                         (lambda: pendulum_diagram(3), ("p", "lti")),
                                         (lambda: mrac.diagram(0.1, {"method": "RK45"}),
                                          ("plant", "model", "control"))])
def test_kernels_write_every_element_of_an_unzeroed_buffer(make, names):
    """The compiled right-hand side zeroes its buffer only before blocks' methods: a kernel
    must write every element, whatever the buffer held (here NaN), bit for bit as the method
    writes into a zeroed one."""
    sim = Simulator(make())
    sim.arena[...] = np.random.default_rng(7).standard_normal(sim.arena.shape)
    for bname in names:
        blk, ctx = sim.diagram.blocks[bname], sim.contexts[bname]
        fast, slow = _dx(sim, bname), _dx(sim, bname)
        for s in blk.continuous_states:
            getattr(slow, s)[...] = 0.0
        _call(blk.derivative_kernels(ctx, fast), 0.3)
        blk.derivatives(0.3, ctx, slow)
        for s in blk.continuous_states:
            assert getattr(fast, s).tobytes() == getattr(slow, s).tobytes()


def test_a_scalar_lti_derivative_has_the_methods_bits_on_special_values():
    """The one-state one-input one-row path (Python floats) against the method (numpy dot and
    add) on signed zeros, infinities, NaN, subnormals and the extremes."""
    sim = Simulator(mrac.diagram(0.1, {"method": "RK45"}))
    blk, ctx = sim.diagram.blocks["plant"], sim.contexts["plant"]
    fast, slow = _dx(sim, "plant"), _dx(sim, "plant")
    (kernel,) = blk.derivative_kernels(ctx, fast)
    special = [0.0, -0.0, 1.0, -3.5, np.inf, -np.inf, np.nan, 5e-324, -5e-324, 1.7e308, -2.2e-308]
    with np.errstate(all="ignore"):
        for x in special:
            for u in special:
                sim.view("plant.x")[...], sim.view("control.y")[...] = x, u  # u: control.y
                kernel()
                blk.derivatives(0.0, ctx, slow)
                assert fast.x.tobytes() == slow.x.tobytes(), (x, u)


def test_a_failing_live_output_is_named_inside_the_integration():
    """The compiled right-hand side names the block whose call raised (not the first live
    one): here the controller, third of the live calls, while the solver evaluates t = 0.25."""
    def out(t, x, u, params):
        if 0.22 < t < 0.28:  # only inside the integration from 0.2 to 0.3 s
            raise ValueError("output broke")
        return [x[0] - u[0]]

    b = DiagramBuilder(0.1, solver={"method": "RK45"})
    b.add("c", Constant(value=1.0))
    b.add("plant", LTISystem(A=-1.0, B=1.0, C=1.0, method="continuous"))
    b.add("f", NonlinearSystem(sys=ct.nlsys(lambda t, x, u, p: [-x[0]], out, inputs=1,
                                            outputs=1, states=1, dt=0)))
    b.connect("c.y", "plant.u")
    b.connect("plant.y", "f.u")
    b.record("f.y")
    with pytest.raises(SimulationError, match=r"block 'f' failed at t = 0\.2\d* s while "
                                              r"integrating.*outputs\(\) raised.*output broke"):
        Simulator(b.build()).run(steps=5)
