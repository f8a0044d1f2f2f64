"""Generate the PUMA 560 dynamics in plain C99 from the Python model (one source of truth).

The C is real files next to this module (``puma_dynamics.h``, ``puma_dynamics.c``,
``puma_lanes.h``, ``puma_trig.h``, ``puma_solve3.h``, ``puma_friction.h``); what comes from
the model is generated into two headers they include.  ``puma_tables.h`` holds numbers only:
the quadratic-form coefficients of :func:`blocks.jung_hsia.robot.dynamics._coefficients` that can be
non-zero (the nominal arm's and the payload's basis) and the tables that merge them.
``puma_terms.h`` holds the evaluation of D, h and g, whose structure (which products of the
trigonometric features enter which term) is read off those coefficients and written as
straight-line sums: the only generated code, because an evaluation driven by index tables
would load each product's index and value where the sums use constants and registers.

The contract (shared by the FMU in :mod:`blocks.fmu` and the compiled engine)
------------------------------------------------------------------------------
``puma_sources()`` returns ``{file name: text}`` of every file ``puma_dynamics.c`` is compiled
from, the contract ``puma_dynamics.h`` among them. The header declares, each function ``PUMA_API`` (empty unless the includer defines it, e.g. as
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
    void puma_terms_merged(const double *K, const double q[3], const double qd[3],
                           double D[9], double h[3], double g[3]);
    int  puma_plant_step_merged(const double *K, const double fr[6], double x[9],
                                const double tau[3], double dt, int substeps);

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
``blocks.jung_hsia.arm.plant.PumaPlant.update``: ``substeps`` classic RK4 steps of dt/substeps with τ
held, then x[6:9] = q̈ at the end under τ.  It returns the number of substeps that ended in a
finite state (``== substeps`` on success).  On a failure x[0:6] hold the state after the last
good substep and x[6:9] the acceleration there under τ (a substep only counts as good when
that acceleration is finite too; when the very first evaluation fails, x is unchanged).
dt must be finite and > 0 and substeps >= 1; otherwise it returns -1 and leaves x unchanged.

``puma_terms_merged`` and ``puma_plant_step_merged`` are ``puma_dynamics_terms`` and
``puma_plant_step`` (the same bits) for a caller that merged the model once: ``K`` its
``coef`` merged (below; ``puma_merge_row`` of ``puma_lanes.h``), ``fr`` its Coulomb then
viscous friction.  The compiled engine merges each model when it sets a job up and its lone
rows call these: merging at every call cost 40 ns of a 110 ns ``puma_dynamics_terms``.  The
arrays of a call must not overlap (the one-lane code reads and writes them in place).

How an evaluation is kept cheap (the plant makes 21 per sample)
---------------------------------------------------------------
Each function first merges the model's coefficients over f_a f_b = f_b f_a and c² + s² = 1
(:func:`merged_layout`) into the 76 numbers the evaluation reads (``puma_plant_step`` once
per call, not per evaluation; the ``_merged`` functions not at all; by the index tables ``puma_merge_count`` and
``puma_merge_index`` of ``puma_terms.h``), then evaluates D's upper triangle, the distinct
Christoffel symbols and G as straight-line sums; h_k is assembled from the symbols with the
products q̇_i q̇_j.  Cosine and sine are the C's own (``puma_trig.h``: a Cody-Waite reduction
and minimax polynomials, within 2.1 ulp of exact, libm beyond 1e5 rad), because libm's sincos
was 40 % of the plant's time and cannot be vectorized.  The evaluation, the forward dynamics
and the RK4 step are written once for rows in lockstep (``puma_lanes.h``, arrays
[..][PUMA_LANES]): ``puma_dynamics.c`` is that code with one lane (a contract array
double[n] is one lane's [n][1], handed over as it is), the engine's batched loops
(:mod:`blocks.jung_hsia.compiled.batch`) the same code with eight, which the compiler evaluates two rows
per SSE2 instruction (four per AVX2 one); a row gets the same bits either way.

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
from blocks.codegen.csource import c_doubles, c_file

__all__ = ["puma_sources", "payload_basis", "coefficient_pattern", "duplicate_columns",
           "merged_layout", "NCOLS", "NPAIRS", "PUMA_FILES", "SIN_COEFFICIENTS",
           "COS_COEFFICIENTS", "TRIG_ULP"]

NPAIRS = 64  # products f_a f_b of the eight trigonometric features
NCOLS = 39  # 9 (D) + 27 (Christoffel symbols) + 3 (G)
#: the payload's monomials, in the order of the basis (puma_model_init in puma_dynamics.c
#: writes them out in this order)
MONOMIALS = ("1", "p[0]", "p[1]", "p[2]", "p[0] * p[0]", "p[1] * p[1]", "p[2] * p[2]",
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


# C names of the features f[1..7] (joints numbered from 1, as in blocks.jung_hsia.robot.dynamics)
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


def _features() -> str:
    """C statements computing cos_of[n][l] and sin_of[n][l] of the angles n of :func:`_angles`
    for every lane l: the branch-free puma_sincos_reduced in a loop over angles and lanes with
    one call site, so that gcc inlines it and vectorizes the loop (the two angles of one row
    make one SSE2 vector), then libm's cos and sin for the rare angles beyond its range."""
    n_angles = len(_angles())
    exprs = [e.format(q1="q[1][l]", q2="q[2][l]") for e in _angles().values()]
    lines = [f"    double angle[{n_angles}][PUMA_LANES], cos_of[{n_angles}][PUMA_LANES], "
             f"sin_of[{n_angles}][PUMA_LANES];", "    int far, l, n;",
             "    for (l = 0; l < PUMA_LANES; ++l) {"]
    lines += [f"        angle[{n}][l] = {e};" for n, e in enumerate(exprs)] + ["    }"]
    loop = [f"    for (n = 0; n < {n_angles}; ++n)", "        for (l = 0; l < PUMA_LANES; ++l)"]
    pad = "            "
    lines += loop + [f"{pad}puma_sincos_reduced(angle[n][l], &cos_of[n][l], &sin_of[n][l]);"]
    fallback = [f"{pad}if (!(fabs(angle[n][l]) <= PUMA_TRIG_MAX)) {{",
                f"{pad}    cos_of[n][l] = cos(angle[n][l]);",
                f"{pad}    sin_of[n][l] = sin(angle[n][l]);", f"{pad}}}"]
    # the lanes first ask at once whether any angle is beyond the range: gcc vectorizes that
    # loop (an OR of comparisons), not the one with the calls, a scalar test per angle and lane
    lines += ["    far = 0;"] + loop + [f"{pad}far |= !(fabs(angle[n][l]) <= PUMA_TRIG_MAX);"]
    lines += ["    if (far)"] + ["    " + line for line in loop + fallback]
    return "\n".join(lines)


