"""Where the own sine and cosine's polynomial coefficients come from (``puma._TRIG``).

On the reduced interval ``|r| <= π/4``, with z = r²,

    sin r ≈ r + r·z·S(z),    cos r ≈ 1 − z/2 + z²·C(z),

S and C of degree :data:`DEGREE` in z (so sin of degree 13 and cos of degree 14 in r).  Their
coefficients minimise the largest *relative* error of sin and cos over the interval (a
Remez exchange at 50 digits, :func:`remez`), then are rounded to double.  The C writes the
rounded values out; ``tests/codegen/test_trig_c.py`` runs this derivation again and checks
that they match, and measures the C's error against mpmath.

Needs mpmath (the ``test`` extra); the generated C itself does not.
"""
from __future__ import annotations

__all__ = ["DEGREE", "HALF_QUADRANT", "remez", "sincos_coefficients"]

#: degree of S and C in z = r²
DEGREE = 5
#: the reduced interval's half width, π/4 (rad), widened a little for the rounding of r
HALF_QUADRANT = 0.7854


def _horner(p, x):
    """p[0] + p[1] x + ... (lowest first), in the precision of x (mpmath's polyval wants the
    highest first, and newer versions warn about that order)."""
    total = 0
    for c in reversed(p):
        total = total * x + c
    return total


def remez(f, weight, a: float, b: float, degree: int, grid: int = 3000, iterations: int = 30):
    """Coefficients p[0..degree] (lowest first, mpmath numbers) of the polynomial minimising
    max ``|weight(x)·(p(x) − f(x))|`` over [a, b], and that maximum: the Remez exchange on a
    grid of ``grid`` Chebyshev-spaced points (f and weight: callables of an mpf)."""
    import mpmath as mp

    xs = [mp.mpf(a) + (mp.mpf(b) - a) * (1 - mp.cos(mp.pi * k / (grid - 1))) / 2
          for k in range(grid)]
    fx = [f(x) for x in xs]
    wx = [weight(x) for x in xs]
    n = degree + 2  # reference points: degree + 1 coefficients and the levelled error
    ref = [int(round((grid - 1) * (1 - mp.cos(mp.pi * i / (n - 1))) / 2)) for i in range(n)]
    level = mp.mpf(0)
    for _ in range(iterations):
        rows = [[xs[i] ** k for k in range(degree + 1)] + [(-1) ** j / wx[i]]
                for j, i in enumerate(ref)]
        solution = mp.lu_solve(mp.matrix(rows), mp.matrix([fx[i] for i in ref]))
        p = [solution[k] for k in range(degree + 1)]
        level = abs(solution[degree + 1])
        err = [wx[i] * (_horner(p, xs[i]) - fx[i]) for i in range(grid)]
        # the new reference: the largest |err| of each run of one sign, n of them
        runs, start = [], 0
        for i in range(1, grid + 1):
            if i == grid or mp.sign(err[i]) != mp.sign(err[start]):
                runs.append(max(range(start, i), key=lambda k: abs(err[k])))
                start = i
        while len(runs) > n:  # drop the smaller end, keeping the signs alternating
            runs.pop(0 if abs(err[runs[0]]) < abs(err[runs[-1]]) else -1)
        peak = max(abs(e) for e in err)
        if len(runs) < n:
            break
        ref = runs
        if peak - level <= level * mp.mpf("1e-6"):
            break
    return p, max(abs(e) for e in err)


def sincos_coefficients() -> tuple[list[float], list[float], float, float]:
    """(S, C, sin error, cos error): S and C lowest first, rounded to double, and the largest
    relative error of r + r z S(z) and 1 − z/2 + z² C(z) on ``|r| <= HALF_QUADRANT`` before that
    rounding."""
    import mpmath as mp

    with mp.workdps(50):  # not the caller's mpmath precision
        top = mp.mpf(HALF_QUADRANT) ** 2
        tiny = mp.mpf("1e-12")  # f and weight at z = 0 are limits; the grid starts just above

        def sin_part(z):  # S(z) = (sin r − r) / r³
            r = mp.sqrt(z)
            return (mp.sin(r) - r) / (r * z)

        def cos_part(z):  # C(z) = (cos r − 1 + z/2) / z²
            return (mp.cos(mp.sqrt(z)) - 1 + z / 2) / (z * z)

        s, s_err = remez(sin_part, lambda z: mp.sqrt(z) * z / mp.sin(mp.sqrt(z)), tiny, top, DEGREE)
        c, c_err = remez(cos_part, lambda z: z * z / mp.cos(mp.sqrt(z)), tiny, top, DEGREE)
        return [float(v) for v in s], [float(v) for v in c], float(s_err), float(c_err)


if __name__ == "__main__":
    S, C, es, ec = sincos_coefficients()
    print("S", [repr(v) for v in S], es)
    print("C", [repr(v) for v in C], ec)
