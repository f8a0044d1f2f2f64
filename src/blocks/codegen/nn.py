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

/* the row loops are written once and inlined with constant sizes for the paper's network
   (3 joints, 6 hidden units), so the compiler unrolls them; other sizes take the same code
   with run-time sizes */
#if defined(__GNUC__) || defined(__clang__)
#define NN_INLINE static inline __attribute__((always_inline))
#else
#define NN_INLINE static inline
#endif

typedef struct { double *p; long step; } Rows;  /* row r starts at p + r * step; step 0: one for all */

typedef struct {
    long rows, n, n_hidden, n_out;  /* n joints; n_out = 2n or 3n */
    long sigmoid, literal;          /* activation (else tanh), gradient form (else residual) */
    Rows kp, kd;                    /* (n) diagonal gains */
    Rows eta, alpha;                /* (1) learning rate, momentum */
    Rows scale;                     /* (3n) input scale; p NULL: unscaled */
    Rows q_d, qd_d, qdd_d, eps, eps_dot, eps_ddot, phi_p, phi_d, phi_a;
    Rows W1, W2, dW1, dW2, x_prev, h_prev, primed;   /* states */
    Rows W1n, W2n, D1, D2, x, h;                      /* scratch: what the update commits */
} NNRows;

PUMA_API void nn_outputs(const NNRows *job, long learning);
PUMA_API void nn_outputs_unfrozen(const NNRows *job, long train);
PUMA_API void nn_update(const NNRows *job);

#define ROW(rows, r) ((rows).p + (r) * (rows).step)