def _feature_values() -> str:
    """C declarations taking lane l's features (c2, s2, ...) out of the arrays of
    :func:`_features`."""
    used = _used_features()
    lines = [f"        const double {_FEATURE[a + k]} = {table}[{n}][l];"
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


#: the real C files of the dynamics (in this package), which puma_sources() returns with the
#: generated puma_tables.h and puma_terms.h
PUMA_FILES = ("puma_dynamics.h", "puma_dynamics.c", "puma_lanes.h", "puma_trig.h",
              "puma_solve3.h", "puma_friction.h")

#: the own sine and cosine (``puma_trig.h``), for other C of the engine and for the tests
_TRIG = c_file("puma_trig.h", __package__)
#: S and C of blocks.jung_hsia.compiled.minimax (lowest first), as puma_trig.h holds them: sin r = r + r
#: z S(z), cos r = 1 - z/2 + z^2 C(z), z = r^2, |r| <= pi/4; tests/codegen/test_trig_c.py
#: derives them again
SIN_COEFFICIENTS = c_doubles(_TRIG, "puma_sin_coefficients")
COS_COEFFICIENTS = c_doubles(_TRIG, "puma_cos_coefficients")
#: the error bounds (ulp) the tests hold the C to, below 1000 rad and up to PUMA_TRIG_MAX
TRIG_ULP = (1.6, 2.1)


def _digest(*parts: str) -> str:
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:16]


def _tables_header() -> str:
    """puma_tables.h: the coefficients that can be non-zero (their index in coef), the arm's
    values and the payload's basis (numbers only)."""
    arm, basis = payload_basis()
    where = np.flatnonzero(coefficient_pattern())
    index = ",\n    ".join(", ".join(str(int(i)) for i in where[k:k + 12])
                           for k in range(0, where.size, 12))
    tables = ",\n".join("    {\n        " + _c_array(b.ravel()[where], indent="        ") + "\n    }"
                        for b in basis)
    body = (f"#define PUMA_NNZ {where.size}\n"
            f"static const int puma_nz_index[PUMA_NNZ] = {{\n    {index}\n}};\n\n"
            f"static const double puma_arm_coef[PUMA_NNZ] = {{\n    {_c_array(arm.ravel()[where])}\n}};\n\n"
            f"/* basis k multiplies monomial k of the payload point: {', '.join(MONOMIALS)} */\n"
            f"static const double puma_payload_basis[10][PUMA_NNZ] = {{\n{tables}\n}};\n")
    return (f"/* puma_tables.h: generated by blocks.jung_hsia.compiled.puma from blocks.jung_hsia.robot.dynamics (do not "
            f"edit; source hash {_digest(body)}).\n"
            f"   The nominal arm's coefficients and the payload's polynomial basis, stored for the "
            f"{where.size}\n   coefficients that can be non-zero, which are all the evaluation "
            f"touches (puma_model_init). */\n"
            f"#ifndef PUMA_TABLES_H\n#define PUMA_TABLES_H\n\n{body}\n#endif /* PUMA_TABLES_H */\n")


