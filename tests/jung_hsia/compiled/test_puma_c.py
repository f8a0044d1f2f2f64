"""The generated C equals the Python model (blocks.jung_hsia.robot.dynamics, blocks.jung_hsia.arm.PumaPlant)."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

from blocks.jung_hsia.arm import PumaPlant
from blocks.jung_hsia.compiled import puma_sources
from blocks.jung_hsia.compiled.puma import merged_layout
from blocks.codegen.build import build_library, load_library
from blocks.core import DiagramBuilder, Simulator
from blocks.jung_hsia.robot import dynamics_terms, forward_dynamics, puma560_true

N_STATES = 120
TOL = 1e-12


class PumaModel(ctypes.Structure):
    _fields_ = [("coef", ctypes.c_double * (64 * 39)), ("coulomb", ctypes.c_double * 3),
                ("viscous", ctypes.c_double * 3)]


def _vec(values):
    return (ctypes.c_double * len(values))(*[float(v) for v in values])


def _out(n):
    return (ctypes.c_double * n)()


@pytest.fixture(scope="module")
def lib(tmp_path_factory, monkeypatch_module):
    monkeypatch_module.setenv("BLOCKS_CACHE", str(tmp_path_factory.mktemp("cache")))
    path = build_library("puma_test", puma_sources(), ["puma_dynamics.c"])
    lib = load_library(path)
    lib.puma_model_init.restype = ctypes.c_int
    lib.puma_model_init.argtypes = [ctypes.POINTER(PumaModel), ctypes.c_double] + [ctypes.c_void_p] * 3
    lib.puma_plant_step.restype = ctypes.c_int
    lib.puma_plant_step.argtypes = [ctypes.POINTER(PumaModel), ctypes.c_void_p, ctypes.c_void_p,
                                    ctypes.c_double, ctypes.c_int]
    return lib


@pytest.fixture(scope="module")
def monkeypatch_module():
    with pytest.MonkeyPatch.context() as mp:
        yield mp


def _random_configs(seed=0, n=N_STATES):
    """Random (model parameters, q, q̇, τ) covering payloads, payload points and friction."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        mass = rng.uniform(0.0, 25.0)
        point = rng.uniform(-0.3, 0.6, 3)
        coulomb, viscous = rng.uniform(0.0, 8.0, 3), rng.uniform(0.0, 10.0, 3)
        q = rng.uniform(-np.pi, np.pi, 3)
        qd = rng.normal(0.0, 2.0, 3)
        tau = rng.normal(0.0, 60.0, 3)
        yield (mass, point, coulomb, viscous), q, qd, tau


def _c_model(lib, mass, point, coulomb, viscous):
    m = PumaModel()
    assert lib.puma_model_init(ctypes.byref(m), mass, _vec(point), _vec(coulomb), _vec(viscous)) == 0
    return m


def test_header_is_the_contract():
    src = puma_sources()
    # every file puma_dynamics.c is built from: the contract, and what it includes
    assert {"puma_dynamics.h", "puma_dynamics.c"} <= set(src)
    assert {"puma_tables.h", "puma_terms.h", "puma_lanes.h"} <= set(src)
    header = src["puma_dynamics.h"]
    assert "#ifndef PUMA_API\n#define PUMA_API\n#endif" in header
    assert "typedef struct { double coef[64 * 39]; double coulomb[3]; double viscous[3]; } PumaModel;" in header
    for fn in ("puma_model_init", "puma_dynamics_terms", "puma_forward_dynamics", "puma_plant_step",
               "puma_terms_merged", "puma_plant_step_merged"):
        assert f"PUMA_API int {fn}(" in header or f"PUMA_API void {fn}(" in header
    assert puma_sources() == puma_sources()  # deterministic


def test_model_init_builds_the_python_coefficients(lib):
    from blocks.jung_hsia.robot.dynamics import _coefficients
    for (mass, point, coulomb, viscous), *_ in _random_configs(seed=1, n=30):
        m = _c_model(lib, mass, point, coulomb, viscous)
        py = _coefficients(puma560_true(mass, point, coulomb, viscous)).all
        c = np.ctypeslib.as_array(m.coef).reshape(64, 39)
        np.testing.assert_allclose(c, py, rtol=0, atol=TOL * np.abs(py).max())
        assert list(m.coulomb) == list(coulomb) and list(m.viscous) == list(viscous)


