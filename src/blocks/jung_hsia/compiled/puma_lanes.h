/* puma_lanes.h: the PUMA dynamics and the plant's RK4 step for PUMA_LANES rows in lockstep,
   written once for every lane count: puma_dynamics.c includes it with one lane (the contract
   functions the FMU and the engine's lone rows call), puma_batch.c with the engine's
   blocks.codegen.batch.LANES (its batched loops).  Every quantity is an array [..][PUMA_LANES],
   so that the compiler evaluates the lanes with vector instructions (SSE2 holds two doubles,
   AVX2 four: the loops over l below are what gcc -O2 vectorizes; with one lane they are plain
   scalar code); the arithmetic of each lane is the same whatever the lane count, operation
   for operation, so a row gives the same bits in a lane as alone.

   Define PUMA_LANES before including it, once per file (every function is static).  The
   evaluation of D, h and g, puma_terms_lanes, and the merge tables are generated from the
   model (puma_terms.h, blocks.codegen.puma). */
#ifndef PUMA_LANES
#error "define PUMA_LANES (the rows evaluated in lockstep) before including puma_lanes.h"
#endif

#include <math.h>
#include "puma_trig.h"
#include "puma_solve3.h"
#include "puma_friction.h"
#include "puma_terms.h"

/* lane arrays passed where their callee only reads them: C before C2X converts a pointer to
   an array to a pointer to a const array only by a cast (-Wpedantic) */
#define PUMA_IN(a) ((const double (*)[PUMA_LANES])(a))

/* the number of entries of a merge table */
#define PUMA_MERGE_ROWS(table) ((int)(sizeof table / sizeof table[0]))

/* a model's coef merged into K[PUMA_NK], as the tables of puma_terms.h list it (each sum left
   to right); the lockstep callers spread it over the lanes of K[PUMA_NK][PUMA_LANES], once per
   job */
static void puma_merge_row(const double *c, double *K)
{
    int n;
    for (n = 0; n < PUMA_MERGE_ROWS(puma_merge_1_0); ++n)
        K[puma_merge_1_0[n][0]] = c[puma_merge_1_0[n][1]];
    for (n = 0; n < PUMA_MERGE_ROWS(puma_merge_2_0); ++n)
        K[puma_merge_2_0[n][0]] = c[puma_merge_2_0[n][1]] + c[puma_merge_2_0[n][2]];
    for (n = 0; n < PUMA_MERGE_ROWS(puma_merge_3_0); ++n)
        K[puma_merge_3_0[n][0]] = c[puma_merge_3_0[n][1]] + c[puma_merge_3_0[n][2]]
                                  + c[puma_merge_3_0[n][3]];
    for (n = 0; n < PUMA_MERGE_ROWS(puma_merge_1_1); ++n)
        K[puma_merge_1_1[n][0]] = c[puma_merge_1_1[n][1]] - c[puma_merge_1_1[n][2]];
}

/* qdd of every lane; fr[i] the Coulomb, fr[3 + i] the viscous friction of joint i */
static void puma_forward_lanes(const double *restrict K, const double fr[restrict 6][PUMA_LANES],
                               const double q[restrict 3][PUMA_LANES],
                               const double qd[restrict 3][PUMA_LANES],
                               const double tau[restrict 3][PUMA_LANES],
                               double qdd[restrict 3][PUMA_LANES])
{
    double D[9][PUMA_LANES], h[3][PUMA_LANES], g[3][PUMA_LANES], friction[3][PUMA_LANES];
    int i, l;
    puma_terms_lanes(K, q, qd, D, h, g);
    /* apart, because SSE2 cannot vectorize sgn's integer-to-double conversion */
    for (i = 0; i < 3; ++i)
        for (l = 0; l < PUMA_LANES; ++l)
            friction[i][l] = puma_friction(fr[i][l], fr[3 + i][l], qd[i][l]);
    for (l = 0; l < PUMA_LANES; ++l) {  /* no inner loops, which gcc -O2 would not vectorize */
        const double A[9] = {D[0][l], D[1][l], D[2][l], D[3][l], D[4][l], D[5][l], D[6][l],
                             D[7][l], D[8][l]};
        const double rhs[3] = {tau[0][l] - h[0][l] - g[0][l] - friction[0][l],
                               tau[1][l] - h[1][l] - g[1][l] - friction[1][l],
                               tau[2][l] - h[2][l] - g[2][l] - friction[2][l]};
        double x[3];
        puma_solve3(A, rhs, x);
        qdd[0][l] = x[0]; qdd[1][l] = x[1]; qdd[2][l] = x[2];
    }
}

