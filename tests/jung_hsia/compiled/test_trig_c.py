"""The generated C's own sine and cosine (``blocks.jung_hsia.compiled.puma._TRIG``) against mpmath at 40
digits: the error bounds its comment states (``TRIG_ULP``: below 1000 rad, and up to 1e5 rad), at
random angles and at the points a reduction by n·π/2 gets wrong first (near multiples of π/2);
and its polynomial coefficients are the minimax ones of ``blocks.jung_hsia.compiled.minimax``."""
from __future__ import annotations

import ctypes

import mpmath
import numpy as np
import pytest

from blocks.codegen.build import build_library, load_library
from blocks.jung_hsia.compiled.minimax import sincos_coefficients
from blocks.jung_hsia.compiled.puma import COS_COEFFICIENTS, SIN_COEFFICIENTS, TRIG_ULP, _TRIG

WRAPPER = _TRIG + """
void trig_many(const double *x, double *c, double *s, long n)
{
    long i;
    for (i = 0; i < n; ++i) puma_sincos_reduced(x[i], &c[i], &s[i]);
}
"""


@pytest.fixture(scope="module")
def trig(tmp_path_factory, monkeypatch_module):
    monkeypatch_module.setenv("BLOCKS_CACHE", str(tmp_path_factory.mktemp("trig-cache")))
    lib = load_library(build_library("trig_test", {"trig.c": WRAPPER}, ["trig.c"]))
    fn = lib.trig_many
    p = ctypes.POINTER(ctypes.c_double)
    fn.argtypes, fn.restype = [p, p, p, ctypes.c_long], None

    def evaluate(x):
        x = np.ascontiguousarray(x, dtype=float)
        c, s = np.empty_like(x), np.empty_like(x)
        fn(x.ctypes.data_as(p), c.ctypes.data_as(p), s.ctypes.data_as(p), len(x))
        return c, s

    return evaluate


@pytest.fixture(scope="module")
def monkeypatch_module():
    with pytest.MonkeyPatch.context() as mp:
        yield mp


def ulp_errors(x, got, exact_fn) -> np.ndarray:
    """|got − exact| in units in the last place of the exact value (mpmath, 40 digits)."""
    mpmath.mp.dps = 40
    errors = []
    for xi, gi in zip(x.tolist(), got.tolist()):
        exact = exact_fn(mpmath.mpf(xi))
        ulp = np.spacing(abs(float(exact))) if float(exact) != 0.0 else np.spacing(0.0)
        errors.append(float(abs(mpmath.mpf(gi) - exact)) / ulp)
    return np.array(errors)


def test_sine_and_cosine_within_their_stated_ulp(trig):
    rng = np.random.default_rng(11)
    half_pi = np.pi / 2
    near_quadrants = np.array([k * half_pi + d for k in range(-8, 9) for d in (0.0, 1e-9, -1e-9, 1e-4)])
    far = np.array([63661 * half_pi, 63661 * half_pi + 1e-6, 45877.197849984484])  # the last: 2.05 ulp
    for bound, limit, extra in ((1000.0, TRIG_ULP[0], near_quadrants), (1e5, TRIG_ULP[1], far)):
        x = np.concatenate([rng.uniform(-bound, bound, 600), rng.uniform(-4, 4, 200), extra])
        c, s = trig(x)
        assert ulp_errors(x, c, mpmath.cos).max() <= limit
        assert ulp_errors(x, s, mpmath.sin).max() <= limit
        np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=1e-15)
        np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=1e-15)


def test_coefficients_are_the_minimax_ones():
    # derived again by the Remez exchange: the C's numbers are those, and their relative error
    # (before rounding to double) is far below half an ulp, 1.1e-16
    sin_coef, cos_coef, sin_error, cos_error = sincos_coefficients()
    assert tuple(sin_coef) == SIN_COEFFICIENTS
    assert tuple(cos_coef) == COS_COEFFICIENTS
    assert sin_error < 5e-18 and cos_error < 5e-18  # the C comment's "below 4e-18"
    assert abs(SIN_COEFFICIENTS[0] + 1 / 6) < 1e-14 and abs(COS_COEFFICIENTS[0] - 1 / 24) < 1e-14
