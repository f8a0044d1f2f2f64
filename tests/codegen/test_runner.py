"""The compiled engine's native tick runner computes, records and reports bit for bit what the
Python loop does with the same kernels, and falls back to it cleanly."""
from __future__ import annotations

import ctypes
import signal
from pathlib import Path

import numpy as np
import pytest

from blocks.codegen import build, runner
from blocks.core import DiagramBuilder, DivergenceError, Simulator
from blocks.core.params import PerRow
from blocks.io import load_diagram
from blocks.library import (Constant, Demux, Differencer, Gain, Integrator, Mux, Saturation, Sum,
                            UnitDelay)

ROOT = Path(__file__).resolve().parents[2]
DIAGRAMS = ROOT / "diagrams"
LOOP = ROOT / "tests" / "diagrams" / "first_order_loop.yaml"  # library blocks only, runs native


def _outcome(sim, steps):
    """(results, divergence message or None, tick reached, final arena) of a run."""
    try:
        res, error = sim.run(steps=steps, progress=False), None
    except DivergenceError as exc:
        res, error = exc.results, str(exc)
    return res, error, sim.k, sim.arena.copy()


def _both(diagram, steps, **kw):
    """The same run through the runner and through the Python loop."""
    native = Simulator(diagram, engine="compiled", **kw)
    assert native.meta["tick_loop"] == "native"  # the runner did run
    python = Simulator(diagram, engine="compiled", **kw)
    python._backend = None
    return _outcome(native, steps), _outcome(python, steps)


def _assert_identical(a, b):
    (ra, ea, ka, arena_a), (rb, eb, kb, arena_b) = a, b
    assert (ea, ka, len(ra)) == (eb, kb, len(rb))
    # repr: a diverged row's value may be NaN, which equals nothing
    assert repr({**ra.meta, "created": None}) == repr({**rb.meta, "created": None})
    for name in rb.names:
        np.testing.assert_array_equal(ra[name], rb[name], err_msg=name)
    np.testing.assert_array_equal(arena_a, arena_b)


@pytest.mark.study  # the paper's diagrams
@pytest.mark.parametrize("name, steps, overrides, batch", [
    ("scheme_b", 1600, [], 1),
    ("ct_only", 1600, [], 1),
    ("scheme_a", 1600, [], 1),
    ("scheme_c", 1600, [], 1),             # leaves its limit (|e_p.y| > 2) at t = 5.075 s
    ("scheme_c_direct", 400, [], 1),
    # row 1 diverges (NaN) and is frozen, row 0 runs on past it
    ("scheme_b", 400, ["nn.eta={per_row: [0.06, 50.0]}"], 2),
    # row 0 leaves the limit at 5.075 s and is frozen; row 1 does not learn and runs on
    ("scheme_c", 1100, ["nn.eta={per_row: [0.05, 0.0]}"], 2),
])
def test_runner_equals_the_python_loop(name, steps, overrides, batch):
    diagram = load_diagram(DIAGRAMS / f"{name}.yaml", overrides)
    native, python = _both(diagram, steps, batch=batch, seed=list(range(batch)))
    _assert_identical(native, python)
    if overrides:
        assert len(native[0].meta["diverged_rows"]) == 1 and native[1] is None


@pytest.mark.study
def test_the_paper_case_diverges_at_its_limit_alike():
    # the tick is that of a chaotic run: the Python loop's, not a number written here
    (res, error, k, _), (_, python_error, python_k, _) = _both(
        load_diagram(DIAGRAMS / "scheme_c.yaml"), 1100)
    assert error is not None and "e_p.y" in error and "exceeds its limit 2" in error
    assert (error, k) == (python_error, python_k) and len(res) == k < 1100


_SHAPE = np.array([1.0, 0.5, -1.0])  # of the oscillator's three elements


