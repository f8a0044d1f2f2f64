/* puma_dynamics.c: the PUMA 560 links 1-3 dynamics of the contract puma_dynamics.h (see
   blocks.codegen.puma), shared by the FMU (compiled into its one translation unit with
   PUMA_API static) and the compiled engine (its lone rows).  The arithmetic is puma_lanes.h's
   with one lane, the code the engine's batched loops run eight rows at a time, so there is one
   RK4 step and one forward dynamics in C.  The numbers are generated from blocks.jung_hsia.robot's
   model: puma_tables.h (the nominal arm's coefficients and the payload's polynomial basis,
   for the coefficients that can be non-zero) and puma_terms.h (the evaluation). */
#include <math.h>
#include <string.h>
#include "puma_dynamics.h"
#include "puma_tables.h"

#define PUMA_LANES 1
#include "puma_lanes.h"

PUMA_API int puma_model_init(PumaModel *m, double payload_mass, const double payload_point[3],
                             const double coulomb[3], const double viscous[3])
{
    double mono[10];
    const double *p = payload_point;
    int i, k;
    if (!m || !payload_point || !coulomb || !viscous) return -1;
    if (!isfinite(payload_mass) || payload_mass < 0.0) return 1;
    for (i = 0; i < 3; ++i) if (!isfinite(p[i])) return 2;
    for (i = 0; i < 3; ++i) if (!isfinite(coulomb[i]) || coulomb[i] < 0.0) return 3;
    for (i = 0; i < 3; ++i) if (!isfinite(viscous[i]) || viscous[i] < 0.0) return 4;
    /* the payload's monomials, in the order of puma_payload_basis (blocks.codegen.puma.MONOMIALS) */
    mono[0] = 1;
    mono[1] = p[0];
    mono[2] = p[1];
    mono[3] = p[2];
    mono[4] = p[0] * p[0];
    mono[5] = p[1] * p[1];
    mono[6] = p[2] * p[2];
    mono[7] = p[0] * p[1];
    mono[8] = p[0] * p[2];
    mono[9] = p[1] * p[2];
    memset(m->coef, 0, sizeof m->coef);
    for (i = 0; i < PUMA_NNZ; ++i) {
        double payload = 0.0;
        for (k = 0; k < 10; ++k) payload += mono[k] * puma_payload_basis[k][i];
        m->coef[puma_nz_index[i]] = puma_arm_coef[i] + payload_mass * payload;
    }
    for (i = 0; i < 3; ++i) {
        m->coulomb[i] = coulomb[i];
        m->viscous[i] = viscous[i];
    }
    return 0;
}

/* a contract array double[n] is laid out as one lane's [n][1], so the functions below hand
   the caller's arrays to the lane code as they are: copying them in and out cost 8 ns of a
   puma_dynamics_terms of 72 */
#define PUMA_LANE(a) ((double (*)[1])(a))
#define PUMA_LANE_IN(a) ((const double (*)[1])(a))

PUMA_API void puma_terms_merged(const double *K, const double q[3], const double qd[3],
                                double D[9], double h[3], double g[3])
{
    puma_terms_lanes(K, PUMA_LANE_IN(q), PUMA_LANE_IN(qd), PUMA_LANE(D), PUMA_LANE(h),
                     PUMA_LANE(g));
}

PUMA_API int puma_plant_step_merged(const double *K, const double fr[6], double x[9],
                                    const double tau[3], double dt, int substeps)
{
    int done[1];
    if (!isfinite(dt) || dt <= 0.0 || substeps < 1) return -1;
    puma_step_lanes(K, PUMA_LANE_IN(fr), PUMA_LANE(x), PUMA_LANE_IN(tau), dt, substeps, done);
    return done[0];
}

PUMA_API void puma_dynamics_terms(const PumaModel *m, const double q[3], const double qd[3],
                                  double D[9], double h[3], double g[3])
{
    double K[PUMA_NK];
    puma_merge_row(m->coef, K);
    puma_terms_merged(K, q, qd, D, h, g);
}

/* the Coulomb and viscous friction of m, as the lane code reads them (fr[6][1]) */
static void puma_friction_lane(const PumaModel *m, double fr[6])
{
    int i;
    for (i = 0; i < 3; ++i) { fr[i] = m->coulomb[i]; fr[3 + i] = m->viscous[i]; }
}

PUMA_API void puma_forward_dynamics(const PumaModel *m, const double q[3], const double qd[3],
                                    const double tau[3], double qdd[3])
{
    double K[PUMA_NK], fr[6];
    puma_merge_row(m->coef, K);
    puma_friction_lane(m, fr);
    puma_forward_lanes(K, PUMA_LANE_IN(fr), PUMA_LANE_IN(q), PUMA_LANE_IN(qd), PUMA_LANE_IN(tau),
                       PUMA_LANE(qdd));
}

PUMA_API int puma_plant_step(const PumaModel *m, double x[9], const double tau[3], double dt,
                             int substeps)
{
    double K[PUMA_NK], fr[6];
    if (!isfinite(dt) || dt <= 0.0 || substeps < 1) return -1;
    puma_merge_row(m->coef, K);
    puma_friction_lane(m, fr);
    return puma_plant_step_merged(K, fr, x, tau, dt, substeps);
}
