/* puma_batch.c: batched entry points of blocks' compiled engine (see blocks.codegen.batch) */
#include <math.h>
#include <stddef.h>
#include "puma_dynamics.h"

#include "puma_friction.h"

/* rows evaluated in lockstep (blocks.codegen.batch reads it from here: LANES, which has the
   measurements); the dynamics for them, the one-row code's for PUMA_LANES lanes */
#define PUMA_LANES 8
#include "puma_lanes.h"

/* what the lockstep loops read of PUMA_LANES rows' models: the merged coefficients and the
   Coulomb and viscous friction, lane by lane */
typedef struct { double K[PUMA_NK * PUMA_LANES]; double fr[6][PUMA_LANES]; } PumaLaneModels;

/* what the one-row code reads of a model: its merged coefficients and its Coulomb then
   viscous friction (puma_plant_step_merged, puma_terms_merged) */
typedef struct { double K[PUMA_NK]; double fr[6]; } PumaMergedModel;

typedef struct {
    const PumaMergedModel *merged; const long *model_of_row;  /* row r: merged[model_of_row[r]],
                                                  or merged[0] for every row if NULL */
    const PumaLaneModels *lanes;              /* rows g PUMA_LANES ...: lanes[g], or lanes[0]
                                                 for every group if model_of_row is NULL */
    long rows;
    double *x; long x_step;                   /* q, qd, qdd (9) */
    const double *tau; long tau_step;         /* N m (3) */
    double *q; long q_step;                   /* outputs (3 each) */
    double *qd; long qd_step;
    double *qdd; long qdd_step;
    double dt;                                /* s */
    long substeps;
} PumaPlantRows;

typedef struct {
    const PumaMergedModel *merged; const long *model_of_row; const PumaLaneModels *lanes;
    const double *kp; const double *kd; long gain_step;  /* diagonal gains, 3 per row */
    long rows;
    const double *q_r; long q_r_step;
    const double *qd_r; long qd_r_step;
    const double *qdd_r; long qdd_r_step;
    const double *q; long q_step;
    const double *qd; long qd_step;
    double *tau; long tau_step;
} PumaTorqueRows;

PUMA_API long puma_lane_models(const PumaModel *model, const long *model_of_row, long rows,
                               PumaLaneModels *out);
PUMA_API void puma_merged_models(const PumaModel *model, long count, PumaMergedModel *out);
PUMA_API void puma_plant_rows(const PumaPlantRows *job);
PUMA_API void puma_plant_outputs(const PumaPlantRows *job);
PUMA_API void puma_torque_rows(const PumaTorqueRows *job);

/* row r's merged model, for either job (both hold the same merged, model_of_row pair) */
#define ROW_MERGED(job, r) ((job)->merged + ((job)->model_of_row ? (job)->model_of_row[r] : 0))
/* the lockstep tables of rows r ... r + PUMA_LANES - 1, for either job */
#define LANE_MODELS(job, r) ((job)->lanes + ((job)->model_of_row ? (r) / PUMA_LANES : 0))

/* the rows that go through the lockstep loops: every group of PUMA_LANES rows, and the last
   rows too when they fill at least half a group (the empty lanes then repeat the last row,
   and their results are dropped; measured: batches of 5 and 7 rows then take as long with
   eight lanes as with four, where one by one they took a quarter longer) */
static long lockstep_rows(long rows)
{
    const long rest = rows % PUMA_LANES;
    return rest >= PUMA_LANES / 2 ? rows : rows - rest;
}

/* lane l of the group at row r: row r + l, or the last row for an empty lane */
#define LANE_ROW(job, r, l) ((r) + (l) < (job)->rows ? (r) + (l) : (job)->rows - 1)

/* out[g]: the lockstep tables of rows g PUMA_LANES ..., for every group of lanes, the last
   one perhaps part full (ceil(rows / PUMA_LANES) of them), or one when model_of_row is NULL
   (one model for every row); returns how many.  Merged once, when the engine sets a job up,
   rather than at every call for every row whose model differs from its lane's last (in a
   sweep each row has its own payload model). */
PUMA_API long puma_lane_models(const PumaModel *model, const long *model_of_row, long rows,
                               PumaLaneModels *out)
{
    const long groups = model_of_row ? (rows + PUMA_LANES - 1) / PUMA_LANES : 1;
    double K[PUMA_NK];
    long g, row;
    int l, k;
    for (g = 0; g < groups; ++g)
        for (l = 0; l < PUMA_LANES; ++l) {
            row = g * PUMA_LANES + l < rows ? g * PUMA_LANES + l : rows - 1;
            const PumaModel *m = model + (model_of_row ? model_of_row[row] : 0);
            puma_merge_row(m->coef, K);
            for (k = 0; k < PUMA_NK; ++k) out[g].K[k * PUMA_LANES + l] = K[k];
            for (k = 0; k < 3; ++k) {
                out[g].fr[k][l] = m->coulomb[k];
                out[g].fr[3 + k][l] = m->viscous[k];
            }
        }
    return groups;
}

/* out[i]: model[i] merged for the one-row code, for each of the count models; merged once,
   when the engine sets a job up: merging at every call was 40 ns of a puma_dynamics_terms
   of 110 */
PUMA_API void puma_merged_models(const PumaModel *model, long count, PumaMergedModel *out)
{
    long i;
    int k;
    for (i = 0; i < count; ++i) {
        puma_merge_row(model[i].coef, out[i].K);
        for (k = 0; k < 3; ++k) {
            out[i].fr[k] = model[i].coulomb[k];
            out[i].fr[3 + k] = model[i].viscous[k];
        }
    }
}

