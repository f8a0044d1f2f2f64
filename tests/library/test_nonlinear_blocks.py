"""Product, Abs, MinMax, Switch, DeadZone, Quantizer, RateLimiter and Lookup1D against
independent computations: hand-written loops over the elements, Python's own rounding and
scipy.interpolate."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import interp1d

from blocks.core import DiagramBuilder, DiagramError, Simulator, engines
from blocks.library import (Abs, DeadZone, Inport, Lookup1D, MinMax, Product, Quantizer,
                            RateLimiter, Switch)

N = 30


def signal(seed, width=3, n=N, scale=1.0):
    return scale * np.random.default_rng(seed).standard_normal((n, width))


def each(values, fn):
    """fn applied element by element with Python floats: the independent reference."""
    return np.vectorize(fn, otypes=[float])(*values)


def compiled_available():
    return engines.engine_that_runs("compiled") == "compiled"


def test_product_multiplies_and_divides_left_to_right(run_alone):
    a, b, c = signal(1), signal(2), signal(3) + 3.0
    y = run_alone(Product(ops="**/"), {"u1": a, "u2": b, "u3": c}, n=N)["y"][:, 0]
    np.testing.assert_allclose(y, each((a, b, c), lambda x, y, z: x * y / z), rtol=1e-15)
    y = run_alone(Product(ops="/"), {"u1": c}, n=N)["y"][:, 0]
    np.testing.assert_allclose(y, each((c,), lambda x: 1.0 / x), rtol=1e-15)
    with pytest.raises(DiagramError, match="parameter 'ops'.*'\\*' and '/'"):
        run_alone(Product(ops="*+"), {"u1": a, "u2": b})


def test_abs_and_minmax(run_alone):
    a, b, c = signal(4), signal(5), signal(6)
    np.testing.assert_array_equal(run_alone(Abs(), {"u": a}, n=N)["y"][:, 0], each((a,), abs))
    y = run_alone(MinMax(function="min", count=3), {"u1": a, "u2": b, "u3": c}, n=N)["y"][:, 0]
    np.testing.assert_array_equal(y, each((a, b, c), min))
    y = run_alone(MinMax(function="max"), {"u1": a, "u2": b}, n=N)["y"][:, 0]  # its kernel
    np.testing.assert_array_equal(y, each((a, b), max))
    y = run_alone(MinMax(function="max", count=1), {"u1": a}, n=N)["y"][:, 0]
    np.testing.assert_array_equal(y[:, 0], [max(row) for row in a.tolist()])


def native_and_numpy(block, inputs: dict[str, np.ndarray], output="y"):
    """``block`` driven from Inports tick by tick on both engines: (numpy's outputs, the
    compiled engine's), each (ticks, width) of row 0, after checking the native tick loop ran."""
    b = DiagramBuilder(0.01)
    b.add("x", block)
    for port, data in inputs.items():
        b.add(f"in_{port}", Inport(width=data.shape[1]))
        b.connect(f"in_{port}.y", f"x.{port}")
    d = b.build()
    seen = []
    for engine in ("numpy", "compiled"):
        sim = Simulator(d, engine=engine)
        values = []
        for k in range(len(next(iter(inputs.values())))):
            for port, data in inputs.items():
                sim.set_input(f"in_{port}.y", data[k])
            sim.step(1)
            values.append(sim.signal(f"x.{output}")[0].copy())
        if engine == "compiled" and compiled_available():
            assert sim.meta["tick_loop"] == "native"
        seen.append(np.array(values))
    return seen


@pytest.mark.parametrize("function", ["min", "max"])
def test_minmax_of_zeros_of_both_signs_is_numpy_s_on_both_engines(function):
    """A tie of +0.0 and −0.0 gives the second operand in numpy's loops here; the C of the
    native tick loop gives the same bits (the agreement test's random inputs never tie)."""
    zeros = np.array([[0.0, -0.0, 0.0, -0.0, 1.0]])
    other = np.array([[-0.0, 0.0, 0.0, -0.0, 1.0]])
    numpy_y, native_y = native_and_numpy(MinMax(function=function), {"u1": zeros, "u2": other})
    np.testing.assert_array_equal(np.signbit(numpy_y), np.signbit(native_y))
    np.testing.assert_array_equal(np.signbit(numpy_y[0]), np.signbit(other[0]))


@pytest.mark.parametrize("criterion, passes", [(">=", lambda c, th: c >= th),
                                               (">", lambda c, th: c > th),
                                               ("!=0", lambda c, th: c != 0)])
def test_switch_passes_u1_where_the_control_passes(run_alone, criterion, passes):
    on, off = signal(7), signal(8)
    control = np.round(signal(9), 1)  # some controls equal to the threshold or zero
    control[::5] = 0.2
    control[1::7] = 0.0
    y = run_alone(Switch(criterion=criterion, threshold=0.2), {"u1": on, "u2": control, "u3": off},
                  n=N)["y"][:, 0]
    np.testing.assert_array_equal(y, each((on, control, off),
                                          lambda a, c, b: a if passes(c, 0.2) else b))


def test_switch_with_one_control_switches_every_element_on_both_engines():
    """A control of width 1 (which the agreement test's drivers, all of one width, do not
    give): numpy's loop and the native tick loop's C both give np.where's values."""
    on, off, control = signal(10), signal(11), signal(12, width=1)
    for y in native_and_numpy(Switch(), {"u1": on, "u2": control, "u3": off}):
        np.testing.assert_array_equal(y, np.where(control >= 0, on, off))


def test_switch_control_of_another_width_is_an_error(run_alone):
    with pytest.raises(DiagramError, match="u2 has width 2: give one value or 3"):
        run_alone(Switch(), {"u1": signal(1), "u2": signal(13, width=2), "u3": signal(2)})


def test_dead_zone_is_zero_inside_and_offset_outside(run_alone):
    u = signal(14, scale=1.5)
    y = run_alone(DeadZone(lower=[-0.5, -1.0, 0.0], upper=[0.5, 0.2, 1.0]), {"u": u}, n=N)["y"][:, 0]
    lower, upper = [-0.5, -1.0, 0.0], [0.5, 0.2, 1.0]
    expected = [[x - hi if x > hi else (x - lo if x < lo else 0.0)
                 for x, lo, hi in zip(row, lower, upper)] for row in u.tolist()]
    np.testing.assert_array_equal(y, expected)
    with pytest.raises(DiagramError, match="parameter 'upper'.*>= lower"):
        run_alone(DeadZone(lower=1.0, upper=0.0), {"u": u})


def test_quantizer_rounds_to_the_nearest_multiple_halves_to_even(run_alone):
    u = np.concatenate([signal(15, n=N - 4), [[0.25, 0.75, -0.25]] * 4])  # halves of q = 0.5
    y = run_alone(Quantizer(interval=0.5), {"u": u}, n=N)["y"][:, 0]
    np.testing.assert_array_equal(y, each((u,), lambda x: 0.5 * round(x / 0.5)))  # Python's round
    np.testing.assert_array_equal(y[-1], [0.0, 1.0, -0.0])
    with pytest.raises(DiagramError, match="parameter 'interval'.*positive"):
        run_alone(Quantizer(interval=0.0), {"u": u})


def rate_limited(u, rising, falling, dt, initial=None):
    """The rate limiter as a plain loop over ticks and elements."""
    out, previous = [], initial
    for row in u.tolist():
        if previous is None:
            previous = row
        else:
            previous = [p + min(max(x - p, falling * dt), rising * dt) for x, p in zip(row, previous)]
        out.append(previous)
    return np.array(out)


@pytest.mark.parametrize("initial", [None, [0.5, 0.5, 0.5]])
def test_rate_limiter_against_a_loop(run_alone, initial):
    u = signal(16, scale=2.0)
    y = run_alone(RateLimiter(rising=20.0, falling=-10.0, initial=initial), {"u": u}, n=N)["y"][:, 0]
    np.testing.assert_allclose(y, rate_limited(u, 20.0, -10.0, 0.01, initial), rtol=0, atol=1e-14)
    steps = np.diff(y, axis=0) / 0.01
    assert steps.max() <= 20.0 + 1e-9 and steps.min() >= -10.0 - 1e-9
    with pytest.raises(DiagramError, match="parameter 'falling'.*negative"):
        run_alone(RateLimiter(falling=1.0), {"u": u})


def test_rate_limiter_per_row_rates(run_alone):
    u = np.repeat(signal(17, scale=2.0)[:, None, :], 2, axis=1)
    y = run_alone(RateLimiter(rising={"per_row": [5.0, 50.0]}), {"u": u}, n=N, batch=2)["y"]
    for row, rising in enumerate((5.0, 50.0)):
        np.testing.assert_allclose(y[:, row], rate_limited(u[:, row], rising, -1.0, 0.01),
                                   rtol=0, atol=1e-14)


BREAKS, VALUES = [-1.0, 0.0, 0.5, 2.0], [1.0, 0.0, 2.0, -1.0]


@pytest.mark.parametrize("interpolation, extrapolation, kind, fill", [
    ("linear", "clip", "linear", (VALUES[0], VALUES[-1])),
    ("linear", "linear", "linear", "extrapolate"),
    ("flat", "clip", "previous", (VALUES[0], VALUES[-1])),
])
def test_lookup1d_against_scipy(run_alone, interpolation, extrapolation, kind, fill):
    u = signal(18, scale=1.5)
    u[0] = BREAKS[:3]  # on breakpoints
    u[1] = [-5.0, 5.0, 2.0]  # outside, and on the last
    y = run_alone(Lookup1D(breakpoints=BREAKS, values=VALUES, interpolation=interpolation,
                           extrapolation=extrapolation), {"u": u}, n=N)["y"][:, 0]
    reference = interp1d(BREAKS, VALUES, kind=kind, bounds_error=False, fill_value=fill)
    np.testing.assert_allclose(y, reference(u), rtol=1e-14, atol=1e-14)


def test_lookup1d_per_row_values_and_errors(run_alone):
    u = np.repeat(signal(19)[:, None, :], 2, axis=1)
    tables = [[0.0, 1.0, 4.0, 9.0], [1.0, 1.0, -1.0, 0.0]]
    y = run_alone(Lookup1D(breakpoints=BREAKS, values={"per_row": tables}), {"u": u}, n=N,
                  batch=2)["y"]
    for row, table in enumerate(tables):
        np.testing.assert_allclose(y[:, row], np.interp(u[:, row], BREAKS, table), rtol=1e-14,
                                   atol=1e-15)
    with pytest.raises(DiagramError, match="parameter 'breakpoints'.*strictly increasing"):
        run_alone(Lookup1D(breakpoints=[0.0, 0.0], values=[1.0, 2.0]), {"u": u[:, 0]})
    with pytest.raises(DiagramError, match="parameter 'values'.*3 values for 4 breakpoints"):
        run_alone(Lookup1D(breakpoints=BREAKS, values=[1.0, 2.0, 3.0]), {"u": u[:, 0]})
