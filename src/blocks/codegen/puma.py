"""Generate the PUMA 560 dynamics in plain C99 from the Python model (one source of truth).

The C is never written by hand: its numbers are the quadratic-form coefficients of
:func:`blocks.robot.dynamics._coefficients`, and its structure (which products of the
trigonometric features enter which term) is read off those coefficients.

The contract (shared by the FMU in :mod:`blocks.fmu` and the compiled engine)
------------------------------------------------------------------------------
``puma_sources()`` returns ``{"puma_dynamics.h": ..., "puma_dynamics.c": ...}``. The header
declares, each function ``PUMA_API`` (empty unless the includer defines it, e.g. as
``static``)::

    typedef struct { double coef[64 * 39]; double coulomb[3]; double viscous[3]; } PumaModel;
    int  puma_model_init(PumaModel *m, double payload_mass, const double payload_point[3],
                         const double coulomb[3], const double viscous[3]);
    void puma_dynamics_terms(const PumaModel *m, const double q[3], const double qd[3],
                             double D[9], double h[3], double g[3]);
    void puma_forward_dynamics(const PumaModel *m, const double q[3], const double qd[3],
                               const double tau[3], double qdd[3]);
    int  puma_plant_step(const PumaModel *m, double x[9], const double tau[3], double dt,
                         int substeps);

``coef`` is the row-major (64, 39) matrix ``_coefficients(model).all``: row ``8a + b`` belongs
to the feature product f_a f_b, columns 0-8 give D (row-major), 9-35 the Christoffel symbols
Γ[k, j, i] (so h_k = Σ_ji Γ[k, j, i] q̇_j q̇_i) and 36-38 G.  A caller may fill ``coef``
itself from Python (the compiled engine does), or let ``puma_model_init`` build it for the
nominal PUMA 560 links 1-3 with motor inertia plus a point payload of ``payload_mass`` kg at
``payload_point`` (m, DH frame 3).  Units: rad, rad/s, rad/s², N·m, kg·m², s.

``puma_model_init`` returns 0 on success, and leaves ``*m`` unchanged and returns
1 (``payload_mass`` negative or not finite), 2 (a non-finite ``payload_point``),
3 (a negative or non-finite ``coulomb``) or 4 (likewise ``viscous``); -1 for a NULL pointer.

``puma_plant_step`` advances x = (q, q̇, q̈) by one sample exactly as
``blocks.arm.plant.PumaPlant.update``: ``substeps`` classic RK4 steps of dt/substeps with τ
held, then x[6:9] = q̈ at the end under τ.  It returns the number of substeps that ended in a
finite state (``== substeps`` on success).  On a failure x[0:6] hold the state after the last
good substep and x[6:9] the acceleration there under τ (a substep only counts as good when
that acceleration is finite too; when the very first evaluation fails, x is unchanged).
dt must be finite and > 0 and substeps >= 1; otherwise it returns -1 and leaves x unchanged.

How an evaluation is kept cheap (the plant makes 21 per sample)
---------------------------------------------------------------
Each function first merges the model's coefficients over f_a f_b = f_b f_a and c² + s² = 1
(:func:`merged_layout`) into the 76 numbers the evaluation reads (``puma_plant_step`` once
per call, not per evaluation), then evaluates D's upper triangle, the distinct Christoffel symbols and G as straight-line sums;
h_k is assembled from the symbols with the products q̇_i q̇_j.  Cosine and sine are the C's
own (``_TRIG``: a Cody-Waite reduction and minimax polynomials, within 2.1 ulp of exact, libm
beyond 1e5 rad), because libm's sincos was 40 % of the plant's time and cannot be
vectorized.  :func:`lane_sources` gives the same arithmetic for several rows in lockstep, so
that the compiler evaluates two rows per SSE2 instruction (four per AVX2 one); it gives the
same bits as the one-row functions.

How the payload becomes a run-time value
----------------------------------------
A point payload enters the Lagrangian as m·(a polynomial of degree 2 in its position p), and
every coefficient is linear in the Lagrangian.  So the coefficients are
``arm + m · Σ_k monomial_k(p) · basis_k`` over the ten monomials 1, p0, p1, p2, p0², p1², p2²,
p0p1, p0p2, p1p2.  The basis is found by polarisation of ``_coefficients`` of a payload-only
arm (every link mass, inertia and motor inertia zero, payload 1 kg) at p = 0, ±e_i, e_i + e_j.
"""
from __future__ import annotations

import functools
import hashlib

import numpy as np

from ..robot import dynamics, puma560_nominal

__all__ = ["puma_sources", "lane_sources", "trig_source", "payload_basis", "coefficient_pattern",
           "duplicate_columns", "NCOLS", "NPAIRS"]

NPAIRS = 64  # products f_a f_b of the eight trigonometric features
NCOLS = 39  # 9 (D) + 27 (Christoffel symbols) + 3 (G)
_MONOMIALS = ("1", "p[0]", "p[1]", "p[2]", "p[0] * p[0]", "p[1] * p[1]", "p[2] * p[2]",
              "p[0] * p[1]", "p[0] * p[2]", "p[1] * p[2]")


