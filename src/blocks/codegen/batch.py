"""Batched C entry points of the compiled engine: one call runs every batch row of a block.

The plant and the computed-torque law, and the wrist-centre forward kinematics (a second
implementation of ``blocks.robot.kinematics.wrist_position``, checked against it).

They add no dynamics of their own: each row calls the contract functions of
``puma_dynamics.c`` (:mod:`blocks.codegen.puma`).  Every array argument is a pointer to row 0
and a row step in doubles, so the engine hands the simulator's (batch, width) arena views to
C without copying.  Models come as a table of the distinct ones and an index per row (NULL:
one model for all rows), gains with a row step (0: one for all rows), so payload, friction
and gains may differ per row.  A job struct holds all of it, so a tick costs
one foreign call with one argument.  Field order must match :mod:`blocks.codegen.engine`.
"""
from __future__ import annotations

from .nn import NN_C
from .puma import puma_sources

__all__ = ["engine_sources", "ENGINE_FILES"]

_BATCH_C = r"""/* puma_batch.c: batched entry points of blocks' compiled engine (see blocks.codegen.batch) */
#include <math.h>
#include "puma_dynamics.h"

typedef struct {
    const PumaModel *model; const long *model_of_row;  /* row r: model[model_of_row[r]], or
                                                          model[0] for every row if NULL */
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
    const PumaModel *model; const long *model_of_row;
    const double *kp; const double *kd; long gain_step;  /* diagonal gains, 3 per row */
    long rows;
    const double *q_r; long q_r_step;
    const double *qd_r; long qd_r_step;
    const double *qdd_r; long qdd_r_step;
    const double *q; long q_step;
    const double *qd; long qd_step;
    double *tau; long tau_step;
} PumaTorqueRows;

typedef struct {
    double a1, a2, a3, d1, z_offset, d4;      /* geometry, m (blocks.robot.kinematics) */
    long rows;
    const double *q; long q_step;             /* rad (3) */
    double *x; long x_step;                   /* wrist centre, base frame, m (3) */
} PumaWristRows;

PUMA_API void puma_plant_rows(const PumaPlantRows *job);
PUMA_API void puma_wrist_rows(const PumaWristRows *job);
PUMA_API void puma_plant_outputs(const PumaPlantRows *job);
PUMA_API void puma_torque_rows(const PumaTorqueRows *job);

/* x[k] -> x[k+1] for every row; a row whose step fails is set to NaN, as the numpy plant's
   state would be non-finite, so the simulator stops (or freezes the row) at the same tick */
PUMA_API void puma_plant_rows(const PumaPlantRows *job)
{
    long r;
    int i;
    for (r = 0; r < job->rows; ++r) {
        double *x = job->x + r * job->x_step;
        if (puma_plant_step(job->model + (job->model_of_row ? job->model_of_row[r] : 0), x, job->tau + r * job->tau_step,
                            job->dt, (int)job->substeps) != job->substeps)
            for (i = 0; i < 9; ++i) x[i] = NAN;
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

/* forward kinematics of the wrist centre, summed as blocks.robot.kinematics.wrist_position */
PUMA_API void puma_wrist_rows(const PumaWristRows *job)
{
    long r;
    for (r = 0; r < job->rows; ++r) {
        const double *q = job->q + r * job->q_step;
        double *x = job->x + r * job->x_step;
        const double c1 = cos(q[0]), s1 = sin(q[0]), c2 = cos(q[1]), s2 = sin(q[1]);
        const double c23 = cos(q[1] + q[2]), s23 = sin(q[1] + q[2]);
        const double u = job->a3 * c23 - job->d4 * s23, v = job->a3 * s23 + job->d4 * c23;
        const double X = job->a1 + job->a2 * c2 + u, Y = job->a2 * s2 + v;
        x[0] = c1 * X + s1 * job->z_offset;
        x[1] = s1 * X - c1 * job->z_offset;
        x[2] = job->d1 + Y;
    }
}

/* tau = D u + C qd + G + F(qd), u = qdd_r + K_D (qd_r - qd) + K_P (q_r - q), in the order
   blocks.arm.ComputedTorque.outputs sums it */
PUMA_API void puma_torque_rows(const PumaTorqueRows *job)
{
    long r;
    int i;
    for (r = 0; r < job->rows; ++r) {
        const PumaModel *m = job->model + (job->model_of_row ? job->model_of_row[r] : 0);
        const double *kp = job->kp + r * job->gain_step, *kd = job->kd + r * job->gain_step;
        const double *q_r = job->q_r + r * job->q_r_step, *qd_r = job->qd_r + r * job->qd_r_step;
        const double *qdd_r = job->qdd_r + r * job->qdd_r_step;
        const double *q = job->q + r * job->q_step, *qd = job->qd + r * job->qd_step;
        double *tau = job->tau + r * job->tau_step;
        double u[3], D[9], h[3], g[3];
        for (i = 0; i < 3; ++i) u[i] = qdd_r[i] + kd[i] * (qd_r[i] - qd[i]) + kp[i] * (q_r[i] - q[i]);
        puma_dynamics_terms(m, q, qd, D, h, g);
        for (i = 0; i < 3; ++i) {
            const double sgn = (qd[i] > 0.0) - (qd[i] < 0.0);
            double t = D[3 * i] * u[0] + D[3 * i + 1] * u[1] + D[3 * i + 2] * u[2];
            t += h[i];
            t += g[i];
            tau[i] = t + (m->coulomb[i] * sgn + m->viscous[i] * qd[i]);
        }
    }
}
"""

#: the files compiled into the engine's library
ENGINE_FILES = ["puma_dynamics.c", "puma_batch.c", "nn_batch.c"]


def engine_sources() -> dict[str, str]:
    """All C of the compiled engine: the contract files, ``puma_batch.c`` and the NN
    prefilter's ``nn_batch.c``."""
    return {**puma_sources(), "puma_batch.c": _BATCH_C, "nn_batch.c": NN_C}
