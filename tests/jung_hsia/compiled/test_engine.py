"""The compiled engine equals the numpy reference over whole runs, and falls back cleanly."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blocks.codegen import build
from blocks.jung_hsia.compiled import engine
from blocks.jung_hsia.compiled.batch import LANES
from blocks.codegen.build import build_library, cache_dir
from blocks.core import DiagramBuilder, DiagramError, DivergenceError, Simulator
from blocks.io import load_diagram
from blocks.library import Constant

ROOT = Path(__file__).resolve().parents[3]
DIAGRAMS = ROOT / "diagrams"
TOL = 1e-12


def _run(name, engine_name, steps=None, batch=1, seed=0):
    diagram = load_diagram(DIAGRAMS / f"{name}.yaml")
    sim = Simulator(diagram, engine=engine_name, batch=batch, seed=seed)
    n = round(diagram.spec.duration / diagram.T) if steps is None else steps
    return sim, sim.run(steps=n, progress=False)


def _first(results, n):
    """The first n ticks of a Results, as a Results."""
    from blocks.core.results import Results
    return Results(results.t[:n], {k: results[k][:n] for k in results.names}, dict(results.meta))


def _assert_same_run(a, b):
    assert a.names == b.names and len(a) == len(b)
    for name in a.names:
        finite = b[name][np.isfinite(b[name])]  # a frozen row may hold its non-finite values
        scale = max(1.0, float(np.abs(finite).max(initial=0.0)))
        np.testing.assert_allclose(a[name], b[name], rtol=0, atol=TOL * scale, err_msg=name)


@pytest.mark.parametrize("name, steps", [
    pytest.param("ct_only", None, marks=pytest.mark.slow),
    pytest.param("scheme_a", None, marks=pytest.mark.slow),
    pytest.param("scheme_b", None, marks=pytest.mark.slow),
    ("scheme_c", 200)])  # C is chaotic: its first second
def test_compiled_equals_numpy_over_a_run(name, steps):
    sim, compiled = _run(name, "compiled", steps)
    for block in ("plant", "ct", "wrist"):  # the C did run
        assert sim.plan.engines.get(block) == "compiled", block
    if "nn" in sim.contexts:
        assert sim.plan.engines["nn"] == "compiled"
    _, reference = _run(name, "numpy", steps)
    assert len(compiled) == (steps or 1600)
    _assert_same_run(compiled, reference)


def test_batched_rows_equal_numpy():
    _, compiled = _run("scheme_b", "compiled", steps=300, batch=3, seed=[0, 1, 2])
    _, reference = _run("scheme_b", "numpy", steps=300, batch=3, seed=[0, 1, 2])
    _assert_same_run(compiled, reference)
    assert np.abs(compiled["plant.q"][:, 0] - compiled["plant.q"][:, 1]).max() > 1e-6  # rows differ


@pytest.mark.parametrize("overrides", [
    ["nn.activation=sigmoid", "nn.eta=0.02"],
    ["nn.gradient=literal"],
    ["nn.input_scale=[1, 1, 1, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1]", "nn.freeze_after=0.5"],
    ["nn.train=false", "nn.hidden=3"],
    ["nn.hidden=100", "nn.eta=0.0005"],  # more hidden units than the C's buffers once held (64)
])
def test_compiled_nn_variants_equal_numpy(overrides):
    runs, diverged = {}, {}
    for eng in ("compiled", "numpy"):
        sim = Simulator(load_diagram(DIAGRAMS / "scheme_b.yaml", overrides), engine=eng)
        assert (sim.plan.engines["nn"] == "compiled") == (eng == "compiled")
        try:
            runs[eng], diverged[eng] = sim.run(steps=300, progress=False), None
        except DivergenceError as exc:
            runs[eng], diverged[eng] = exc.results, exc.time
    assert diverged["compiled"] == diverged["numpy"]
    if diverged["numpy"] is None:
        _assert_same_run(runs["compiled"], runs["numpy"])
    else:  # the literal gradient diverges within 0.1 s, multiplying any round-off ~30x a tick
        assert diverged["numpy"] < 0.1
        _assert_same_run(_first(runs["compiled"], 4), _first(runs["numpy"], 4))


def test_compiled_nn_per_row_learning_rates():
    """eta and alpha may take one value per batch row (the sweep's η axis)."""
    overrides = ["nn.eta=[0.01, 0.06, 0.1]", "nn.alpha=[0.9, 0.5, 0.0]"]
    runs = {eng: Simulator(load_diagram(DIAGRAMS / "scheme_b.yaml", overrides), batch=3,
                           engine=eng).run(steps=300, progress=False) for eng in ("compiled", "numpy")}
    _assert_same_run(runs["compiled"], runs["numpy"])
    phi = runs["compiled"]["nn.phi_p"][-1]
    assert np.abs(phi[0] - phi[1]).max() > 1e-6  # the rows did learn differently


def test_wrist_kernel_equals_forward_kinematics():
    """Rows in passes of 32 and a part pass, with the own cosine and sine, and libm's beyond
    its range (1e5 rad: a joint, or only the sum q2 + q3)."""
    from blocks.jung_hsia.arm import WristPosition
    from blocks.jung_hsia.robot import wrist_position
    q = np.random.default_rng(5).uniform(-4, 4, (200, 3))
    q[[3, 40, 77]] = [[3e5, 0.5, -1.0], [0.2, -1e7, 2e12], [-0.3, 9e4, 9e4]]
    b = DiagramBuilder(0.01)
    b.add("q", Constant(value=[0.0, 0.0, 0.0]))
    b.add("wrist", WristPosition())
    b.connect("q.y", "wrist.q")
    sim = Simulator(b.build(), batch=len(q), engine="compiled")
    sim.view("q.y")[...] = q
    sim.step()
    np.testing.assert_allclose(sim.signal("wrist.x"), wrist_position(q), rtol=0, atol=1e-15)


def _plant_models(batch):
    from blocks.jung_hsia.robot import puma560_true
    return [puma560_true(payload_mass=5.0 * i, coulomb=float(i), viscous=2.0 * i) for i in range(batch)]


def test_one_model_per_row_equals_each_model_alone():
    """The batched kernels take a model per group of rows, as the blocks' ``models`` holds them
    for per-row payload and friction: [(row indices, ArmModel)]."""
    from blocks.jung_hsia.arm import PumaPlant
    models = _plant_models(2)

    def run(eng, models_per_row, batch):
        b = DiagramBuilder(0.005)
        plant = b.add("plant", PumaPlant(q0=[0.1, 0.6, -2.8], qd0=[0.2, -0.1, 0.3]))
        b.add("tau", Constant(value=[5.0, -20.0, 3.0]))
        b.connect("tau.y", "plant.tau")
        b.record("plant.q", "plant.qd", "plant.qdd")
        plant.model, plant.models = models_per_row[0][1], models_per_row
        return Simulator(b.build(), batch=batch, engine=eng).run(steps=100)

    # rows 0 and 2 share a model, row 1 has its own
    together = run("compiled", [(np.array([0, 2]), models[0]), (np.array([1]), models[1])], 3)
    for i, model in enumerate([models[0], models[1], models[0]]):
        alone = run("numpy", [(None, model)], 1)
        for name in together.names:
            np.testing.assert_allclose(together[name][:, i], alone[name][:, 0], rtol=0,
                                       atol=TOL * max(1.0, np.abs(alone[name]).max()))
    assert np.abs(together["plant.q"][-1, 0] - together["plant.q"][-1, 1]).max() > 1e-3


def _blow_up(engine_name):
    b = DiagramBuilder(0.005)
    b.add("plant", _plant(q0=[0.1, 0.6, -2.8], qd0=[0.0, 0.0, 0.0]))
    b.add("tau", Constant(value=[1e308, 1e308, 1e308]))
    b.connect("tau.y", "plant.tau")
    b.record("plant.q")
    with pytest.raises(DivergenceError) as info:
        Simulator(b.build(), engine=engine_name).run(steps=10)
    return info.value


def _plant(**params):
    from blocks.jung_hsia.arm import PumaPlant
    return PumaPlant(**params)


def test_divergence_is_reported_at_the_same_tick():
    compiled, reference = _blow_up("compiled"), _blow_up("numpy")
    assert compiled.time == reference.time and compiled.block == reference.block == "plant"
    assert len(compiled.results) == len(reference.results)


def test_auto_is_the_default_engine_and_numpy_the_reference_on_request():
    """auto: the C where a block has it and the compiler works (here), recorded per block."""
    sim = Simulator(load_diagram(DIAGRAMS / "ct_only.yaml"))
    assert sim.engine == "auto" and sim.meta["engine_requested"] == "auto"
    assert dict(sim.plan.engines) == {"ct": "compiled", "plant": "compiled", "wrist": "compiled"}
    assert sim.meta["engine"] == "compiled" and sim.meta["tick_loop"] == "native"
    reference = Simulator(load_diagram(DIAGRAMS / "ct_only.yaml"), engine="numpy")
    assert set(reference.plan.engines.values()) == {"numpy"} and reference.meta["engine"] == "numpy"


def test_unknown_engine_is_a_diagram_error():
    diagram = load_diagram(DIAGRAMS / "ct_only.yaml")
    with pytest.raises(DiagramError, match="engine must be one of auto, numpy, compiled, got 'fortran'"):
        Simulator(diagram, engine="fortran")


def test_missing_compiler_falls_back_to_numpy_with_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path / "cache"))  # nothing built there yet
    monkeypatch.setattr(build, "_noticed", set())
    for _ in range(2):  # the notice is given once per process
        sim, fallback = _run("ct_only", "compiled", steps=50)
        assert not sim.plan.engines.get("plant") == "compiled"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "compiled engine unavailable, using numpy" in err
    assert "no-such-cc" in err
    _, reference = _run("ct_only", "numpy", steps=50)
    for name in reference.names:
        assert np.array_equal(fallback[name], reference[name])