def _payload_only_coefficients(point) -> np.ndarray:
    """(64, 39) coefficients of a 1 kg point payload at ``point`` (m) on a massless arm."""
    arm = puma560_nominal()
    massless = arm.with_changes(mass=np.zeros(3), inertia=np.zeros((3, 3, 3)),
                                motor_inertia=np.zeros(3), payload_mass=1.0,
                                payload_point=np.asarray(point, dtype=float))
    return dynamics._coefficients(massless).all.copy()


@functools.lru_cache(maxsize=1)
def payload_basis() -> tuple[np.ndarray, np.ndarray]:
    """(arm, basis): the nominal arm's (64, 39) coefficients and the payload's (10, 64, 39)
    basis, so that coefficients(m, p) = arm + m · Σ_k monomial_k(p) · basis[k]."""
    arm = dynamics._coefficients(puma560_nominal()).all.copy()
    e = np.eye(3)
    at = {(): _payload_only_coefficients(np.zeros(3))}
    c0 = at[()]
    plus = [_payload_only_coefficients(e[i]) for i in range(3)]
    minus = [_payload_only_coefficients(-e[i]) for i in range(3)]
    linear = [(plus[i] - minus[i]) / 2 for i in range(3)]
    square = [(plus[i] + minus[i]) / 2 - c0 for i in range(3)]
    mixed = [_payload_only_coefficients(e[i] + e[j]) - plus[i] - plus[j] + c0
             for i, j in ((0, 1), (0, 2), (1, 2))]
    basis = np.stack([c0, *linear, *square, *mixed])
    return arm, basis


@functools.lru_cache(maxsize=1)
def coefficient_pattern() -> np.ndarray:
    """Boolean (64, 39): the coefficients that can be non-zero for any payload (the C
    evaluates only these products)."""
    arm, basis = payload_basis()
    return (arm != 0) | np.any(basis != 0, axis=0)


@functools.lru_cache(maxsize=1)
def duplicate_columns() -> dict[int, int]:
    """{column: earlier column} for columns equal in the arm's table and in every payload basis
    table, so equal for every payload (D is symmetric, the Christoffel symbols are symmetric in
    their lower indices): the C copies them instead of evaluating them again."""
    arm, basis = payload_basis()
    tables = np.concatenate([arm[None], basis])
    found: dict[int, int] = {}
    nonzero = coefficient_pattern().any(axis=0)
    for j in np.flatnonzero(nonzero):
        for i in np.flatnonzero(nonzero[:j]):
            if i not in found and np.array_equal(tables[:, :, i], tables[:, :, j]):
                found[int(j)] = int(i)
                break
    return found