#: the shapes (terms added, terms subtracted) of the merged coefficients, one loop each in
#: puma_merge_row (puma_lanes.h): loops of fixed arity, where one loop over all of them with
#: counts per entry took 100 ns per merge against 40 (a call of puma_dynamics_terms: 177 ns
#: against 117; the merge written out as straight-line code: 81)
MERGE_SHAPES = ((1, 0), (2, 0), (3, 0), (1, 1))


def _merge_tables() -> str:
    """C tables of the merge (see merged_layout), one per shape of :data:`MERGE_SHAPES`:
    ``puma_merge_<added>_<subtracted>[n] = {k, indices added..., indices subtracted...}``."""
    merged, _ = merged_layout()
    rows: dict[tuple[int, int], list] = {shape: [] for shape in MERGE_SHAPES}
    for k, (plus, minus) in enumerate(merged):
        shape = (len(plus), len(minus))
        if shape not in rows:  # a model the hand-written loops do not cover
            raise ValueError(f"merged coefficient {k} adds {shape[0]} and subtracts {shape[1]} "
                             f"coefficients: puma_merge_row has no loop of that shape")
        rows[shape].append((k, *plus, *minus))
    out = ["/* merged coefficient k = the sum of the coefficients listed after it, less the last "
           "one where\n   the table subtracts one (puma_merge_row) */"]
    for (p, m), entries in rows.items():
        if not entries:
            raise ValueError(f"no merged coefficient of shape {(p, m)}: drop its loop")
        cells = [f"{{{', '.join(map(str, e))}}}" for e in entries]
        text = ",\n    ".join(", ".join(cells[i:i + 6]) for i in range(0, len(cells), 6))
        out.append(f"static const short puma_merge_{p}_{m}[{len(entries)}][{1 + p + m}] = {{\n"
                   f"    {text}\n}};")
    return "\n".join(out) + "\n"


def _terms_header() -> str:
    """puma_terms.h: the merge tables and puma_terms_lanes, for any PUMA_LANES."""
    merged, _ = merged_layout()
    terms = "\n".join("    " + line for line in
                      _eval_body("K[{} * PUMA_LANES + l]", "qd[{}][l]", "{}[{}][l]").splitlines())
    body = f"""#define PUMA_NK {len(merged)}
{_merge_tables()}
/* D (row-major), h = C(q, qd) qd and g = G(q) of every lane, from the merged coefficients
   K[PUMA_NK][PUMA_LANES] */
static void puma_terms_lanes(const double *restrict K, const double q[restrict 3][PUMA_LANES],
                             const double qd[restrict 3][PUMA_LANES],
                             double D[restrict 9][PUMA_LANES], double h[restrict 3][PUMA_LANES],
                             double g[restrict 3][PUMA_LANES])
{{
{_features()}
    for (l = 0; l < PUMA_LANES; ++l) {{
{_feature_values()}
{terms}
    }}
}}
"""
    return (f"/* puma_terms.h: generated by blocks.jung_hsia.compiled.puma from blocks.jung_hsia.robot.dynamics (do not "
            f"edit; source hash {_digest(body)}).\n"
            f"   The merge of a model's coefficients into the {len(merged)} the evaluation reads "
            f"(tables), and\n   the evaluation itself, written out as straight-line sums; for "
            f"puma_lanes.h, which includes it\n   after defining PUMA_LANES and puma_sincos_reduced. */\n"
            f"#ifndef PUMA_TERMS_H\n#define PUMA_TERMS_H\n\n{body}\n#endif /* PUMA_TERMS_H */\n")


@functools.lru_cache(maxsize=1)
def puma_sources() -> dict[str, str]:
    """Every file ``puma_dynamics.c`` is compiled from, ``{file name: text}``: the real files
    :data:`PUMA_FILES` and the generated ``puma_tables.h`` and ``puma_terms.h`` (C99, no
    globals but constant tables, every function ``PUMA_API``); see the module docstring for
    the contract. Deterministic: the same model gives the same text."""
    return {**{name: c_file(name, __package__) for name in PUMA_FILES},
            "puma_tables.h": _tables_header(), "puma_terms.h": _terms_header()}