def _oscillator(b, v0, x0=None, every=1, omega=4 * np.pi):
    """Library blocks that oscillate, a source the runner runs natively: x' = v, v' = −ω² x
    (ω in rad/s, symplectic Euler: osc_v forward, osc_x backward), three elements
    started at x0·(1, 0.5, −1) and v0·(1, 0.5, −1) per row. Position, velocity and
    acceleration are osc_x.y, osc_v.y and osc_a.y."""
    x0 = [0.0] * len(v0) if x0 is None else x0
    b.add("osc_x", Integrator(method="backward", initial=PerRow([a * _SHAPE for a in x0]), width=3, every=every))
    b.add("osc_v", Integrator(initial=PerRow([a * _SHAPE for a in v0]), width=3, every=every))
    b.add("osc_a", Gain(K=-omega ** 2, every=every))
    for src, dst in (("osc_v.y", "osc_x.u"), ("osc_x.y", "osc_a.u"), ("osc_a.y", "osc_v.u")):
        b.connect(src, dst)


def _library_diagram(v0, x0=None, limits=()):
    """Sum with general signs, UnitDelay, Differencer and an oscillator per distinct start
    (``v0``, ``x0``: see _oscillator), at three rates (six phases); ``limits``: (signal,
    bound) pairs."""
    b = DiagramBuilder(0.01)
    _oscillator(b, v0, x0, every=2)
    b.add("s", Sum(signs="-+-"))
    b.add("delay", UnitDelay(every=3))
    b.add("diff", Differencer())
    for src, dst in (("osc_x.y", "s.u1"), ("osc_v.y", "s.u2"), ("osc_a.y", "s.u3"),
                     ("s.y", "delay.u"), ("delay.y", "diff.u")):
        b.connect(src, dst)
    b.record("osc_x.y", "s.y", "delay.y", "diff.y")
    for signal_name, bound in limits:
        b.limit(signal_name, bound)
    return b.build()


def test_library_kernels_per_row_paths_and_reset():
    diagram = _library_diagram([3.0, 2.0, 3.0])
    native, python = _both(diagram, 120, batch=3)
    _assert_identical(native, python)
    y = native[0]["diff.y"]
    assert np.abs(y[:, 0] - y[:, 1]).max() > 1e-3 and np.array_equal(y[:, 0], y[:, 2])
    sim = Simulator(diagram, engine="compiled", batch=3)
    sim.run(steps=50, progress=False)
    sim.reset()
    for _ in range(4):  # step by step from a reset: the same ticks
        sim.step(30)
    again = sim.results()
    for name in again.names:
        np.testing.assert_array_equal(again[name], native[0][name])


@pytest.mark.parametrize("pattern", [[200], [7, 1, 13, 179], [50, "reset", 3, 200]])
def test_rows_frozen_at_different_ticks_by_two_limits(pattern):
    """Two limits freeze row 1 at tick 0 (s.y), row 2 at tick 3 (diff.y) and row 0 at tick 10
    (s.y), so the row copied over the frozen ones changes from 0 to 3 inside a C call; the
    step patterns cut the calls anywhere and reset in between. Rows 0, 1 and 3 start moving:
    their |s.y| rises from v0 to 12.75·v0 at tick 12 (row 1's 30 is over 28 at once, row 0's
    2.4 from tick 10 on), their |diff.y| stays under 636·v0; row 2 starts displaced: its
    delayed s.y jumps to 157·0.17 at tick 3, a difference of 2667 over one tick."""
    diagram = _library_diagram([2.4, 30.0, 0.0, 1.0], [0.0, 0.0, 0.17, 0.0], [("diff.y", 2000.0), ("s.y", 28.0)])

    def run(native):
        sim = Simulator(diagram, engine="compiled", batch=4)
        if not native:
            sim._backend = None
        assert isinstance(sim._backend, runner.TickRunner) == native
        for steps in pattern:
            if steps == "reset":
                sim.reset()
            else:
                sim.step(steps)
        return sim

    native, python = run(True), run(False)
    frozen = [(d["row"], d["tick"], d["signal"]) for d in native.results().meta["diverged_rows"]]
    assert frozen == [(1, 0, "s.y"), (2, 3, "diff.y"), (0, 10, "s.y")]
    assert native._parked[1] == 3
    _assert_identical((native.results(), None, native.k, native.arena.copy()),
                      (python.results(), None, python.k, python.arena.copy()))


class _CountedCalls:
    """The runner's library with its runner_ticks calls counted: (k0, k1) of each."""

    def __init__(self, lib):
        self._lib, self.calls = lib, []

    def runner_ticks(self, job, k0, k1, record):
        self.calls.append((k0, k1))
        return self._lib.runner_ticks(job, k0, k1, record)