NN_INLINE void nn_outputs_sized(const NNRows *job, long learning, const long n, const long nh,
                                const long no)
{
    const long ni = 3 * n, w1 = nh * (ni + 1), w2 = no * (nh + 1);
    const long sigmoid = job->sigmoid, literal = job->literal, scaled = job->scale.p != 0;
    long r, i, j, o;
    for (r = 0; r < job->rows; ++r) {
        double *x = ROW(job->x, r), *h = ROW(job->h, r);
        double *W1n = ROW(job->W1n, r), *W2n = ROW(job->W2n, r);
        double *D1 = ROW(job->D1, r), *D2 = ROW(job->D2, r);
        const double *W1 = ROW(job->W1, r), *W2 = ROW(job->W2, r);
        const double *dW1 = ROW(job->dW1, r), *dW2 = ROW(job->dW2, r);
        const double *scale = scaled ? ROW(job->scale, r) : 0;
        double y[64], g[64], xs[64], delta[256];
        for (i = 0; i < n; ++i) {
            x[i] = ROW(job->q_d, r)[i];
            x[n + i] = ROW(job->qd_d, r)[i];
            x[2 * n + i] = ROW(job->qdd_d, r)[i];
        }
        if (learning) {
            const double eta = ROW(job->eta, r)[0], alpha = ROW(job->alpha, r)[0];
            const double *kp = ROW(job->kp, r), *kd = ROW(job->kd, r);
            const double *xp = ROW(job->x_prev, r), *hp = ROW(job->h_prev, r);
            const double *e = ROW(job->eps, r), *ed = ROW(job->eps_dot, r);
            const double *edd = no == 3 * n ? ROW(job->eps_ddot, r) : 0;
            for (i = 0; i < n; ++i) {  /* output error g (gradients.output_error, diagonal) */
                double m;
                if (literal) {
                    m = e[i] / kp[i] + ed[i] / kd[i];
                    if (edd) m += edd[i];
                    g[i] = m * kp[i];
                    g[n + i] = m * kd[i];
                } else {
                    m = e[i] * kp[i] + ed[i] * kd[i];
                    if (edd) m += edd[i];
                    g[i] = m / kp[i];
                    g[n + i] = m / kd[i];
                }
                if (edd) g[2 * n + i] = m;
            }
            for (i = 0; i < ni; ++i) xs[i] = scaled ? xp[i] * scale[i] : xp[i];
            /* backward through the previous pass (pre-update W2), then the momentum step */
            for (j = 0; j < nh; ++j) {
                double s = 0.0;
                for (o = 0; o < no; ++o) s += g[o] * W2[o * (nh + 1) + j];
                delta[j] = s * (sigmoid ? hp[j] * (1.0 - hp[j]) : 1.0 - hp[j] * hp[j]);
            }
            for (o = 0; o < no; ++o) {
                const long k0 = o * (nh + 1);
                for (j = 0; j < nh; ++j) {
                    D2[k0 + j] = dW2[k0 + j] * alpha + g[o] * hp[j] * eta;
                    W2n[k0 + j] = W2[k0 + j] + D2[k0 + j];
                }
                D2[k0 + nh] = dW2[k0 + nh] * alpha + g[o] * eta;
                W2n[k0 + nh] = W2[k0 + nh] + D2[k0 + nh];
            }
            for (j = 0; j < nh; ++j) {
                const long k0 = j * (ni + 1);
                for (i = 0; i < ni; ++i) {
                    D1[k0 + i] = dW1[k0 + i] * alpha + delta[j] * xs[i] * eta;
                    W1n[k0 + i] = W1[k0 + i] + D1[k0 + i];
                }
                D1[k0 + ni] = dW1[k0 + ni] * alpha + delta[j] * eta;
                W1n[k0 + ni] = W1[k0 + ni] + D1[k0 + ni];
            }
        } else {
            for (i = 0; i < w1; ++i) { W1n[i] = W1[i]; D1[i] = dW1[i]; }
            for (i = 0; i < w2; ++i) { W2n[i] = W2[i]; D2[i] = dW2[i]; }
        }
        /* forward pass with the new weights */
        for (i = 0; i < ni; ++i) xs[i] = scaled ? x[i] * scale[i] : x[i];
        for (j = 0; j < nh; ++j) {
            double s = 0.0;
            for (i = 0; i < ni; ++i) s += W1n[j * (ni + 1) + i] * xs[i];
            s += W1n[j * (ni + 1) + ni];
            h[j] = sigmoid ? (tanh(s * 0.5) + 1.0) * 0.5 : tanh(s);
        }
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

PUMA_API void nn_outputs(const NNRows *job, long learning)
{
    if (job->n == 3 && job->n_hidden == 6 && job->n_out == 9)        /* Schemes A, B */
        nn_outputs_sized(job, learning, 3, 6, 9);
    else if (job->n == 3 && job->n_hidden == 6 && job->n_out == 6)   /* Scheme C */
        nn_outputs_sized(job, learning, 3, 6, 6);
    else
        nn_outputs_sized(job, learning, job->n, job->n_hidden, job->n_out);
}

/* the learning switch of a network without freeze_after: train, and a forward pass exists to
   train (row 0's primed flag, as NNPrefilter._learning reads it) */
PUMA_API void nn_outputs_unfrozen(const NNRows *job, long train)
{
    nn_outputs(job, train && job->rows > 0 && ROW(job->primed, 0)[0] == 1.0);
}

NN_INLINE void nn_update_sized(const NNRows *job, const long ni, const long w1, const long w2,
                               const long nh)
{
    long r, i;
    for (r = 0; r < job->rows; ++r) {
        for (i = 0; i < w1; ++i) { ROW(job->W1, r)[i] = ROW(job->W1n, r)[i]; ROW(job->dW1, r)[i] = ROW(job->D1, r)[i]; }
        for (i = 0; i < w2; ++i) { ROW(job->W2, r)[i] = ROW(job->W2n, r)[i]; ROW(job->dW2, r)[i] = ROW(job->D2, r)[i]; }
        for (i = 0; i < ni; ++i) ROW(job->x_prev, r)[i] = ROW(job->x, r)[i];
        for (i = 0; i < nh; ++i) ROW(job->h_prev, r)[i] = ROW(job->h, r)[i];
        ROW(job->primed, r)[0] = 1.0;
    }
}

PUMA_API void nn_update(const NNRows *job)
{
    const long ni = 3 * job->n, nh = job->n_hidden;
    const long w1 = nh * (ni + 1), w2 = job->n_out * (nh + 1);
    if (ni == 9 && nh == 6 && job->n_out == 9)
        nn_update_sized(job, 9, 60, 63, 6);
    else
        nn_update_sized(job, ni, w1, w2, nh);
}
"""
