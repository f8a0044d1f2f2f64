"""C of the NN prefilter's tick for the compiled engine (:class:`blocks.nn.NNPrefilter`).

It computes what ``NNPrefilter.outputs`` and ``update`` compute with numpy (eq. 16-18:
the output error under the linear plant model with diagonal gains, back-propagation through
the previous forward pass, the momentum step, the forward pass), row by row, in the order
numpy sums, so the two agree to round-off.  The numpy code stays the reference; the engine
tests check one against the other over whole runs.  Field order of ``NNRows`` must match
:class:`blocks.codegen.engine._NNRows`.
"""
from __future__ import annotations

__all__ = ["NN_C"]

NN_C = r"""/* nn_batch.c: the NN prefilter's tick for blocks' compiled engine (see blocks.codegen.nn) */
#include <math.h>

#ifndef PUMA_API
#define PUMA_API
#endif

typedef struct { double *p; long step; } Rows;  /* row r starts at p + r * step */

typedef struct {
    long rows, n, n_hidden, n_out;  /* n joints; n_out = 2n or 3n */
    long sigmoid, literal;          /* activation (else tanh), gradient form (else residual) */
    const double *kp, *kd;          /* (n) diagonal gains */
    Rows eta, alpha;                /* step 0: one value for all rows */
    const double *scale;            /* (3n) input scale, or NULL */
    Rows q_d, qd_d, qdd_d, eps, eps_dot, eps_ddot, phi_p, phi_d, phi_a;
    Rows W1, W2, dW1, dW2, x_prev, h_prev, primed;   /* states */
    Rows W1n, W2n, D1, D2, x, h;                      /* scratch: what the update commits */
} NNRows;

PUMA_API void nn_outputs(const NNRows *job, long learning);
PUMA_API void nn_outputs_unfrozen(const NNRows *job, long train);
PUMA_API void nn_update(const NNRows *job);

#define ROW(rows, r) ((rows).p + (r) * (rows).step)

static void nn_activate(double *z, long n, long sigmoid)
{
    long j;
    for (j = 0; j < n; ++j)
        z[j] = sigmoid ? (tanh(z[j] * 0.5) + 1.0) * 0.5 : tanh(z[j]);
}

PUMA_API void nn_outputs(const NNRows *job, long learning)
{
    const long n = job->n, nh = job->n_hidden, no = job->n_out, ni = 3 * n;
    const long w1 = nh * (ni + 1), w2 = no * (nh + 1);
    long r, i, j, o;
    for (r = 0; r < job->rows; ++r) {
        double *x = ROW(job->x, r), *h = ROW(job->h, r);
        double *W1n = ROW(job->W1n, r), *W2n = ROW(job->W2n, r);
        double *D1 = ROW(job->D1, r), *D2 = ROW(job->D2, r);
        const double *W1 = ROW(job->W1, r), *W2 = ROW(job->W2, r);
        const double *dW1 = ROW(job->dW1, r), *dW2 = ROW(job->dW2, r);
        double y[64], g[64], xs[64], delta[256];
        for (i = 0; i < n; ++i) {
            x[i] = ROW(job->q_d, r)[i];
            x[n + i] = ROW(job->qd_d, r)[i];
            x[2 * n + i] = ROW(job->qdd_d, r)[i];
        }
        if (learning) {
            const double eta = ROW(job->eta, r)[0], alpha = ROW(job->alpha, r)[0];
            const double *xp = ROW(job->x_prev, r), *hp = ROW(job->h_prev, r);
            const double *e = ROW(job->eps, r), *ed = ROW(job->eps_dot, r);
            const double *edd = no == 3 * n ? ROW(job->eps_ddot, r) : 0;
            for (i = 0; i < n; ++i) {  /* output error g (gradients.output_error, diagonal) */
                double m;
                if (job->literal) {
                    m = e[i] / job->kp[i] + ed[i] / job->kd[i];
                    if (edd) m += edd[i];
                    g[i] = m * job->kp[i];
                    g[n + i] = m * job->kd[i];
                } else {
                    m = e[i] * job->kp[i] + ed[i] * job->kd[i];
                    if (edd) m += edd[i];
                    g[i] = m / job->kp[i];
                    g[n + i] = m / job->kd[i];
                }
                if (edd) g[2 * n + i] = m;
            }
            for (i = 0; i < ni; ++i) xs[i] = job->scale ? xp[i] * job->scale[i] : xp[i];
            /* backward through the previous pass (pre-update W2), then the momentum step */
            for (j = 0; j < nh; ++j) {
                double s = 0.0;
                for (o = 0; o < no; ++o) s += g[o] * W2[o * (nh + 1) + j];
                delta[j] = s * (job->sigmoid ? hp[j] * (1.0 - hp[j]) : 1.0 - hp[j] * hp[j]);
            }
            for (o = 0; o < no; ++o)
                for (j = 0; j <= nh; ++j) {
                    const long k = o * (nh + 1) + j;
                    const double grad = j < nh ? g[o] * hp[j] : g[o];
                    D2[k] = dW2[k] * alpha + grad * eta;
                    W2n[k] = W2[k] + D2[k];
                }
            for (j = 0; j < nh; ++j)
                for (i = 0; i <= ni; ++i) {
                    const long k = j * (ni + 1) + i;
                    const double grad = i < ni ? delta[j] * xs[i] : delta[j];
                    D1[k] = dW1[k] * alpha + grad * eta;
                    W1n[k] = W1[k] + D1[k];
                }
        } else {
            for (i = 0; i < w1; ++i) { W1n[i] = W1[i]; D1[i] = dW1[i]; }
            for (i = 0; i < w2; ++i) { W2n[i] = W2[i]; D2[i] = dW2[i]; }
        }
        /* forward pass with the new weights */
        for (i = 0; i < ni; ++i) xs[i] = job->scale ? x[i] * job->scale[i] : x[i];
        for (j = 0; j < nh; ++j) {
            double s = 0.0;
            for (i = 0; i < ni; ++i) s += W1n[j * (ni + 1) + i] * xs[i];
            h[j] = s + W1n[j * (ni + 1) + ni];
        }
        nn_activate(h, nh, job->sigmoid);
        for (o = 0; o < no; ++o) {
            double s = 0.0;
            for (j = 0; j < nh; ++j) s += W2n[o * (nh + 1) + j] * h[j];
            y[o] = s + W2n[o * (nh + 1) + nh];
        }
        for (i = 0; i < n; ++i) {
            ROW(job->phi_p, r)[i] = y[i];
            ROW(job->phi_d, r)[i] = y[n + i];
            if (no == 3 * n) ROW(job->phi_a, r)[i] = y[2 * n + i];
        }
    }
}

/* the learning switch of a network without freeze_after: train, and a forward pass exists to
   train (row 0's primed flag, as NNPrefilter._learning reads it) */
PUMA_API void nn_outputs_unfrozen(const NNRows *job, long train)
{
    nn_outputs(job, train && job->rows > 0 && ROW(job->primed, 0)[0] == 1.0);
}

PUMA_API void nn_update(const NNRows *job)
{
    const long ni = 3 * job->n, nh = job->n_hidden;
    const long w1 = nh * (ni + 1), w2 = job->n_out * (nh + 1);
    long r, i;
    for (r = 0; r < job->rows; ++r) {
        for (i = 0; i < w1; ++i) { ROW(job->W1, r)[i] = ROW(job->W1n, r)[i]; ROW(job->dW1, r)[i] = ROW(job->D1, r)[i]; }
        for (i = 0; i < w2; ++i) { ROW(job->W2, r)[i] = ROW(job->W2n, r)[i]; ROW(job->dW2, r)[i] = ROW(job->D2, r)[i]; }
        for (i = 0; i < ni; ++i) ROW(job->x_prev, r)[i] = ROW(job->x, r)[i];
        for (i = 0; i < nh; ++i) ROW(job->h_prev, r)[i] = ROW(job->h, r)[i];
        ROW(job->primed, r)[0] = 1.0;
    }
}
"""