def test_failing_build_names_the_compiler_error(monkeypatch, tmp_path):
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path))
    with pytest.raises(engine.BuildError, match="failed: .*error"):
        build_library("broken", {"x.c": "int f(void) { return }\n"}, ["x.c"])


def test_cli_engine_option(tmp_path):
    out = {}
    for eng in ("numpy", "compiled"):
        proc = subprocess.run([sys.executable, "-m", "blocks", "run", str(DIAGRAMS / "ct_only.yaml"),
                               "--duration", "0.5", "--engine", eng, "--out", str(tmp_path / eng),
                               "--no-progress"], cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        from blocks.core.results import Results
        out[eng] = Results.load(tmp_path / eng / "results.npz")
        assert out[eng].meta["engine"] == eng
    _assert_same_run(out["compiled"], out["numpy"])
    bad = subprocess.run([sys.executable, "-m", "blocks", "run", str(DIAGRAMS / "ct_only.yaml"),
                          "--engine", "fortran"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "invalid choice: 'fortran'" in bad.stderr


_RACE = """
import sys
from blocks.jung_hsia.compiled.batch import ENGINE_FILES, engine_sources
from blocks.codegen.build import build_library, load_library
load_library(build_library("race", engine_sources(), ENGINE_FILES)).puma_plant_rows
print("ok")
"""


def test_two_processes_compiling_at_once(tmp_path):
    env = {**__import__("os").environ, "BLOCKS_CACHE": str(tmp_path)}
    procs = [subprocess.Popen([sys.executable, "-c", _RACE], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    for p in procs:
        stdout, stderr = p.communicate(timeout=120)
        assert p.returncode == 0 and stdout.strip() == "ok", stderr
    (library,) = tmp_path.glob("race-*.so")  # and its recorded digest; no temporary folder left
    assert sorted(f.name for f in tmp_path.iterdir()) == [library.name, library.name + ".sha256"]


def test_cache_dir_follows_blocks_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path / "here"))
    assert cache_dir() == tmp_path / "here" and cache_dir().is_dir()


def test_unwritable_cache_is_a_build_error(monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("BLOCKS_CACHE", str(blocker / "cache"))
    with pytest.raises(engine.BuildError, match="cache folder"):
        build_library("x", {"x.c": "int f(void) { return 0; }\n"}, ["x.c"])


def _per_row_runs(overrides, batch, steps):
    runs = {}
    for eng in ("compiled", "numpy"):
        sim = Simulator(load_diagram(DIAGRAMS / "scheme_b.yaml", overrides), batch=batch,
                        seed=list(range(batch)), engine=eng)
        runs[eng] = sim.run(steps=steps, progress=False)
        assert (sim.plan.engines["nn"] == "compiled") == (eng == "compiled")  # the C did run
    return runs


def test_per_row_parameters_equal_numpy():
    """Payload, payload point, friction, gains (the CT law's and the NN's) and the NN's input
    scale given per batch row (YAML per_row) run in the one C call per block and equal the
    numpy engine."""
    overrides = ["plant.payload_mass={per_row: [0, 10, 25]}",
                 "plant.payload_point={per_row: [[0, 0, 0.4318], [0.05, 0, 0.4], [0, 0.1, 0.3]]}",
                 "plant.coulomb={per_row: [5.0, [5, 5, 0], 0.0]}",
                 "ct.K_P={per_row: [100, 150, [100, 120, 140]]}", "nn.eta={per_row: [0.06, 0.03, 0.01]}",
                 "nn.K_P={per_row: [100, 150, [100, 120, 140]]}", "nn.K_D={per_row: [[15, 20, 25], 20, 22]}",
                 "nn.input_scale={per_row: [1, [1, 1, 1, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1], 0.5]}"]
    runs = _per_row_runs(overrides, 3, 400)
    _assert_same_run(runs["compiled"], runs["numpy"])
    q = runs["compiled"]["plant.q"][-1]
    assert np.abs(q[0] - q[1]).max() > 1e-6 and np.abs(q[1] - q[2]).max() > 1e-6  # rows differ


def test_a_diverging_row_is_frozen_alike():
    """A row that diverges (a learning rate far too large) is frozen at the same tick by both
    engines, and the other rows run on with the same numbers."""
    runs = _per_row_runs(["nn.eta={per_row: [0.06, 50.0]}"], 2, 400)
    a, b = runs["compiled"], runs["numpy"]
    assert [d["row"] for d in a.meta["diverged_rows"]] == [d["row"] for d in b.meta["diverged_rows"]] == [1]
    assert a.meta["diverged_rows"][0]["tick"] == b.meta["diverged_rows"][0]["tick"]
    _assert_same_run(a, b)


@pytest.mark.parametrize("rest", [3, LANES - 1])
def test_rows_in_lockstep_equal_numpy(rest):
    """LANES + rest rows: LANES go through the lockstep C (batch.LANES) with a different model
    per lane, the rest one by one (3) or in a part full group (LANES - 1); per-row payload,
    friction and gains, and a diverging row among the lanes."""
    n = LANES + rest
    payload = [0, 10, 25, 5, 0, 2, 20, 15, 7, 3, 12][:n] + [1] * max(0, n - 11)
    coulomb = ["5.0", "[5, 5, 0]", "0.0", "1.0"] * n
    kp = ["100", "150", "[100, 120, 140]", "130"] * n
    eta = [0.06, 0.03, 50.0] + [0.01 * (1 + i % 6) for i in range(n - 3)]
    overrides = [f"plant.payload_mass={{per_row: {payload}}}",
                 f"plant.coulomb={{per_row: [{', '.join(coulomb[:n])}]}}",
                 f"ct.K_P={{per_row: [{', '.join(kp[:n])}]}}", f"nn.eta={{per_row: {eta}}}"]
    runs = _per_row_runs(overrides, n, 300)
    a, b = runs["compiled"], runs["numpy"]
    assert [d["row"] for d in a.meta["diverged_rows"]] == [d["row"] for d in b.meta["diverged_rows"]] == [2]
    assert a.meta["diverged_rows"][0]["tick"] == b.meta["diverged_rows"][0]["tick"]
    _assert_same_run(a, b)


def test_a_row_gives_the_same_bits_in_lockstep_and_alone():
    """The lockstep plant and CT do each row's arithmetic exactly as the one-row C does, so a
    row's numbers do not depend on its place in the batch: 2.5 LANES + 1 rows (two lockstep
    groups and one part full, its empty lanes repeating the last row) from random states,
    some at large angles, one beyond the range of the own sine and cosine (1e5 rad, libm's
    there) and one that overflows, each equal bit for bit to the same row run alone (which
    goes through the one-row C)."""
    from blocks.jung_hsia.arm import ComputedTorque, PumaPlant
    n = 2 * LANES + LANES // 2 + 1
    rng = np.random.default_rng(11)
    x = np.zeros((n, 9))
    x[:, 0:3] = rng.uniform(-4.0, 4.0, (n, 3))
    x[:, 3:6] = rng.normal(0.0, 2.0, (n, 3))
    x[2, 0:3] = [1e3, -3e4, 2.5e4]
    x[5, 1] = 2e5
    x[6, 3:6] = 1e100  # the Coriolis terms overflow within the first substep
    q_r = rng.uniform(-2.0, 2.0, (n, 3))
    q_r[[2, 5]] = x[[2, 5], 0:3] + 0.1  # so that CT's torque stays moderate there

    def run(rows):
        b = DiagramBuilder(0.005)
        b.add("q_r", Constant(value=[0.0, 0.0, 0.0]))
        b.add("zero", Constant(value=[0.0, 0.0, 0.0]))
        b.add("ct", ComputedTorque(K_P=[100.0, 100.0, 100.0], K_D=[20.0, 20.0, 20.0]))
        b.add("plant", PumaPlant(payload_mass=3.0, coulomb=[2.0, 1.0, 0.5], q0=[0.0] * 3,
                                 qd0=[0.0] * 3))
        for src, dst in (("q_r.y", "ct.q_r"), ("zero.y", "ct.qd_r"), ("zero.y", "ct.qdd_r"),
                         ("plant.q", "ct.q"), ("plant.qd", "ct.qd"), ("ct.tau", "plant.tau")):
            b.connect(src, dst)
        sim = Simulator(b.build(), batch=len(rows), engine="compiled")
        assert sim.plan.engines.get("plant") == "compiled"
        sim.view("plant.x")[...] = x[rows]
        sim.view("q_r.y")[...] = q_r[rows]
        sim.step()
        return sim.signal("plant.x").copy(), sim.signal("ct.tau").copy()

    together = run(list(range(n)))
    for i in range(n):
        if i == 6:  # alone, the overflowing row stops the run; in the batch it is frozen
            with pytest.raises(DivergenceError):
                run([i])
            continue
        alone = run([i])
        for got, one in zip(together, alone):
            np.testing.assert_array_equal(got[i], one[0], err_msg=f"row {i}")
    assert not np.isfinite(together[0][6]).all()
    assert np.isfinite(np.delete(together[0], 6, axis=0)).all()


def test_a_job_merges_each_model_once_as_the_one_row_code_reads_it():
    """The engine merges each distinct model when it sets a job up (puma_merged_models), to
    the numbers the contract functions merge at every call (merged_layout's sums, left to
    right), and its lone rows read them: a batch of fewer rows than half a lockstep group,
    one model per row, equals puma_plant_step of each row's own model bit for bit."""
    import ctypes

    from blocks.jung_hsia.compiled.puma import merged_layout
    from blocks.jung_hsia.robot import puma560_true
    lib = engine.compiled_library()
    models = [puma560_true(mass, [0.0, 0.02, 0.4], [c, 1.0, 0.5], [2.0, 3.0, 1.0])
              for mass, c in ((0.0, 5.0), (12.0, 0.0), (25.0, 2.0))]
    table, _ = engine.model_table([([i], m) for i, m in enumerate(models)], len(models))
    merged = np.empty((len(table), ctypes.sizeof(engine._merged_model_type()) // 8))
    lib.puma_merged_models(table, len(table), merged.ctypes.data_as(engine._p_double))
    plus_minus, _ = merged_layout()
    for m, row in zip(table, merged):
        coef = np.ctypeslib.as_array(m.coef)
        K = [coef[p[0]] for p, _ in plus_minus]
        for k, (plus, minus) in enumerate(plus_minus):
            for i in plus[1:]:
                K[k] = K[k] + coef[i]
            for i in minus:
                K[k] = K[k] - coef[i]
        assert row.tobytes() == np.array(K + [*m.coulomb, *m.viscous]).tobytes()

    from blocks.jung_hsia.arm import PumaPlant
    rng = np.random.default_rng(5)
    x = np.concatenate([rng.uniform(-2.0, 2.0, (3, 3)), rng.normal(0.0, 2.0, (3, 3)), np.zeros((3, 3))], axis=1)
    tau = rng.normal(0.0, 50.0, (3, 3))
    b = DiagramBuilder(0.005)
    b.add("tau", Constant(value=[0.0, 0.0, 0.0]))
    b.add("plant", PumaPlant(payload_mass={"per_row": [0.0, 12.0, 25.0]},
                             payload_point=[0.0, 0.02, 0.4],
                             coulomb={"per_row": [[5.0, 1.0, 0.5], [0.0, 1.0, 0.5], [2.0, 1.0, 0.5]]},
                             viscous=[2.0, 3.0, 1.0], q0=[0.0] * 3, qd0=[0.0] * 3))
    b.connect("tau.y", "plant.tau")
    sim = Simulator(b.build(), batch=3, engine="compiled")
    assert sim.plan.engines.get("plant") == "compiled" and 3 < LANES // 2 + 1
    sim.view("plant.x")[...] = x
    sim.view("tau.y")[...] = tau
    sim.step()
    substeps = sim.diagram.blocks["plant"].substeps
    for r, m in enumerate(table):
        alone = (ctypes.c_double * 9)(*x[r])
        assert lib.puma_plant_step(ctypes.byref(m), alone, (ctypes.c_double * 3)(*tau[r]),
                                   ctypes.c_double(0.005), ctypes.c_int(substeps)) == substeps
        assert sim.signal("plant.x")[r].tobytes() == np.array(alone).tobytes(), f"row {r}"