def test_model_init_rejects_bad_values(lib):
    ok = ([0.0, 0.0, 0.43], [1.0] * 3, [1.0] * 3)
    m = PumaModel()
    before = bytes(m)
    for code, args in ((1, (-1.0, *ok)), (1, (np.nan, *ok)), (2, (1.0, [0, np.inf, 0], *ok[1:])),
                       (3, (1.0, ok[0], [1, -1, 1], ok[2])), (4, (1.0, ok[0], ok[1], [0, 0, np.nan]))):
        mass, point, coulomb, viscous = args
        assert lib.puma_model_init(ctypes.byref(m), mass, _vec(point), _vec(coulomb), _vec(viscous)) == code
        assert bytes(m) == before  # unchanged


def test_terms_and_forward_dynamics_equal_python(lib):
    for (mass, point, coulomb, viscous), q, qd, tau in _random_configs():
        m = _c_model(lib, mass, point, coulomb, viscous)
        model = puma560_true(mass, point, coulomb, viscous)
        D, h, g, qdd = _out(9), _out(3), _out(3), _out(3)
        lib.puma_dynamics_terms(ctypes.byref(m), _vec(q), _vec(qd), D, h, g)
        lib.puma_forward_dynamics(ctypes.byref(m), _vec(q), _vec(qd), _vec(tau), qdd)
        D_py, h_py, g_py = dynamics_terms(model, q, qd)
        for c_value, py in ((D, D_py.ravel()), (h, h_py), (g, g_py),
                            (qdd, forward_dynamics(model, q, qd, tau))):
            np.testing.assert_allclose(np.array(c_value), py, rtol=TOL, atol=TOL * np.abs(py).max())


def _python_plant_step(model, x, tau, dt, substeps):
    """PumaPlant.update run through a one-block diagram (the block itself, not a copy of it)."""
    b = DiagramBuilder(dt)
    plant = PumaPlant(payload_mass=model.payload_mass, payload_point=model.payload_point,
                      coulomb=model.coulomb, viscous=model.viscous, substeps=substeps,
                      q0=x[0:3], qd0=x[3:6])
    b.add("plant", plant)
    b.add("tau", _constant(tau))
    b.connect("tau.y", "plant.tau")
    sim = Simulator(b.build())
    sim.view("plant.x")[0, 6:9] = x[6:9]
    sim.step()
    return sim.signal("plant.x")[0]


def _constant(value):
    from blocks.library import Constant
    return Constant(value=list(value))


def test_plant_step_equals_python_plant(lib):
    for i, ((mass, point, coulomb, viscous), q, qd, tau) in enumerate(_random_configs(seed=2, n=100)):
        m = _c_model(lib, mass, point, coulomb, viscous)
        x = np.concatenate([q, qd, np.zeros(3)])
        substeps = 1 + i % 6
        c_x = _vec(x)
        assert lib.puma_plant_step(ctypes.byref(m), c_x, _vec(tau), 0.005, substeps) == substeps
        py = _python_plant_step(puma560_true(mass, point, coulomb, viscous), x, tau, 0.005, substeps)
        np.testing.assert_allclose(np.array(c_x), py, rtol=TOL, atol=TOL * np.abs(py).max())


def test_plant_step_keeps_the_last_good_substep(lib):
    m = _c_model(lib, 10.0, [0, 0, 0.4318], [5.0] * 3, [8.0] * 3)
    # spinning this fast, the Coriolis terms overflow the state within a few substeps
    x0 = np.array([0.1, 0.7, -2.9, 10**3.5, 10**3.5, 10**3.5, 0.0, 0.0, 0.0])
    tau = _vec([0.0, 0.0, 0.0])
    x = _vec(x0)
    done = lib.puma_plant_step(ctypes.byref(m), x, tau, 0.005, 5)
    assert 0 < done < 5
    # x is the state after `done` good substeps of 1 ms, q'' there included
    expect = _vec(x0)
    assert lib.puma_plant_step(ctypes.byref(m), expect, tau, 0.001 * done, done) == done
    assert np.array(x).tolist() == np.array(expect).tolist()
    # dt and substeps are checked
    for dt, sub in ((0.0, 1), (-1.0, 1), (np.nan, 1), (np.inf, 1), (0.005, 0)):
        y = _vec(x0)
        assert lib.puma_plant_step(ctypes.byref(m), y, _vec([1.0, 2.0, 3.0]), dt, sub) == -1
        assert np.array(y).tolist() == x0.tolist()
    # a non-finite torque fails at once and leaves x as it was
    y = _vec(x0[:6].tolist() + [1.0, 2.0, 3.0])
    assert lib.puma_plant_step(ctypes.byref(m), y, _vec([np.nan, 0.0, 0.0]), 0.005, 5) == 0
    assert np.array(y).tolist() == x0[:6].tolist() + [1.0, 2.0, 3.0]


