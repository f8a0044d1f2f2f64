"""The NN C's lockstep rows (``nn_outputs_lanes`` in :mod:`blocks.jung_hsia.compiled.nn`, four rows at a
time, the remainder through the one-row code) do each row's arithmetic exactly as the one-row
code does: a row gives the same bits wherever it sits in the batch.  The lanes are compiled in
where the compiler targets AVX; the tests also build them in by ``-DNN_LANES_ON=1``."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from blocks.core import DivergenceError, Simulator
from blocks.io import load_diagram

DIAGRAMS = Path(__file__).resolve().parents[3] / "diagrams"

# ten rows: two lockstep groups of four and two rows alone; per-row learning rate, momentum,
# the NN's gains and seed all differ, and row 3's learning rate makes it diverge
ETA = [0.06, 0.03, 0.01, 50.0, 0.08, 0.02, 0.05, 0.04, 0.07, 0.015]
ALPHA = [0.9, 0.5, 0.0, 0.9, 0.8, 0.95, 0.7, 0.6, 0.85, 0.3]
K_P = [100, 150, [100, 120, 140], 100, 90, 110, [80, 100, 130], 100, 120, 100]
K_D = [20, [15, 20, 25], 22, 20, 18, 20, 21, [20, 19, 18], 20, 24]
SCALE = [1, [1, 1, 1, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1], 0.5, 1, 0.2, 1, 0.8, 1, 0.3, 1]
SEEDS = [3, 1, 4, 1, 5, 9, 2, 6, 5, 3]


@pytest.fixture(params=["as built", "lanes on"])
def lanes(request, monkeypatch):
    """The engine as $CC builds it, and with the lanes forced in (its own cached library)."""
    if request.param == "lanes on":
        monkeypatch.setenv("CC", (os.environ.get("CC") or "gcc") + " -DNN_LANES_ON=1")
    return request.param


def _per_row(name, values, order):
    return f"{name}={{per_row: {[values[i] for i in order]}}}"


def _run(diagram, overrides, order, steps, engine="compiled"):
    rows = ([_per_row("nn.eta", ETA, order), _per_row("nn.alpha", ALPHA, order),
             _per_row("nn.K_P", K_P, order), _per_row("nn.K_D", K_D, order)])
    if "scaled" in overrides:
        rows.append(_per_row("nn.input_scale", SCALE, order))
    sim = Simulator(load_diagram(DIAGRAMS / f"{diagram}.yaml",
                                 [o for o in overrides if o != "scaled"] + rows),
                    batch=len(order), seed=[SEEDS[i] for i in order], engine=engine)
    assert (sim.plan.engines["nn"] == "compiled") == (engine == "compiled")
    try:
        return sim, sim.run(steps=steps, progress=False)
    except DivergenceError as exc:  # every row diverged: what ran up to then
        return sim, exc.results


@pytest.mark.parametrize("diagram, overrides, steps", [
    ("scheme_b", [], 300),
    ("scheme_b", ["nn.activation=sigmoid", "scaled"], 300),
    ("scheme_b", ["nn.gradient=literal"], 40),  # every row diverges within 0.1 s
    ("scheme_b", ["nn.freeze_after=0.5"], 200),  # then the forward pass only
    ("scheme_c", [], 200),                      # two output blocks (n_out 6)
])
def test_a_row_gives_the_same_bits_wherever_it_sits(lanes, diagram, overrides, steps):
    forward = list(range(10))
    reverse = forward[::-1]  # rows 0, 1, 8, 9 move between a lane and the one-row code
    sim, a = _run(diagram, overrides, forward, steps)
    _, b = _run(diagram, overrides, reverse, steps)
    alone = {i: _run(diagram, overrides, [i], steps)[1] for i in (0, 5, 9)}
    assert len(a) == len(b) and len(a) >= 4
    for name in a.names:
        got = a[name]
        np.testing.assert_array_equal(got, b[name][:, ::-1], err_msg=name)
        for i, one in alone.items():  # alone, a diverging row ends its run
            np.testing.assert_array_equal(got[:len(one), i], one[name][:, 0], err_msg=f"{name}, row {i}")
    if "nn.gradient=literal" not in overrides:
        assert [d["row"] for d in sim.divergences] == [3]
    phi = a["nn.phi_p"]
    assert np.nanmax(np.abs(phi[:, 0] - phi[:, 1])) > 1e-9  # the rows learned differently


def test_lanes_equal_numpy(lanes):
    """The ten rows with the lanes against the numpy engine, to round-off (the engine tests'
    1e-12 of each signal's scale)."""
    _, a = _run("scheme_b", ["scaled"], list(range(10)), 300)
    _, b = _run("scheme_b", ["scaled"], list(range(10)), 300, engine="numpy")
    assert a.names == b.names and len(a) == len(b) == 300
    for name in a.names:
        finite = b[name][np.isfinite(b[name])]  # the frozen row holds its non-finite values
        scale = max(1.0, float(np.abs(finite).max(initial=0.0)))
        np.testing.assert_allclose(a[name], b[name], rtol=0, atol=1e-12 * scale, err_msg=name)


@pytest.mark.parametrize("build", ["-march=x86-64", "-DNN_LANES_ON=0", "-DNN_LANES_ON=1"])
def test_the_build_does_not_change_the_bits(monkeypatch, build):
    """The README's "which numbers are the same on every machine": the C does the same IEEE
    operations however it is built (no contraction into FMA, no reassociation), so a portable
    build, one for this CPU (-march=native, the default), and the NN with or without its lanes
    give the same bits, here Scheme B with ten rows of their own η, α, gains and seed, the
    plant in part-full lockstep groups."""
    if build.startswith("-march") and os.uname().machine != "x86_64":
        pytest.skip("an x86-64 target name")
    from blocks.jung_hsia.compiled.engine import compiled_library

    order = list(range(10))
    _, native = _run("scheme_b", [], order, 400)
    as_built = compiled_library()._name
    monkeypatch.setenv("CC", (os.environ.get("CC") or "gcc") + " " + build)
    _, other = _run("scheme_b", [], order, 400)
    assert compiled_library()._name != as_built  # another library ran
    assert native.names == other.names
    for name in native.names:
        np.testing.assert_array_equal(native[name], other[name], err_msg=f"{build}: {name}")


def test_the_lanes_are_built_in_where_the_compiler_targets_avx():
    """As built (-march=native where the compiler takes it), an AVX machine gets the lanes."""
    import ctypes

    from blocks.codegen.build import compiler, host_tuning
    from blocks.jung_hsia.compiled.engine import compiled_library

    flags, cpu = host_tuning(tuple(compiler()))
    if not flags:
        pytest.skip("this compiler does not build for the host CPU")
    avx = "-mavx" in cpu or "+avx" in cpu  # -march=native on an AVX machine (gcc; clang)
    assert ctypes.c_int.in_dll(compiled_library(), "nn_lanes_on").value == int(avx)