/* One sample of every lane, as blocks.arm.plant.PumaPlant.update: x = (q, qd, qdd)
   [9][PUMA_LANES], classic RK4 with substeps steps of dt / substeps (dt > 0, substeps >= 1,
   checked by the caller), tau held; then x[6:9] = qdd at the end under tau.

   done[l] counts lane l's good substeps: one is good when its end state and the acceleration
   there are finite, and a lane stops at its first bad one (== substeps: the whole sample).
   A lane's x then holds the state after its last good substep and the acceleration there;
   x[6:9] is left as it was when the very first evaluation is not finite.  That acceleration
   is the next substep's first RK4 stage, so nothing is evaluated twice.  The loop ends when
   no lane is left good (one lane: at its failure). */
static void puma_step_lanes(const double *restrict K, const double fr[restrict 6][PUMA_LANES],
                            double x[restrict 9][PUMA_LANES], const double tau[restrict 3][PUMA_LANES],
                            double dt, int substeps, int done[restrict PUMA_LANES])
{
    double q[3][PUMA_LANES], qd[3][PUMA_LANES], a1[3][PUMA_LANES], a2[3][PUMA_LANES];
    double a3[3][PUMA_LANES], a4[3][PUMA_LANES], v2[3][PUMA_LANES], v3[3][PUMA_LANES];
    double v4[3][PUMA_LANES], p[3][PUMA_LANES], qn[3][PUMA_LANES], qdn[3][PUMA_LANES];
    double an[3][PUMA_LANES];
    const double h = dt / substeps;
    int good[PUMA_LANES], started[PUMA_LANES], s, i, l, any;
    for (i = 0; i < 3; ++i)
        for (l = 0; l < PUMA_LANES; ++l) { q[i][l] = x[i][l]; qd[i][l] = x[3 + i][l]; }
    puma_forward_lanes(K, fr, PUMA_IN(q), PUMA_IN(qd), tau, a1);
    for (l = 0; l < PUMA_LANES; ++l) {
        good[l] = started[l] = isfinite(a1[0][l]) && isfinite(a1[1][l]) && isfinite(a1[2][l]);
        done[l] = 0;
    }
    for (s = 0; s < substeps; ++s) {
        for (any = 0, l = 0; l < PUMA_LANES; ++l) any |= good[l];
        if (!any) break;
        for (i = 0; i < 3; ++i)
            for (l = 0; l < PUMA_LANES; ++l) {
                v2[i][l] = qd[i][l] + 0.5 * h * a1[i][l];
                p[i][l] = q[i][l] + 0.5 * h * qd[i][l];
            }
        puma_forward_lanes(K, fr, PUMA_IN(p), PUMA_IN(v2), tau, a2);
        for (i = 0; i < 3; ++i)
            for (l = 0; l < PUMA_LANES; ++l) {
                v3[i][l] = qd[i][l] + 0.5 * h * a2[i][l];
                p[i][l] = q[i][l] + 0.5 * h * v2[i][l];
            }
        puma_forward_lanes(K, fr, PUMA_IN(p), PUMA_IN(v3), tau, a3);
        for (i = 0; i < 3; ++i)
            for (l = 0; l < PUMA_LANES; ++l) {
                v4[i][l] = qd[i][l] + h * a3[i][l];
                p[i][l] = q[i][l] + h * v3[i][l];
            }
        puma_forward_lanes(K, fr, PUMA_IN(p), PUMA_IN(v4), tau, a4);
        for (i = 0; i < 3; ++i)
            for (l = 0; l < PUMA_LANES; ++l) {
                qn[i][l] = q[i][l] + (h / 6.0) * (qd[i][l] + 2.0 * v2[i][l] + 2.0 * v3[i][l] + v4[i][l]);
                qdn[i][l] = qd[i][l] + (h / 6.0) * (a1[i][l] + 2.0 * a2[i][l] + 2.0 * a3[i][l] + a4[i][l]);
            }
        puma_forward_lanes(K, fr, PUMA_IN(qn), PUMA_IN(qdn), tau, an);
        for (l = 0; l < PUMA_LANES; ++l) {
            for (i = 0; i < 3; ++i)
                good[l] &= isfinite(qn[i][l]) && isfinite(qdn[i][l]) && isfinite(an[i][l]);
            done[l] += good[l];
        }
        /* a lane that failed keeps its last good state (selects, which vectorize) */
        for (i = 0; i < 3; ++i)
            for (l = 0; l < PUMA_LANES; ++l) {
                q[i][l] = good[l] ? qn[i][l] : q[i][l];
                qd[i][l] = good[l] ? qdn[i][l] : qd[i][l];
                a1[i][l] = good[l] ? an[i][l] : a1[i][l];
            }
    }
    for (i = 0; i < 3; ++i)
        for (l = 0; l < PUMA_LANES; ++l) {
            x[i][l] = q[i][l]; x[3 + i][l] = qd[i][l];
            x[6 + i][l] = started[l] ? a1[i][l] : x[6 + i][l];
        }
}