def _merged(coef):
    """The model's coef merged as blocks.jung_hsia.compiled.puma.merged_layout lists it, each sum left to
    right (what the C's merge computes; here in Python, to check the C's)."""
    merged, _ = merged_layout()
    out = []
    for plus, minus in merged:
        total = coef[plus[0]]
        for i in plus[1:]:
            total = total + coef[i]
        for i in minus:
            total = total - coef[i]
        out.append(total)
    return np.array(out)


def test_the_merged_entry_points_give_the_contract_functions_bits(lib):
    """puma_terms_merged and puma_plant_step_merged (the engine's one-row code, with the model
    merged once) equal puma_dynamics_terms and puma_plant_step bit for bit, from coefficients
    merged in Python, also where a step fails part way or at once, or is refused."""
    lib.puma_plant_step_merged.restype = ctypes.c_int
    lib.puma_plant_step_merged.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_double, ctypes.c_int]
    for i, ((mass, point, coulomb, viscous), q, qd, tau) in enumerate(_random_configs(seed=4, n=40)):
        m = _c_model(lib, mass, point, coulomb, viscous)
        K, fr = _vec(_merged(np.ctypeslib.as_array(m.coef))), _vec([*coulomb, *viscous])
        D, h, g, D1, h1, g1 = _out(9), _out(3), _out(3), _out(9), _out(3), _out(3)
        lib.puma_dynamics_terms(ctypes.byref(m), _vec(q), _vec(qd), D, h, g)
        lib.puma_terms_merged(K, _vec(q), _vec(qd), D1, h1, g1)
        assert bytes(D) + bytes(h) + bytes(g) == bytes(D1) + bytes(h1) + bytes(g1)
        x0 = [*q, *(qd * (1.0 if i % 4 else 10**3.5)), 1.0, 2.0, 3.0]  # every 4th overflows
        cases = [(tau, 0.005, 1 + i % 6), ([np.nan, 0.0, 0.0], 0.005, 3), (tau, 0.0, 1),
                 (tau, 0.005, 0)]
        for torque, dt, substeps in cases:
            x, x1 = _vec(x0), _vec(x0)
            done = lib.puma_plant_step(ctypes.byref(m), x, _vec(torque), dt, substeps)
            assert lib.puma_plant_step_merged(K, fr, x1, _vec(torque), dt, substeps) == done
            assert bytes(x) == bytes(x1)


def test_terms_equal_python_at_large_angles(lib):
    """The C's own sine and cosine (|angle| <= 1e5 rad; libm's beyond) hold at large angles:
    D, h, g against numpy for angles up to 1e4 rad and beyond 1e5 rad."""
    rng = np.random.default_rng(3)
    model = puma560_true(10.0, [0.0, 0.05, 0.4], [1.0] * 3, [2.0] * 3)
    m = _c_model(lib, 10.0, [0.0, 0.05, 0.4], [1.0] * 3, [2.0] * 3)
    for scale in (10.0, 1e3, 1e4, 3e5, 1e9):
        for _ in range(20):
            q, qd = rng.uniform(-scale, scale, 3), rng.normal(0.0, 2.0, 3)
            D, h, g = _out(9), _out(3), _out(3)
            lib.puma_dynamics_terms(ctypes.byref(m), _vec(q), _vec(qd), D, h, g)
            D_py, h_py, g_py = dynamics_terms(model, q, qd)
            for c_value, py in ((D, D_py.ravel()), (h, h_py), (g, g_py)):
                np.testing.assert_allclose(np.array(c_value), py, rtol=TOL, atol=TOL * np.abs(py).max())


@pytest.mark.parametrize("mass", [100.0, 1000.0])
def test_forward_dynamics_at_heavy_payloads(lib, mass):
    """examples/payload_robustness.py goes to 100 kg and a diagram may carry any payload: the
    C's 3x3 solve (adjugate over determinant) stays within round-off times D's condition
    number of numpy's (cond(D) reaches about 80 at 100 kg, 800 at 1000 kg)."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        point = rng.uniform(-0.3, 0.6, 3)
        q, qd, tau = rng.uniform(-np.pi, np.pi, 3), rng.normal(0.0, 2.0, 3), rng.normal(0.0, 300.0, 3)
        model = puma560_true(mass, point, np.full(3, 5.0), np.full(3, 8.0))
        qdd = _out(3)
        lib.puma_forward_dynamics(ctypes.byref(_c_model(lib, mass, point, [5.0] * 3, [8.0] * 3)),
                                  _vec(q), _vec(qd), _vec(tau), qdd)
        py = forward_dynamics(model, q, qd, tau)
        cond = np.linalg.cond(dynamics_terms(model, q, qd)[0])
        np.testing.assert_allclose(np.array(qdd), py, rtol=0, atol=20 * cond * 2.2e-16 * np.abs(py).max())
