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

__all__ = ["puma_sources", "payload_basis", "coefficient_pattern", "duplicate_columns", "NCOLS",
           "NPAIRS"]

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


def _coriolis_body(pattern: np.ndarray) -> str:
    """C statements h[k] = sum of out[9 + 9k + m] qq[m] over the non-zero Christoffel symbols."""
    lines = []
    for k in range(3):
        terms = [f"out[{9 + 9 * k + m}] * qq[{m}]" for m in range(9) if pattern[:, 9 + 9 * k + m].any()]
        lines.append(f"    h[{k}] = {' + '.join(terms) if terms else '0.0'};")
    return "\n".join(lines)


def _terms_body(pattern: np.ndarray, duplicates: dict[int, int]) -> str:
    """C statements computing out[0..38] from the model's coef and the feature products."""
    pattern = pattern.copy()
    pattern[:, list(duplicates)] = False
    used_pairs = sorted({int(p) for p in np.nonzero(pattern.any(axis=1))[0]})
    lines = []
    for p in used_pairs:
        a, b = divmod(p, 8)
        if a == 0 and b == 0:
            continue
        lines.append(f"    const double f{a}{b} = " + ("f[%d]" % b if a == 0 else
                     "f[%d]" % a if b == 0 else f"f[{a}] * f[{b}]") + ";")
    for j in range(NCOLS):
        if j in duplicates:
            continue
        terms = []
        for p in np.nonzero(pattern[:, j])[0]:
            a, b = divmod(int(p), 8)
            coef = f"c[{int(p) * NCOLS + j}]"
            terms.append(coef if (a, b) == (0, 0) else f"f{a}{b} * {coef}")
        lines.append(f"    out[{j}] = {' + '.join(terms) if terms else '0.0'};")
    lines += [f"    out[{j}] = out[{i}];" for j, i in sorted(duplicates.items())]
    return "\n".join(lines)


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

/* out = (f f^T) . coef over the structurally non-zero products, f the trig features */
static void puma_raw_terms(const double *c, const double q[3], double out[39])
{{
    const double q23 = q[1] + q[2];
    double f[8];
    f[0] = 1.0; f[1] = cos(q[1]); f[2] = cos(q[2]); f[3] = cos(q23);
    f[4] = 0.0; f[5] = sin(q[1]); f[6] = sin(q[2]); f[7] = sin(q23);
{terms}
}}

static void puma_split_terms(const double out[39], const double qd[3], double D[9], double h[3],
                             double g[3])
{{
    double qq[9];
    int i, j, k;
    for (i = 0; i < 9; ++i) D[i] = out[i];
    for (j = 0; j < 3; ++j)
        for (i = 0; i < 3; ++i) qq[3 * j + i] = qd[j] * qd[i];
    /* h_k = sum_ji Gamma[k, j, i] qd_j qd_i over the symbols that can be non-zero */
{coriolis}
    for (k = 0; k < 3; ++k) g[k] = out[36 + k];
}}

PUMA_API void puma_dynamics_terms(const PumaModel *m, const double q[3], const double qd[3],
                                  double D[9], double h[3], double g[3])
{{
    double out[39];
    puma_raw_terms(m->coef, q, out);
    puma_split_terms(out, qd, D, h, g);
}}

/* x = A^-1 b for a symmetric positive definite 3x3 row-major A (the inertia matrix, whose
   diagonal holds the motor inertias) by A = L diag(d) L^T */
static void puma_solve3(const double A[9], const double b[3], double x[3])
{{
    const double d0 = A[0];
    const double l10 = A[3] / d0, l20 = A[6] / d0;
    const double d1 = A[4] - l10 * A[3];
    const double l21 = (A[7] - l20 * A[3]) / d1;
    const double d2 = A[8] - l20 * A[6] - l21 * l21 * d1;
    const double y0 = b[0], y1 = b[1] - l10 * y0, y2 = b[2] - l20 * y0 - l21 * y1;
    x[2] = y2 / d2;
    x[1] = y1 / d1 - l21 * x[2];
    x[0] = y0 / d0 - l10 * x[1] - l20 * x[2];
}}

PUMA_API void puma_forward_dynamics(const PumaModel *m, const double q[3], const double qd[3],
                                    const double tau[3], double qdd[3])
{{
    double D[9], h[3], g[3], rhs[3];
    int i;
    puma_dynamics_terms(m, q, qd, D, h, g);
    for (i = 0; i < 3; ++i) {{
        const double sgn = (qd[i] > 0.0) - (qd[i] < 0.0);
        rhs[i] = tau[i] - h[i] - g[i] - (m->coulomb[i] * sgn + m->viscous[i] * qd[i]);
    }}
    puma_solve3(D, rhs, qdd);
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
    double qn[3], qdn[3], an[3];
    double h;
    int s, i;
    if (!isfinite(dt) || dt <= 0.0 || substeps < 1) return -1;
    h = dt / substeps;
    for (i = 0; i < 3; ++i) {{ q[i] = x[i]; qd[i] = x[3 + i]; }}
    puma_forward_dynamics(m, q, qd, tau, a1);
    if (!puma_all_finite(a1, 3)) return 0;
    for (i = 0; i < 3; ++i) x[6 + i] = a1[i];
    for (s = 0; s < substeps; ++s) {{
        for (i = 0; i < 3; ++i) {{ v2[i] = qd[i] + 0.5 * h * a1[i]; p[i] = q[i] + 0.5 * h * qd[i]; }}
        puma_forward_dynamics(m, p, v2, tau, a2);
        for (i = 0; i < 3; ++i) {{ v3[i] = qd[i] + 0.5 * h * a2[i]; p[i] = q[i] + 0.5 * h * v2[i]; }}
        puma_forward_dynamics(m, p, v3, tau, a3);
        for (i = 0; i < 3; ++i) {{ v4[i] = qd[i] + h * a3[i]; p[i] = q[i] + h * v3[i]; }}
        puma_forward_dynamics(m, p, v4, tau, a4);
        for (i = 0; i < 3; ++i) {{
            qn[i] = q[i] + (h / 6.0) * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qdn[i] = qd[i] + (h / 6.0) * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }}
        puma_forward_dynamics(m, qn, qdn, tau, an);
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
                terms=_terms_body(pattern, duplicate_columns()),
                coriolis=_coriolis_body(pattern), nnz=int(where.size))
    digest = hashlib.sha256(repr(sorted(body.items())).encode()).hexdigest()[:16]
    return {"puma_dynamics.h": _HEADER, "puma_dynamics.c": _SOURCE.format(digest=digest, **body)}
