/* puma_wrist.c: the wrist centre of blocks' compiled engine (see blocks.codegen.batch) */
#include <math.h>
#include "puma_dynamics.h"

typedef struct {
    double a1, a2, a3, d1, z_offset, d4;      /* geometry, m (blocks.jung_hsia.robot.kinematics) */
    long rows;
    const double *q; long q_step;             /* rad (3) */
    double *x; long x_step;                   /* wrist centre, base frame, m (3) */
} PumaWristRows;

PUMA_API void puma_wrist_rows(const PumaWristRows *job);

/* cos and sin are the plant's own (libm's sincos was 1.8 % of a sweep chunk), libm's beyond
   PUMA_TRIG_MAX and for inf and NaN, as in the plant.  A file of its own, because gcc inlines
   puma_sincos_reduced (and so vectorizes the lockstep loops around it) only at a lone call
   site in a file: a second one in puma_batch.c made a sweep chunk a third slower. */
#include "puma_trig.h"

/* rows per pass of the wrist: their angles go through one loop of a fixed length, which
   gcc -O2 vectorizes (it does not vectorize a loop of a run-time length) */
#define WRIST_BLOCK 32

/* forward kinematics of the wrist centre, summed as blocks.jung_hsia.robot.kinematics.wrist_position */
PUMA_API void puma_wrist_rows(const PumaWristRows *job)
{
    double angle[3 * WRIST_BLOCK], c[3 * WRIST_BLOCK], s[3 * WRIST_BLOCK];
    long r0, r, rows;
    for (r0 = 0; r0 < job->rows; r0 += WRIST_BLOCK) {
        rows = job->rows - r0 < WRIST_BLOCK ? job->rows - r0 : WRIST_BLOCK;
        for (r = 0; r < WRIST_BLOCK; ++r) {  /* angle[n WRIST_BLOCK + r]: q1, q2, q2 + q3 */
            if (r < rows) {
                const double *q = job->q + (r0 + r) * job->q_step;
                angle[r] = q[0]; angle[WRIST_BLOCK + r] = q[1]; angle[2 * WRIST_BLOCK + r] = q[1] + q[2];
            } else {  /* the empty rows of a last block */
                angle[r] = angle[WRIST_BLOCK + r] = angle[2 * WRIST_BLOCK + r] = 0.0;
            }
        }
        for (r = 0; r < 3 * WRIST_BLOCK; ++r) puma_sincos_reduced(angle[r], &c[r], &s[r]);
        for (r = 0; r < 3 * WRIST_BLOCK; ++r)
            if (!(fabs(angle[r]) <= PUMA_TRIG_MAX)) { c[r] = cos(angle[r]); s[r] = sin(angle[r]); }
        for (r = 0; r < rows; ++r) {
            double *x = job->x + (r0 + r) * job->x_step;
            const double c1 = c[r], s1 = s[r], c2 = c[WRIST_BLOCK + r], s2 = s[WRIST_BLOCK + r];
            const double c23 = c[2 * WRIST_BLOCK + r], s23 = s[2 * WRIST_BLOCK + r];
            const double u = job->a3 * c23 - job->d4 * s23, v = job->a3 * s23 + job->d4 * c23;
            const double X = job->a1 + job->a2 * c2 + u, Y = job->a2 * s2 + v;
            x[0] = c1 * X + s1 * job->z_offset;
            x[1] = s1 * X - c1 * job->z_offset;
            x[2] = job->d1 + Y;
        }
    }
}