def _c_array(values: np.ndarray, indent: str = "    ", per_line: int = 6) -> str:
    # repr of a float round-trips exactly; zeros are written short
    items = ["0" if v == 0 else repr(float(v)) for v in values.ravel()]
    lines = [", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line)]
    return (",\n" + indent).join(lines)


_HEADER = """\
/* puma_dynamics.h: PUMA 560 links 1-3 dynamics, generated by blocks.codegen from
   blocks.robot.dynamics (do not edit). Units: rad, rad/s, rad/s^2, N m, kg, m, s.
   Contract and return codes: see the docstring of blocks.codegen.puma. */
#ifndef PUMA_DYNAMICS_H
#define PUMA_DYNAMICS_H

#ifndef PUMA_API
#define PUMA_API
#endif

#define PUMA_NCOEF (64 * 39)

/* coef: row-major (64, 39) quadratic-form coefficients (D | Christoffel symbols | G) */
typedef struct { double coef[64 * 39]; double coulomb[3]; double viscous[3]; } PumaModel;

/* nominal PUMA 560 links 1-3 with motor inertia plus a point payload (kg) at payload_point
   (DH frame 3, m), Coulomb (N m) and viscous (N m s/rad) friction; 0 on success */
PUMA_API int puma_model_init(PumaModel *m, double payload_mass, const double payload_point[3],
                             const double coulomb[3], const double viscous[3]);
/* D (row-major, kg m^2), h = C(q, qd) qd and g = G(q) (N m); friction not included */
PUMA_API void puma_dynamics_terms(const PumaModel *m, const double q[3], const double qd[3],
                                  double D[9], double h[3], double g[3]);
/* qdd = D^-1 (tau - h - g - F(qd)), F = coulomb sgn(qd) + viscous qd, sgn(0) = 0 */
PUMA_API void puma_forward_dynamics(const PumaModel *m, const double q[3], const double qd[3],
                                    const double tau[3], double qdd[3]);
/* one sample of PumaPlant: x = (q, qd, qdd), RK4 with substeps steps of dt/substeps, tau held;
   returns the substeps completed with a finite state (== substeps on success), -1 on bad
   dt/substeps */
PUMA_API int puma_plant_step(const PumaModel *m, double x[9], const double tau[3], double dt,
                             int substeps);

#endif /* PUMA_DYNAMICS_H */
"""


# C names of the features f[1..7] (joints numbered from 1, as in blocks.robot.dynamics)
_FEATURE = {1: "c2", 2: "c3", 3: "c23", 5: "s2", 6: "s3", 7: "s23"}


#: the (cos, sin) features of one angle: the products c·c and s·s of a column merge by c² + s² = 1
_SQUARES = ((1, 5), (2, 6), (3, 7))


@functools.lru_cache(maxsize=1)
def merged_layout() -> tuple[list, dict]:
    """(merged, columns) of the evaluation.  ``columns[j]`` lists ``(k, (a, b))`` over the
    products f_a f_b (a <= b, f_0 = 1) that enter column j, for every column that can be
    non-zero and is not a duplicate; merged coefficient k is ``sum(coef[plus]) -
    sum(coef[minus])`` for ``merged[k] = (plus, minus)``, two lists of indices into ``coef``.

    Two identities shrink the sums an evaluation makes: f_a f_b = f_b f_a, so the
    coefficients of the two products add; and where a column holds both c·c and s·s of one
    angle (coefficients K_c, K_s), c² + s² = 1 turns K_c c² + K_s s² into K_s + (K_c - K_s) c²,
    one product and one multiplication fewer (the constant K_s joins the column's constant)."""
    pattern = coefficient_pattern().copy()
    pattern[:, list(duplicate_columns())] = False
    merged, columns = [], {}
    for j in range(NCOLS):
        sums: dict[tuple[int, int], tuple[list, list]] = {}
        for a in range(8):
            for b in range(a, 8):
                sources = sorted({8 * a + b, 8 * b + a})
                used = [p * NCOLS + j for p in sources if pattern[p, j]]
                if used:
                    sums[(a, b)] = (used, [])
        for c, s in _SQUARES:
            if (c, c) in sums and (s, s) in sums:
                sine = sums.pop((s, s))[0]
                sums[(c, c)] = (sums[(c, c)][0], sine)
                constant = sums.get((0, 0), ([], []))[0]
                sums[(0, 0)] = (constant + sine, [])
        entries = []
        for ab in sorted(sums):
            entries.append((len(merged), ab))
            merged.append(sums[ab])
        if entries:
            columns[j] = entries
    return merged, columns


def _merge_body(target: str = "K[{}]") -> str:
    """C statements target(k) = the model's coefficients c merged into k (see merged_layout)."""
    merged, _ = merged_layout()

    def total(sources, group):
        text = " + ".join(f"c[{i}]" for i in sources)
        return f"({text})" if group and len(sources) > 1 else text

    return "\n".join(
        f"    {target.format(k)} = {total(plus, bool(minus))}"
        + (f" - {total(minus, True)}" if minus else "") + ";"
        for k, (plus, minus) in enumerate(merged))


def _product(a: int, b: int) -> str:
    return "" if a == b == 0 else _FEATURE[b] if a == 0 else f"{_FEATURE[a]}_{_FEATURE[b]}"


def _used_features() -> list[int]:
    _, columns = merged_layout()
    return sorted({i for entries in columns.values() for _, ab in entries for i in ab if i})


def _angles() -> dict[int, str]:
    """{angle index: C expression} of the angles whose cos or sin the evaluation uses: 1 is
    q[1] (q2), 2 is q[2] (q3) and 3 is q[1] + q[2] (q2 + q3); ``q`` is formatted in."""
    return {a: {1: "{q1}", 2: "{q2}", 3: "{q1} + {q2}"}[a]
            for a in sorted({i % 4 for i in _used_features()})}


def _features(lanes: bool = False) -> str:
    """C statements computing cos_of[n] and sin_of[n] (lanes: cos_of[n][l], ...) of the angles
    n of :func:`_angles`: the branch-free puma_sincos_reduced in a loop over angles (and lanes)
    with one call site, so that gcc inlines it and vectorizes the loop (the two angles of one
    row make one SSE2 vector), then libm's cos and sin for the rare angles beyond its range."""
    n_angles = len(_angles())
    lane, dim = ("[l]", "[PUMA_LANES]") if lanes else ("", "")
    q = "q[{}][l]" if lanes else "q[{}]"
    exprs = [e.format(q1=q.format(1), q2=q.format(2)) for e in _angles().values()]
    lines = [f"    double angle[{n_angles}]{dim}, cos_of[{n_angles}]{dim}, sin_of[{n_angles}]{dim};",
             "    int far, l, n;" if lanes else "    int n;"]
    if lanes:
        lines += ["    for (l = 0; l < PUMA_LANES; ++l) {"]
        lines += [f"        angle[{n}][l] = {e};" for n, e in enumerate(exprs)] + ["    }"]
        loop = [f"    for (n = 0; n < {n_angles}; ++n)", "        for (l = 0; l < PUMA_LANES; ++l)"]
    else:
        lines += [f"    angle[{n}] = {e};" for n, e in enumerate(exprs)]
        loop = [f"    for (n = 0; n < {n_angles}; ++n)"]
    pad = "    " * (len(loop) + 1)
    lines += loop + [f"{pad}puma_sincos_reduced(angle[n]{lane}, &cos_of[n]{lane}, &sin_of[n]{lane});"]
    fallback = [f"{pad}if (!(fabs(angle[n]{lane}) <= PUMA_TRIG_MAX)) {{",
                f"{pad}    cos_of[n]{lane} = cos(angle[n]{lane});",
                f"{pad}    sin_of[n]{lane} = sin(angle[n]{lane});", f"{pad}}}"]
    if not lanes:
        return "\n".join(lines + loop + fallback)
    # the lanes first ask at once whether any angle is beyond the range: gcc vectorizes that
    # loop (an OR of comparisons), not the one with the calls, a scalar test per angle and lane
    lines += ["    far = 0;"] + loop + [f"{pad}far |= !(fabs(angle[n]{lane}) <= PUMA_TRIG_MAX);"]
    lines += ["    if (far)"] + ["    " + line for line in loop + fallback]
    return "\n".join(lines)


def _feature_values(lanes: bool = False) -> str:
    """C declarations taking the features (c2, s2, ...) out of the arrays of :func:`_features`."""
    used = _used_features()
    lane, indent = ("[l]", "        ") if lanes else ("", "    ")
    lines = [f"{indent}const double {_FEATURE[a + k]} = {table}[{n}]{lane};"
             for n, a in enumerate(_angles()) for k, table in ((0, "cos_of"), (4, "sin_of"))
             if a + k in used]
    return "\n".join(lines)


def _eval_body(coef: str = "K[{}]", rate: str = "qd[{}]", out: str = "{}[{}]") -> str:
    """C statements computing D (9, row-major), h and g (out(name, index)) from the merged
    coefficients (coef(k)), the features c2, s2, c23, s23 and the joint rates (rate(i))."""
    _, columns = merged_layout()
    duplicates = duplicate_columns()
    lines = []
    products = sorted({ab for entries in columns.values() for _, ab in entries if ab[0] != 0})
    for a, b in products:
        lines.append(f"    const double {_product(a, b)} = {_FEATURE[a]} * {_FEATURE[b]};")
    name = {}
    for j, entries in columns.items():
        name[j] = f"t{j}"
        terms = [coef.format(k) if ab == (0, 0) else f"{_product(*ab)} * {coef.format(k)}"
                 for k, ab in entries]
        lines.append(f"    const double t{j} = {' + '.join(terms)};")
    for j, i in duplicates.items():
        if i in name:
            name[j] = name[i]

    def value(j):
        return name.get(j, "0.0")

    lines += [f"    {out.format('D', i)} = {value(i)};" for i in range(9)]
    rates = sorted({(min(i, j), max(i, j)) for i in range(3) for j in range(3)})
    lines += [f"    const double w{i}{j} = {rate.format(i)} * {rate.format(j)};" for i, j in rates]
    for k in range(3):
        weight: dict[str, dict[tuple, int]] = {}
        for m in range(9):
            j, i = divmod(m, 3)  # Gamma[k, j, i] multiplies qd_j qd_i
            col = 9 + 9 * k + m
            if col in name:
                pair = (min(i, j), max(i, j))
                slot = weight.setdefault(name[col], {})
                slot[pair] = slot.get(pair, 0) + 1
        terms = []
        for var, pairs in weight.items():
            factor = " + ".join(f"w{i}{j}" if n == 1 else f"{n}.0 * w{i}{j}"
                                for (i, j), n in sorted(pairs.items()))
            terms.append(f"{var} * {factor}" if " " not in factor else f"{var} * ({factor})")
        lines.append(f"    {out.format('h', k)} = {' + '.join(terms) if terms else '0.0'};")
    lines += [f"    {out.format('g', k)} = {value(36 + k)};" for k in range(3)]
    return "\n".join(lines)


_TRIG_TEMPLATE = """\
/* cos and sin of x for |x| <= PUMA_TRIG_MAX (rad), within @ULP_FAR@ ulp of the exact values (@ULP_NEAR@ ulp
   for |x| < 1000; measured against mpmath, tests/codegen/test_trig_c.py): x is reduced by
   n pi/2 (Cody-Waite: pi/2 split into 33 + 33 + 53 bits, so n times the first two parts is
   exact for |n| < 2^20), then polynomials of degrees 13 and 14 on [-pi/4, pi/4] whose
   coefficients minimise the relative error (blocks.codegen.minimax; below 4e-18 before
   rounding, against 1e-19 for Taylor polynomials of degrees 17 and 18, which take four
   operations more each); the quadrant, bits 0 and 1 of n, is applied by selecting and
   flipping sign bits with integer masks (exact, and vectorized, where branches are not).
   Beyond PUMA_TRIG_MAX (and for inf and NaN) the callers take libm's cos and sin.  Own code
   rather than libm's sincos, because that call was 40 % of the plant's time and a loop over
   rows calling it cannot be vectorized; this one can. */
#include <stdint.h>
#include <string.h>
#define PUMA_TRIG_MAX 1e5
static void puma_sincos_reduced(double x, double *c, double *s)
{
    const double shift = 6755399441055744.0; /* 1.5 * 2^52: (v + shift) - shift rounds v */
    const double rounded = x * 0.63661977236758138 + shift; /* n in its low mantissa bits */
    const double n = rounded - shift;
    const double r = ((x - n * 1.5707963267341256) - n * 6.077100506303966e-11)
                     - n * 2.0222662487959506e-21;
    const double z = r * r;
    const double sr = r + r * z * @SIN@;
    const double cr = 1.0 - 0.5 * z + z * z * @COS@;
    uint64_t quadrant, sin_bits, cos_bits, odd, sin_out, cos_out;
    memcpy(&quadrant, &rounded, 8); /* bits 0 and 1 of n (two's complement for n < 0) */
    memcpy(&sin_bits, &sr, 8);
    memcpy(&cos_bits, &cr, 8);
    odd = 0 - (quadrant & 1); /* all ones in quadrants 1 and 3, where sin and cos swap */
    sin_out = ((cos_bits & odd) | (sin_bits & ~odd)) ^ ((quadrant & 2) << 62); /* - in 2, 3 */
    cos_out = ((sin_bits & odd) | (cos_bits & ~odd)) ^ (((quadrant + 1) & 2) << 62); /* 1, 2 */
    memcpy(s, &sin_out, 8);
    memcpy(c, &cos_out, 8);
}

"""

#: S and C of blocks.codegen.minimax (lowest first): sin r = r + r z S(z), cos r = 1 - z/2 +
#: z^2 C(z), z = r^2, |r| <= pi/4; tests/codegen/test_trig_c.py derives them again
SIN_COEFFICIENTS = (-0.1666666666666663, 0.008333333333322118, -0.0001984126982958931,
                    2.7557313621304234e-06, -2.5050747749746312e-08, 1.5896229377611197e-10)
COS_COEFFICIENTS = (0.041666666666666595, -0.0013888888888873056, 2.480158728885146e-05,
                    -2.755731417922446e-07, 2.0875700831913972e-09, -1.1358535988490383e-11)
#: the error bounds (ulp) the tests hold the C to, below 1000 rad and up to PUMA_TRIG_MAX
TRIG_ULP = (1.6, 2.1)


def _horner(coefficients) -> str:
    """C text of the polynomial in z with these coefficients (lowest first), Horner's way."""
    *rest, top = [repr(float(v)) for v in coefficients]
    text = f"({top})" if top.startswith("-") else top
    for v in reversed(rest):
        text = f"({v} + z * {text})"
    return text


_TRIG = (_TRIG_TEMPLATE.replace("@SIN@", _horner(SIN_COEFFICIENTS))
         .replace("@COS@", _horner(COS_COEFFICIENTS))
         .replace("@ULP_NEAR@", str(TRIG_ULP[0])).replace("@ULP_FAR@", str(TRIG_ULP[1])))

_SOLVE3 = """\
/* x = A^-1 b for a symmetric positive definite 3x3 row-major A (the inertia matrix, whose
   diagonal holds the motor inertias), as the adjugate over the determinant: one division,
   where an L D L^T factorisation takes three in a chain, each waiting on the last.  Its
   error grows with A's condition number like the factorisation's, a few times faster at the
   extremes (measured against mpmath, relative to |x|: 4e-16 and 4e-16 with no payload, cond
   6.7; 3e-15 and 5e-15 at 100 kg, cond 84; 3e-12 and 6e-13 at 1e4 kg, cond 7.9e3), so at
   the payloads an arm carries it is as accurate; tests/codegen/test_puma_c.py checks the
   forward dynamics against numpy up to 100 kg */
static void puma_solve3(const double A[9], const double b[3], double x[3])
{
    const double c00 = A[4] * A[8] - A[5] * A[5], c01 = A[2] * A[5] - A[1] * A[8];
    const double c02 = A[1] * A[5] - A[2] * A[4], c11 = A[0] * A[8] - A[2] * A[2];
    const double c12 = A[1] * A[2] - A[0] * A[5], c22 = A[0] * A[4] - A[1] * A[1];
    const double r = 1.0 / (A[0] * c00 + A[1] * c01 + A[2] * c02);
    x[0] = (c00 * b[0] + c01 * b[1] + c02 * b[2]) * r;
    x[1] = (c01 * b[0] + c11 * b[1] + c12 * b[2]) * r;
    x[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) * r;
}

"""

_SOURCE = """\
/* puma_dynamics.c: generated by blocks.codegen from blocks.robot.dynamics (do not edit).
   Tables: the nominal arm's coefficients and the payload's polynomial basis (see
   blocks.codegen.puma), stored for the {nnz} coefficients that can be non-zero, which are
   all the evaluation touches; columns equal for every payload are evaluated once.
   Source hash {digest}. */
#include <math.h>
#include <string.h>
#include "puma_dynamics.h"

/* the coefficients that can be non-zero: their index in coef, the arm's value, and the
   payload's ten basis values */
#define PUMA_NNZ {nnz}
static const int puma_nz_index[PUMA_NNZ] = {{
    {index}
}};

static const double puma_arm_coef[PUMA_NNZ] = {{
    {arm}
}};

static const double puma_payload_basis[10][PUMA_NNZ] = {{
{basis}
}};

PUMA_API int puma_model_init(PumaModel *m, double payload_mass, const double payload_point[3],
                             const double coulomb[3], const double viscous[3])
{{
    double mono[10];
    const double *p = payload_point;
    int i, k;
    if (!m || !payload_point || !coulomb || !viscous) return -1;
    if (!isfinite(payload_mass) || payload_mass < 0.0) return 1;
    for (i = 0; i < 3; ++i) if (!isfinite(p[i])) return 2;
    for (i = 0; i < 3; ++i) if (!isfinite(coulomb[i]) || coulomb[i] < 0.0) return 3;
    for (i = 0; i < 3; ++i) if (!isfinite(viscous[i]) || viscous[i] < 0.0) return 4;
{monomials}
    memset(m->coef, 0, sizeof m->coef);
    for (i = 0; i < PUMA_NNZ; ++i) {{
        double payload = 0.0;
        for (k = 0; k < 10; ++k) payload += mono[k] * puma_payload_basis[k][i];
        m->coef[puma_nz_index[i]] = puma_arm_coef[i] + payload_mass * payload;
    }}
    for (i = 0; i < 3; ++i) {{
        m->coulomb[i] = coulomb[i];
        m->viscous[i] = viscous[i];
    }}
    return 0;
}}

/* K: the model's coefficients merged over f_a f_b = f_b f_a, the only numbers an evaluation
   reads ({nk} of them, against the {nnz} of coef it would otherwise gather every time) */
#define PUMA_NK {nk}
static void puma_merge(const double *c, double K[PUMA_NK])
{{
{merge}
}}

{trig}/* D (row-major), h = C(q, qd) qd and g = G(q) from the merged coefficients K */
static void puma_terms_merged(const double *K, const double q[3], const double qd[3],
                              double D[9], double h[3], double g[3])
{{
{features}
{terms}
}}

PUMA_API void puma_dynamics_terms(const PumaModel *m, const double q[3], const double qd[3],
                                  double D[9], double h[3], double g[3])
{{
    double K[PUMA_NK];
    puma_merge(m->coef, K);
    puma_terms_merged(K, q, qd, D, h, g);
}}

{solve3}/* qdd from the merged coefficients K and the friction of m */
static void puma_forward_merged(const double *K, const PumaModel *m, const double q[3],
                                const double qd[3], const double tau[3], double qdd[3])
{{
    double D[9], h[3], g[3], rhs[3];
    int i;
    puma_terms_merged(K, q, qd, D, h, g);
    for (i = 0; i < 3; ++i) {{
        const double sgn = (qd[i] > 0.0) - (qd[i] < 0.0);
        rhs[i] = tau[i] - h[i] - g[i] - (m->coulomb[i] * sgn + m->viscous[i] * qd[i]);
    }}
    puma_solve3(D, rhs, qdd);
}}

PUMA_API void puma_forward_dynamics(const PumaModel *m, const double q[3], const double qd[3],
                                    const double tau[3], double qdd[3])
{{
    double K[PUMA_NK];
    puma_merge(m->coef, K);
    puma_forward_merged(K, m, q, qd, tau, qdd);
}}

static int puma_all_finite(const double *v, int n)
{{
    int i;
    for (i = 0; i < n; ++i) if (!isfinite(v[i])) return 0;
    return 1;
}}

PUMA_API int puma_plant_step(const PumaModel *m, double x[9], const double tau[3], double dt,
                             int substeps)
{{
    /* a substep is good when its end state and the acceleration there are finite; that
       acceleration is the next substep's first RK4 stage, so nothing is evaluated twice */
    double q[3], qd[3], a1[3], a2[3], a3[3], a4[3], v2[3], v3[3], v4[3], p[3];
    double qn[3], qdn[3], an[3], K[PUMA_NK];
    double h;
    int s, i;
    if (!isfinite(dt) || dt <= 0.0 || substeps < 1) return -1;
    h = dt / substeps;
    puma_merge(m->coef, K);
    for (i = 0; i < 3; ++i) {{ q[i] = x[i]; qd[i] = x[3 + i]; }}
    puma_forward_merged(K, m, q, qd, tau, a1);
    if (!puma_all_finite(a1, 3)) return 0;
    for (i = 0; i < 3; ++i) x[6 + i] = a1[i];
    for (s = 0; s < substeps; ++s) {{
        for (i = 0; i < 3; ++i) {{ v2[i] = qd[i] + 0.5 * h * a1[i]; p[i] = q[i] + 0.5 * h * qd[i]; }}
        puma_forward_merged(K, m, p, v2, tau, a2);
        for (i = 0; i < 3; ++i) {{ v3[i] = qd[i] + 0.5 * h * a2[i]; p[i] = q[i] + 0.5 * h * v2[i]; }}
        puma_forward_merged(K, m, p, v3, tau, a3);
        for (i = 0; i < 3; ++i) {{ v4[i] = qd[i] + h * a3[i]; p[i] = q[i] + h * v3[i]; }}
        puma_forward_merged(K, m, p, v4, tau, a4);
        for (i = 0; i < 3; ++i) {{
            qn[i] = q[i] + (h / 6.0) * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qdn[i] = qd[i] + (h / 6.0) * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }}
        puma_forward_merged(K, m, qn, qdn, tau, an);
        if (!puma_all_finite(qn, 3) || !puma_all_finite(qdn, 3) || !puma_all_finite(an, 3))
            return s;
        for (i = 0; i < 3; ++i) {{
            q[i] = qn[i]; qd[i] = qdn[i]; a1[i] = an[i];
            x[i] = q[i]; x[3 + i] = qd[i]; x[6 + i] = a1[i];
        }}
    }}
    return substeps;
}}
"""


_LANES = """\
/* Generated by blocks.codegen.puma.lane_sources (do not edit): the dynamics of
   puma_dynamics.c for PUMA_LANES rows in lockstep, for the compiled engine's batched loops.
   Every quantity is an array [..][PUMA_LANES], so that the compiler evaluates the lanes
   with vector instructions (SSE2 holds two doubles, AVX2 four: the loops over l below are
   what gcc -O2 vectorizes); the arithmetic of each lane is that of puma_dynamics.c,
   operation for operation, so a lane gives the same bits as puma_plant_step. */
#define PUMA_LANES {lanes}
#define PUMA_LANE_NK {nk}

{trig}{solve3}
/* a model's coef merged into K[PUMA_LANE_NK] as puma_dynamics.c merges it (the caller
   spreads it over the lanes of K[PUMA_LANE_NK][PUMA_LANES], once per job) */
static void puma_merge_row(const double *c, double *K)
{{
{merge}
}}

/* D (row-major), h = C(q, qd) qd and g = G(q) of every lane */
static void puma_terms_lanes(const double *restrict K, const double q[restrict 3][PUMA_LANES],
                             const double qd[restrict 3][PUMA_LANES],
                             double D[restrict 9][PUMA_LANES], double h[restrict 3][PUMA_LANES],
                             double g[restrict 3][PUMA_LANES])
{{
{features}
    for (l = 0; l < PUMA_LANES; ++l) {{
{feature_values}
{terms}
    }}
}}

/* qdd of every lane; fr[i] the Coulomb, fr[3 + i] the viscous friction of joint i */
static void puma_forward_lanes(const double *restrict K, const double fr[restrict 6][PUMA_LANES],
                               const double q[restrict 3][PUMA_LANES],
                               const double qd[restrict 3][PUMA_LANES],
                               const double tau[restrict 3][PUMA_LANES],
                               double qdd[restrict 3][PUMA_LANES])
{{
    double D[9][PUMA_LANES], h[3][PUMA_LANES], g[3][PUMA_LANES], friction[3][PUMA_LANES];
    int i, l;
    puma_terms_lanes(K, q, qd, D, h, g);
    /* apart, because SSE2 cannot vectorize sgn's integer-to-double conversion */
    for (i = 0; i < 3; ++i)
        for (l = 0; l < PUMA_LANES; ++l) {{
            const double sgn = (qd[i][l] > 0.0) - (qd[i][l] < 0.0);
            friction[i][l] = fr[i][l] * sgn + fr[3 + i][l] * qd[i][l];
        }}
    for (l = 0; l < PUMA_LANES; ++l) {{  /* no inner loops, which gcc -O2 would not vectorize */
        const double A[9] = {{D[0][l], D[1][l], D[2][l], D[3][l], D[4][l], D[5][l], D[6][l],
                             D[7][l], D[8][l]}};
        const double rhs[3] = {{tau[0][l] - h[0][l] - g[0][l] - friction[0][l],
                               tau[1][l] - h[1][l] - g[1][l] - friction[1][l],
                               tau[2][l] - h[2][l] - g[2][l] - friction[2][l]}};
        double x[3];
        puma_solve3(A, rhs, x);
        qdd[0][l] = x[0]; qdd[1][l] = x[1]; qdd[2][l] = x[2];
    }}
}}

/* one sample of every lane, as puma_plant_step: x = (q, qd, qdd) [9][PUMA_LANES], RK4 with
   substeps steps of dt / substeps (dt > 0, substeps >= 1, checked by the caller), tau held.
   ok[l] becomes 0 when a substep of lane l ended in a non-finite state or acceleration
   (puma_plant_step would return less than substeps); such a lane's x is then meaningless. */
static void puma_step_lanes(const double *restrict K, const double fr[restrict 6][PUMA_LANES],
                            double x[restrict 9][PUMA_LANES], const double tau[restrict 3][PUMA_LANES],
                            double dt, int substeps, int ok[restrict PUMA_LANES])
{{
    double q[3][PUMA_LANES], qd[3][PUMA_LANES], a1[3][PUMA_LANES], a2[3][PUMA_LANES];
    double a3[3][PUMA_LANES], a4[3][PUMA_LANES], v2[3][PUMA_LANES], v3[3][PUMA_LANES];
    double v4[3][PUMA_LANES], p[3][PUMA_LANES];
    const double h = dt / substeps;
    int s, i, l;
    for (i = 0; i < 3; ++i)
        for (l = 0; l < PUMA_LANES; ++l) {{ q[i][l] = x[i][l]; qd[i][l] = x[3 + i][l]; }}
    puma_forward_lanes(K, fr, q, qd, tau, a1);
    for (l = 0; l < PUMA_LANES; ++l)
        ok[l] = isfinite(a1[0][l]) && isfinite(a1[1][l]) && isfinite(a1[2][l]);
    for (s = 0; s < substeps; ++s) {{
        for (i = 0; i < 3; ++i)
            for (l = 0; l < PUMA_LANES; ++l) {{
                v2[i][l] = qd[i][l] + 0.5 * h * a1[i][l];
                p[i][l] = q[i][l] + 0.5 * h * qd[i][l];
            }}
        puma_forward_lanes(K, fr, p, v2, tau, a2);
        for (i = 0; i < 3; ++i)
            for (l = 0; l < PUMA_LANES; ++l) {{
                v3[i][l] = qd[i][l] + 0.5 * h * a2[i][l];
                p[i][l] = q[i][l] + 0.5 * h * v2[i][l];
            }}
        puma_forward_lanes(K, fr, p, v3, tau, a3);
        for (i = 0; i < 3; ++i)
            for (l = 0; l < PUMA_LANES; ++l) {{
                v4[i][l] = qd[i][l] + h * a3[i][l];
                p[i][l] = q[i][l] + h * v3[i][l];
            }}
        puma_forward_lanes(K, fr, p, v4, tau, a4);
        for (i = 0; i < 3; ++i)
            for (l = 0; l < PUMA_LANES; ++l) {{
                q[i][l] = q[i][l] + (h / 6.0) * (qd[i][l] + 2.0 * v2[i][l] + 2.0 * v3[i][l] + v4[i][l]);
                qd[i][l] = qd[i][l] + (h / 6.0) * (a1[i][l] + 2.0 * a2[i][l] + 2.0 * a3[i][l] + a4[i][l]);
            }}
        puma_forward_lanes(K, fr, q, qd, tau, a1);
        for (l = 0; l < PUMA_LANES; ++l)
            for (i = 0; i < 3; ++i)
                ok[l] &= isfinite(q[i][l]) && isfinite(qd[i][l]) && isfinite(a1[i][l]);
    }}
    for (i = 0; i < 3; ++i)
        for (l = 0; l < PUMA_LANES; ++l) {{
            x[i][l] = q[i][l]; x[3 + i][l] = qd[i][l]; x[6 + i][l] = a1[i][l];
        }}
}}
"""


def lane_sources(lanes: int = 4) -> str:
    """C text (static functions, to follow ``#include "puma_dynamics.h"``) evaluating the
    dynamics of ``lanes`` batch rows at once with the arithmetic of ``puma_dynamics.c``:
    ``puma_merge_row``, ``puma_terms_lanes``, ``puma_forward_lanes`` and
    ``puma_step_lanes`` (see their comments).  Used by :mod:`blocks.codegen.batch`."""
    return _LANES.format(
        lanes=int(lanes), nk=len(merged_layout()[0]), solve3=_SOLVE3, trig=_TRIG,
        merge=_merge_body(),
        features=_features(lanes=True), feature_values=_feature_values(lanes=True),
        terms="\n".join("    " + line for line in
                        _eval_body("K[{} * PUMA_LANES + l]", "qd[{}][l]", "{}[{}][l]").splitlines()))


def trig_source() -> str:
    """C text of the own cosine and sine, ``puma_sincos_reduced`` (static, with
    ``PUMA_TRIG_MAX``; needs ``<math.h>``, includes ``<stdint.h>`` and ``<string.h>``): the
    plant's, for other C of the engine."""
    return _TRIG


@functools.lru_cache(maxsize=1)
def puma_sources() -> dict[str, str]:
    """The generated C: ``{"puma_dynamics.h": ..., "puma_dynamics.c": ...}`` (C99, no globals
    but constant tables, every function ``PUMA_API``); see the module docstring for the
    contract. Deterministic: the same model gives the same text."""
    arm, basis = payload_basis()
    pattern = coefficient_pattern()
    monomials = "\n".join(f"    mono[{k}] = {expr};" for k, expr in enumerate(_MONOMIALS))
    where = np.flatnonzero(pattern)
    tables = ",\n".join("    {\n        " + _c_array(b.ravel()[where], indent="        ") + "\n    }"
                        for b in basis)
    index = ",\n    ".join(", ".join(str(int(i)) for i in where[k:k + 12])
                           for k in range(0, where.size, 12))
    body = dict(index=index, arm=_c_array(arm.ravel()[where]), basis=tables, monomials=monomials,
                merge=_merge_body(), features=_features() + "\n" + _feature_values(),
                terms=_eval_body(), trig=_TRIG,
                nk=len(merged_layout()[0]), nnz=int(where.size), solve3=_SOLVE3)
    digest = hashlib.sha256(repr(sorted(body.items())).encode()).hexdigest()[:16]
    return {"puma_dynamics.h": _HEADER, "puma_dynamics.c": _SOURCE.format(digest=digest, **body)}
