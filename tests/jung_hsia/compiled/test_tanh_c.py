"""The NN C's own tanh (``nn_tanh_many`` in ``blocks.jung_hsia.compiled.nn.NN_C``) against mpmath at 40 digits:
within 2 ulp at random arguments over every branch, at tiny, subnormal and zero arguments,
around the branch points 0.55 and 22, and libm's answers for ±inf and NaN."""
from __future__ import annotations

import ctypes

import mpmath
import numpy as np
import pytest

from blocks.codegen.build import build_library, load_library
from blocks.jung_hsia.compiled.nn import NN_C

WRAPPER = NN_C + """
void tanh_many(const double *x, double *y, long n)
{
    nn_tanh_many(y, x, n);
}

void tanh_six(const double *x, double *y)  /* the paper's hidden layer: a constant length, which
                                              the compiler vectorizes */
{
    nn_tanh_many(y, x, 6);
}
"""


@pytest.fixture(scope="module")
def nn_tanh(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("BLOCKS_CACHE", str(tmp_path_factory.mktemp("tanh-cache")))
        lib = load_library(build_library("tanh_test", {"tanh.c": WRAPPER}, ["tanh.c"]))
    fn = lib.tanh_many
    p = ctypes.POINTER(ctypes.c_double)
    fn.argtypes, fn.restype = [p, p, ctypes.c_long], None
    six = lib.tanh_six
    six.argtypes, six.restype = [p, p], None

    def evaluate(x, by_six=False):
        x = np.ascontiguousarray(x, dtype=float)
        y = np.empty_like(x)
        if by_six:
            for start in range(0, len(x), 6):
                six(x[start:].ctypes.data_as(p), y[start:].ctypes.data_as(p))
        else:
            fn(x.ctypes.data_as(p), y.ctypes.data_as(p), len(x))
        return y

    return evaluate


def ulp_errors(x, got) -> np.ndarray:
    """|got − tanh(x)| in units in the last place of the exact value (mpmath, 40 digits)."""
    mpmath.mp.dps = 40
    errors = []
    for xi, gi in zip(x.tolist(), got.tolist()):
        exact = mpmath.tanh(mpmath.mpf(xi))
        ulp = np.spacing(abs(float(exact))) if float(exact) != 0.0 else np.spacing(0.0)
        errors.append(float(abs(mpmath.mpf(gi) - exact)) / ulp)
    return np.array(errors)


def test_tanh_within_two_ulp_over_every_branch(nn_tanh):
    rng = np.random.default_rng(5)
    x = np.concatenate([
        rng.uniform(-0.55, 0.55, 6000),                       # the polynomial
        rng.uniform(-22.0, 22.0, 6000),                       # the exponential
        rng.choice([-1.0, 1.0], 3000) * 10.0 ** rng.uniform(-320, 1.5, 3000),   # every scale
        np.nextafter(0.55, [0.0, 1.0]), -np.nextafter(0.55, [0.0, 1.0]), [0.55, -0.55],
        np.nextafter(22.0, [0.0, 30.0]), [22.0, -22.0, 19.06, 30.0, 700.0, 1e300],
        [5e-324, -5e-324, 1e-310, 2.2250738585072014e-308, 1e-8, 0.3465, 0.3466, 1.0, 2.0],
    ])
    errors = ulp_errors(x, nn_tanh(x))
    assert errors.max() <= 2.0, (x[errors.argmax()], errors.max())
    # the answer is odd to the bit, as the simulator's rows must not depend on a sign convention
    assert np.array_equal(nn_tanh(-x), -nn_tanh(x))
    # the vectorized six-unit layer gives the bits of the run-time-length loop
    whole = x[: len(x) // 6 * 6]
    assert np.array_equal(nn_tanh(whole, by_six=True), nn_tanh(whole))


def test_tanh_special_values(nn_tanh):
    got = nn_tanh(np.array([0.0, -0.0, np.inf, -np.inf, np.nan]))
    assert got[0] == 0.0 and not np.signbit(got[0])
    assert got[1] == 0.0 and np.signbit(got[1])
    assert got[2] == 1.0 and got[3] == -1.0
    assert np.isnan(got[4])