/* x[k] -> x[k+1] for every row; a row whose step fails is set to NaN, as the numpy plant's
   state would be non-finite, so the simulator stops (or freezes the row) at the same tick.
   Rows go PUMA_LANES at a time through puma_step_lanes (puma_plant_step_merged is the same
   code with one lane, so the same bits; see lockstep_rows), the others through
   puma_plant_step_merged. */
PUMA_API void puma_plant_rows(const PumaPlantRows *job)
{
    double x[9][PUMA_LANES], tau[3][PUMA_LANES];
    const int substeps = (int)job->substeps;
    long lockstep = lockstep_rows(job->rows), r;
    int done[PUMA_LANES], i, l;
    if (!isfinite(job->dt) || job->dt <= 0.0 || substeps < 1 || substeps != job->substeps)
        lockstep = 0;  /* then puma_plant_step refuses every row */
    for (r = 0; r < lockstep; r += PUMA_LANES) {
        const PumaLaneModels *m = LANE_MODELS(job, r);
        for (l = 0; l < PUMA_LANES; ++l) {
            const long row = LANE_ROW(job, r, l);
            const double *xr = job->x + row * job->x_step, *tr = job->tau + row * job->tau_step;
            for (i = 0; i < 9; ++i) x[i][l] = xr[i];
            for (i = 0; i < 3; ++i) tau[i][l] = tr[i];
        }
        puma_step_lanes(m->K, m->fr, x, PUMA_IN(tau), job->dt, substeps, done);
        for (l = 0; l < PUMA_LANES && r + l < job->rows; ++l) {
            double *xr = job->x + (r + l) * job->x_step;
            for (i = 0; i < 9; ++i) xr[i] = done[l] == substeps ? x[i][l] : NAN;
        }
    }
    for (; r < job->rows; ++r) {
        const PumaMergedModel *m = ROW_MERGED(job, r);
        double *xr = job->x + r * job->x_step;
        if (puma_plant_step_merged(m->K, m->fr, xr, job->tau + r * job->tau_step, job->dt,
                                   substeps) != job->substeps)
            for (i = 0; i < 9; ++i) xr[i] = NAN;
    }
}

PUMA_API void puma_plant_outputs(const PumaPlantRows *job)
{
    long r;
    int i;
    for (r = 0; r < job->rows; ++r) {
        const double *x = job->x + r * job->x_step;
        double *q = job->q + r * job->q_step, *qd = job->qd + r * job->qd_step;
        double *qdd = job->qdd + r * job->qdd_step;
        for (i = 0; i < 3; ++i) { q[i] = x[i]; qd[i] = x[3 + i]; qdd[i] = x[6 + i]; }
    }
}

/* tau = D u + C qd + G + F(qd), u = qdd_r + K_D (qd_r - qd) + K_P (q_r - q), in the order
   blocks.arm.ComputedTorque.outputs sums it, for row r with its D, h, g */
static void torque_row(const PumaTorqueRows *job, long r, const double D[9], const double h[3],
                       const double g[3])
{
    const PumaMergedModel *m = ROW_MERGED(job, r);
    const double *kp = job->kp + r * job->gain_step, *kd = job->kd + r * job->gain_step;
    const double *q_r = job->q_r + r * job->q_r_step, *qd_r = job->qd_r + r * job->qd_r_step;
    const double *qdd_r = job->qdd_r + r * job->qdd_r_step;
    const double *q = job->q + r * job->q_step, *qd = job->qd + r * job->qd_step;
    double *tau = job->tau + r * job->tau_step;
    double u[3];
    int i;
    for (i = 0; i < 3; ++i) u[i] = qdd_r[i] + kd[i] * (qd_r[i] - qd[i]) + kp[i] * (q_r[i] - q[i]);
    for (i = 0; i < 3; ++i) {
        double t = D[3 * i] * u[0] + D[3 * i + 1] * u[1] + D[3 * i + 2] * u[2];
        t += h[i];
        t += g[i];
        tau[i] = t + puma_friction(m->fr[i], m->fr[3 + i], qd[i]);
    }
}

/* D, h, g PUMA_LANES rows at a time (the same bits as puma_terms_merged; see
   lockstep_rows), the others one by one */
PUMA_API void puma_torque_rows(const PumaTorqueRows *job)
{
    double q[3][PUMA_LANES], qd[3][PUMA_LANES];
    double D[9][PUMA_LANES], h[3][PUMA_LANES], g[3][PUMA_LANES], Dr[9], hr[3], gr[3];
    const long lockstep = lockstep_rows(job->rows);
    long r;
    int i, l;
    for (r = 0; r < lockstep; r += PUMA_LANES) {
        for (l = 0; l < PUMA_LANES; ++l) {
            const long row = LANE_ROW(job, r, l);
            const double *qr = job->q + row * job->q_step, *qdr = job->qd + row * job->qd_step;
            for (i = 0; i < 3; ++i) { q[i][l] = qr[i]; qd[i][l] = qdr[i]; }
        }
        puma_terms_lanes(LANE_MODELS(job, r)->K, PUMA_IN(q), PUMA_IN(qd), D, h, g);
        for (l = 0; l < PUMA_LANES && r + l < job->rows; ++l) {
            for (i = 0; i < 9; ++i) Dr[i] = D[i][l];
            for (i = 0; i < 3; ++i) { hr[i] = h[i][l]; gr[i] = g[i][l]; }
            torque_row(job, r + l, Dr, hr, gr);
        }
    }
    for (; r < job->rows; ++r) {
        puma_terms_merged(ROW_MERGED(job, r)->K, job->q + r * job->q_step,
                          job->qd + r * job->qd_step, Dr, hr, gr);
        torque_row(job, r, Dr, hr, gr);
    }
}