@pytest.mark.parametrize("batch", [1, 40])
def test_a_call_is_a_few_thousand_row_ticks(batch):
    """A C call runs at most 1024 ticks and 8192 row-ticks, and not much fewer: 5000 ticks
    at batch 1 take five calls, at batch 40 a few dozen of one length (the last shorter)."""
    diagram = _library_diagram([3.0, 2.0] * (batch // 2) or [3.0])
    sim = Simulator(diagram, engine="compiled", batch=batch)
    sim._backend._lib = counted = _CountedCalls(sim._backend._lib)
    sim.run(steps=5000, progress=False)
    calls = counted.calls
    assert [k0 for k0, _ in calls] == [0] + [k1 for _, k1 in calls[:-1]] and calls[-1][1] == 5000
    ticks = [k1 - k0 for k0, k1 in calls]
    assert len(set(ticks[:-1])) == 1 and 0 < ticks[-1] <= ticks[0]
    assert ticks[0] <= 1024 and ticks[0] * batch <= 8192
    assert ticks[0] == 1024 or ticks[0] * batch > 8192 - batch  # as long as those allow
    python = Simulator(diagram, engine="compiled", batch=batch)
    python._backend = None
    _assert_identical((sim.results(), None, sim.k, sim.arena.copy()),
                      _outcome(python, 5000))


def _more_library_diagram(batch, limit=None):
    """Mux, scalar Gains (one per row and one for all), Saturation with per-row bounds, Demux
    and an Integrator of each method (per-row initial values), on an oscillator of another
    amplitude per row; the bounds clip both ways, and ``limit`` on the forward integral can
    freeze rows."""
    b = DiagramBuilder(0.01)
    _oscillator(b, [3.0, 2.0, 1.0, 2.4][:batch])
    b.add("mux", Mux(widths=[3, 3]))
    b.add("k", Gain(K=PerRow([2.0, -3.0, 0.5, 7.0][:batch])))
    b.add("sat", Saturation(lower=PerRow([[-1.5, -2, -0.5, -3, -1, -1], -1.0, -4.0, -2.5][:batch]),
                            upper=PerRow([1.0, [2, 0.5, 3, 1, 2, 1], 4.0, 2.5][:batch])))
    b.add("demux", Demux(widths=[2, 4]))
    b.add("fwd", Integrator(initial=PerRow([[1.0, -1.0], 0.5, 0.25, -2.0][:batch])))
    b.add("bwd", Integrator(method="backward", initial=3.0))
    b.add("trap", Integrator(method="trapezoidal", every=2,
                             initial=PerRow([[1, 2, 3, 4], 0.0, -1.0, 5.0][:batch])))
    b.add("g", Gain(K=-2.5))
    for src, dst in (("osc_v.y", "mux.u1"), ("osc_x.y", "mux.u2"), ("mux.y", "k.u"),
                     ("k.y", "sat.u"), ("sat.y", "demux.u"), ("demux.y1", "fwd.u"),
                     ("demux.y2", "bwd.u"), ("demux.y2", "trap.u"), ("trap.y", "g.u")):
        b.connect(src, dst)
    b.record("k.y", "sat.y", "demux.y1", "fwd.y", "bwd.y", "trap.y", "g.y")
    if limit is not None:
        b.limit("fwd.y", limit)
    return b.build()


@pytest.mark.parametrize("batch, limit", [(1, None), (3, None), (4, 2.2)])
def test_mux_gain_saturation_demux_integrators_run_native_alike(batch, limit):
    diagram = _more_library_diagram(batch, limit)
    native, python = _both(diagram, 300, batch=batch)
    _assert_identical(native, python)
    res = native[0]
    k, sat = res["k.y"], res["sat.y"]
    assert np.any(sat < k) and np.any(sat > k) and np.any(sat == k)  # clipped both ways
    if batch > 1:  # each row with its own gain and bounds
        assert not np.array_equal(sat[:, 0], sat[:, 1])
    if limit is not None:  # rows frozen by the limit on the way, the others ran on
        assert 0 < len(res.meta["diverged_rows"]) < batch and native[1] is None


def test_a_zero_bound_or_a_matrix_gain_keeps_the_python_loop():
    """np.clip's zero of either sign (see Saturation.tick_ops) and a matrix product's
    summation order are numpy's own: those diagrams stay on the Python loop."""
    def runner_of(block):
        b = DiagramBuilder(0.01)
        b.add("c", Constant(value=[0.5, -2.0, 1.5]))
        b.add("x", block)
        b.connect("c.y", "x.u")
        return Simulator(b.build(), engine="compiled").meta["tick_loop"] == "native"

    assert runner_of(Saturation(lower=-1.0, upper=1.0))
    assert not runner_of(Saturation(lower=0.0, upper=1.0))
    assert not runner_of(Saturation(lower=[-1, -1, -1], upper=[1, -0.0, 1]))
    assert runner_of(Gain(K=2.0))
    assert not runner_of(Gain(K=np.eye(3)))


def test_saturation_kernel_matches_np_clip_on_special_values():
    """NaN, ±inf and ±0 inputs with nonzero bounds, scalar and per-row, on arena views."""
    from blocks.codegen.native_kernels import saturation_kernel

    rng = np.random.default_rng(3)
    special = [np.nan, np.inf, -np.inf, 0.0, -0.0, 1.0, -1.0, 2.0, -2.0, 0.5]
    for lower, upper in ((-1.0, 1.0), (np.array([[-2.0], [-1.0]]), np.array([[1.0], [2.0]])),
                         (np.array([-1.0, -0.5, -2.0]), np.array([1.0, 2.0, 0.5]))):
        arena = np.zeros((2, 8))
        u, y, expected = arena[:, 1:4], arena[:, 4:7], np.empty((2, 3))
        u[...] = rng.choice(special, size=u.shape)
        np.clip(u, *np.broadcast_arrays(lower, upper), out=expected)
        kernel = saturation_kernel(y, u, *np.broadcast_arrays(lower, upper))
        ctypes.CFUNCTYPE(None, ctypes.c_void_p)(kernel.address)(kernel.job)
        assert y.tobytes() == np.ascontiguousarray(expected).tobytes()


def test_a_sweep_chunk_with_its_metric_blocks_runs_native():
    from blocks import catalog
    from blocks.io.spec import build_diagram
    from blocks.sweep import make_plan, metrics
    from blocks.sweep.axes import parse_grid_option

    plan = make_plan(LOOP, engine="compiled", chunk_size=3, grid=[parse_grid_option("k.K=2.0,5.0,300.0")])
    spec, rows, seed = plan.chunk_spec(plan.chunks[0])
    diagram = build_diagram(spec, metrics.registry_with_metrics(catalog.registry()))
    native, python = _both(diagram, 50, batch=rows, seed=seed)
    _assert_identical(native, python)
    assert [d["row"] for d in native[0].meta["diverged_rows"]] == [2]
    sim = Simulator(diagram, engine="compiled", batch=rows, seed=seed)
    sim.run(steps=50, progress=False)
    # the window is the run's second half (duration 2 s): nothing summed before 1 s
    assert np.all(sim.signal("sweep_metric_E.total")[:2] == 0.0)
    sim.step(150)
    e = sim.signal("sweep_metric_E_diff.y")[:2]
    np.testing.assert_array_equal(sim.signal("sweep_metric_E.last")[:2, 0], e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1])
    values = metrics.read(sim, plan.metrics)
    assert np.all(values["E"][:2] > 0) and np.all(np.isfinite(values["final_error"][:2]))


@pytest.mark.study  # the NN's freeze_after
def test_a_non_native_callable_keeps_the_python_loop():
    # with freeze_after the NN's outputs depend on t and stay a method
    diagram = load_diagram(DIAGRAMS / "scheme_b.yaml", ["nn.freeze_after=0.5"])
    assert Simulator(diagram, engine="compiled").meta["tick_loop"] != "native"
    assert Simulator(load_diagram(DIAGRAMS / "scheme_b.yaml"), engine="numpy").meta["tick_loop"] != "native"


class _CtrlCOnCall:
    """The runner's library with a real SIGINT (the default handler: KeyboardInterrupt) raised
    on its ``at``-th runner_ticks call, ``when`` "before" or "after" the C ran its ticks; the
    latter is what a Ctrl-C during the C call gives, since Python sees it when the call returns."""

    def __init__(self, lib, at, when):
        self._lib, self.at, self.when, self.calls = lib, at, when, 0

    def runner_ticks(self, job, k0, k1, record):
        self.calls += 1
        if self.calls == self.at and self.when == "before":
            signal.raise_signal(signal.SIGINT)
        done = self._lib.runner_ticks(job, k0, k1, record)
        if self.calls == self.at and self.when == "after":
            signal.raise_signal(signal.SIGINT)
        return done


@pytest.mark.parametrize("when, calls_kept", [("before", 2), ("after", 3)])
def test_ctrl_c_leaves_clock_and_record_in_step(when, calls_kept):
    """Ctrl-C on the third C call of a long run (a chunk of 1024 ticks each at batch 1), where
    the test decides, not a timer: the run ends with the ticks the C did, and goes on from there as
    if it had not been interrupted."""
    diagram = load_diagram(LOOP)
    sim = Simulator(diagram, engine="compiled")
    sim._backend._lib = ctrl_c = _CtrlCOnCall(sim._backend._lib, 3, when)
    ticks_kept = calls_kept * sim._backend.chunk
    # Python's own handler, as under an interactive shell (a background job starts with
    # SIGINT ignored, and Python then keeps it so)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.run(steps=100_000, progress=False)
    finally:
        signal.signal(signal.SIGINT, before)
    assert ctrl_c.calls == 3 and sim.k == ticks_kept and len(sim.results()) == ticks_kept
    sim.step(7)
    reference = Simulator(diagram, engine="compiled").run(steps=ticks_kept + 7, progress=False)
    for name in reference.names:
        np.testing.assert_array_equal(sim.results()[name], reference[name], err_msg=name)


@pytest.mark.study  # the plant's compiled kernels run on without the runner
def test_runner_build_failure_falls_back_with_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path))
    monkeypatch.setattr(runner, "_RUNNER_C", "int broken(void) { return }\n")
    monkeypatch.setattr(build, "_noticed", set())
    try:
        diagram = load_diagram(DIAGRAMS / "ct_only.yaml")
        sim = Simulator(diagram, engine="compiled")
        assert sim.meta["tick_loop"] != "native" and sim.plan.engines.get("plant") == "compiled"
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "blocks_runner" in err
        assert "compiled tick runner unavailable, running the compiled kernels" in err
        fallback = sim.run(steps=50, progress=False)
        again = runner.native_loop(sim.plan, sim.arena, sim._recorder)  # no second notice
        assert again is None and capsys.readouterr().err == ""
    finally:
        monkeypatch.undo()
    native = Simulator(diagram, engine="compiled")
    assert native.meta["tick_loop"] == "native"
    reference = native.run(steps=50, progress=False)
    for name in reference.names:
        np.testing.assert_array_equal(fallback[name], reference[name])


def test_a_native_kernel_bug_is_not_swallowed(monkeypatch):
    def broken(self, ctx):
        raise ValueError("a bug in a native kernel")

    monkeypatch.setattr(Sum, "tick_ops", broken)
    with pytest.raises(ValueError, match="a bug in a native kernel"):
        Simulator(load_diagram(LOOP), engine="compiled")


def test_without_a_compiler_the_runner_is_not_used(monkeypatch, tmp_path, capsys):
    diagram = load_diagram(LOOP)
    assert Simulator(diagram, engine="compiled").meta["tick_loop"] == "native"  # with a compiler
    monkeypatch.setenv("CC", "false")
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path))
    monkeypatch.setattr(build, "_noticed", set())
    sim = Simulator(diagram, engine="compiled")
    assert sim.meta["tick_loop"] != "native" and sim.meta["engine"] == "numpy"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "compiled engine unavailable, using numpy" in err
    assert "with 'false' failed: exit status 1, no message" in err  # the compiler said nothing
    fallback = sim.run(steps=20, progress=False)
    reference = Simulator(diagram, engine="numpy").run(steps=20, progress=False)
    assert len(fallback) == 20
    for name in reference.names:
        np.testing.assert_array_equal(fallback[name], reference[name], err_msg=name)
