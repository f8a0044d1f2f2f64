/* nn_batch.c: the NN prefilter's tick for blocks' compiled engine (see
   blocks.jung_hsia.compiled.nn).  The outputs are written once, in nn_lanes.h, which this file
   includes twice: for one lane (nn_outputs_row: one row, of any size) and for NN_LOCKSTEP
   lanes (nn_outputs_lanes: the paper's networks four rows at a time in AVX builds).  The
   update, row by row, and what both share (the tanh, the momentum step) are here. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#ifndef PUMA_API
#define PUMA_API
#endif

/* the loops are written once and inlined with constant sizes for the paper's networks
   (3 joints, 6 hidden units), so the compiler unrolls them; other sizes take the row code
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
    Rows x, h;                      /* scratch: this tick's inputs and hidden activations */
    Rows grad;                      /* scratch (1 + n_out + n_hidden): learned flag, output
                                       error g, hidden error delta, for the update */
    /* the torque compensator (n_out = n = 3): its output error goes through the nominal
       inertia D̂ at the q its pass saw, evaluated by terms (puma_terms_merged of the engine's
       library, handed over as a pointer so that this file compiles alone) on the merged
       model; q is the input, q_prev the state; all NULL for the prefilter */
    void (*terms)(const double *K, const double q[3], const double qd[3], double D[9],
                  double h[3], double g[3]);
    const double *merged;
    Rows q, q_prev;
} NNRows;

PUMA_API void nn_outputs(const NNRows *job, long learning);
PUMA_API void nn_outputs_unfrozen(const NNRows *job, long train);
PUMA_API void nn_update(const NNRows *job);

#define ROW(rows, r) ((rows).p + (r) * (rows).step)

#include "puma_solve3.h"

/* tanh of the C's own (the hidden layer's activation; libm's is an expm1 call inside a tanh
   call): within 2 ulp of the exact value (1.5 ulp measured), checked against mpmath in
   tests/jung_hsia/compiled/test_tanh_c.py.  |x| < 2^-27: x.  |x| < 0.55: x + x^3 P(x^2), P the
   Chebyshev fit of degree 11 (mpmath.chebyfit) to (tanh(s) - s) / s^3 over s^2 in
   [0, 0.3025], relative error of tanh below 1e-19.  0.55 <= |x| < 22: 1 - 2 / (e^(2|x|) + 1),
   which is at least 1/2, so the subtraction loses nothing; e^y = 2^k e^r, r = y - k ln 2
   (Cody-Waite: ln2_hi has 20 trailing zero bits, so k ln2_hi is exact), e^r the Chebyshev fit
   of degree 12 on |r| <= 0.3466 (error below 5e-20).  |x| >= 22 (tanh rounds to +-1), inf
   and NaN: libm's tanh. */
NN_INLINE void nn_tanh_many(double *restrict t, const double *restrict x, const long n)
{
    long j;
    for (j = 0; j < n; ++j) {
        /* both branches for every element and a select by bit masks: no branch and no
           floating-point comparison (which may trap, so the compiler keeps it a branch), so
           two elements go through each SSE2 instruction */
        const double xj = x[j], ax = fabs(xj), z = xj * xj, y = 2.0 * ax;
        const double kd = y * 0x1.71547652b82fep+0 + 0x1.8p52;  /* k = round(y / ln 2) in the
                                                                   low bits of kd */
        const double k = kd - 0x1.8p52;
        const double r = (y - k * 0x1.62e42fef00000p-1) - k * 0x1.473de6af278edp-34;
        uint64_t bits, abs_bits, small_bits, big_bits, is_small;
        double scale, big, small;
        double p = 0x1.08378067f032ap-17;
        p = p * z - 0x1.1adede7706052p-15;
        p = p * z + 0x1.8c93b7d5aba25p-14;
        p = p * z - 0x1.f41d11ba745a0p-13;
        p = p * z + 0x1.3547bfaa42508p-11;
        p = p * z - 0x1.7da25da5066b5p-10;
        p = p * z + 0x1.d6d3c60009e9cp-9;
        p = p * z - 0x1.226e3539b9272p-7;
        p = p * z + 0x1.664f48822e9a5p-6;
        p = p * z - 0x1.ba1ba1ba1a732p-5;
        p = p * z + 0x1.1111111111109p-3;
        p = p * z - 0x1.5555555555555p-2;
        double e = 0x1.1f8b4a1b3366dp-29;
        e = e * r + 0x1.af78680b74e6ap-26;
        e = e * r + 0x1.27e4cc14949bfp-22;
        e = e * r + 0x1.71dde764392d5p-19;
        e = e * r + 0x1.a01a01adc417ap-16;
        e = e * r + 0x1.a01a01b804f3bp-13;
        e = e * r + 0x1.6c16c16c14d72p-10;
        e = e * r + 0x1.111111110db6dp-7;
        e = e * r + 0x1.5555555555559p-5;
        e = e * r + 0x1.5555555555562p-3;
        e = e * r + 0x1.0000000000000p-1;
        e = e * r + 0x1.0000000000000p+0;
        e = e * r + 0x1.0000000000000p+0;
        memcpy(&bits, &kd, sizeof bits);
        bits = (bits + 1023) << 52;  /* 2^k: k + 1023 in the exponent field */
        memcpy(&scale, &bits, sizeof scale);
        big = copysign(1.0 - 2.0 / (e * scale + 1.0), xj);
        small = xj + xj * (z * p);
        memcpy(&abs_bits, &ax, sizeof abs_bits);
        memcpy(&small_bits, &small, sizeof small_bits);
        memcpy(&big_bits, &big, sizeof big_bits);
        /* all ones where |x| < 0.55 (the bits of 0.55; both are below 2^63 as integers, so
           the sign of their difference is their order) */
        is_small = 0 - ((abs_bits - 0x3FE199999999999AULL) >> 63);
        bits = (small_bits & is_small) | (big_bits & ~is_small);
        memcpy(&t[j], &bits, sizeof bits);
    }
    for (j = 0; j < n; ++j) {  /* rare: tiny (tanh rounds to x, and keeps the sign of zero),
                                  huge (rounds to +-1), inf and NaN */
        const double ax = fabs(x[j]);
        if (ax < 0x1p-27) t[j] = x[j];
        else if (!(ax < 22.0)) t[j] = tanh(x[j]);
    }
}

/* The step of eq. 18 for one weight: dW·α + grad·η (numpy's momentum_step, in its order).
   The outputs use the weight it gives, W + step, for the forward pass; the update commits
   the same numbers, recomputed, so nothing of the size of the weights is written twice. */
#define NN_STEP(dw, grad, alpha, eta) ((dw) * (alpha) + (grad) * (eta))

/* the sizes the engine allows (blocks.jung_hsia.compiled.nn reads them from here: MAX_INPUTS,
   MAX_HIDDEN); n_out <= 3n = n_in, so an output-sized buffer is an input-sized one */
#define NN_MAX_IN 64
#define NN_MAX_HIDDEN 256

/* the input scale of an unscaled network: x * 1.0 is x, bit for bit, so the code needs no
   switch (and in the lanes a loop of multiplications vectorizes where gcc leaves a plain strided
   copy scalar, whose stores the vector loads after it would wait for) */
#define NN_ONES_8 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0
static const double nn_ones[NN_MAX_IN] = {NN_ONES_8, NN_ONES_8, NN_ONES_8, NN_ONES_8,
                                          NN_ONES_8, NN_ONES_8, NN_ONES_8, NN_ONES_8};
/* every one of them a 1.0: a compile error if NN_MAX_IN and the list above part ways */
typedef char nn_ones_fill_the_table[NN_MAX_IN == 64 ? 1 : -1];

/* the scale of row r's inputs (x_prev included): the input scale's row, or ones */
#define NN_SCALE(job) ((job)->scale.p ? (job)->scale : (Rows){(double *)nn_ones, 0})

/* the outputs, written once in nn_lanes.h: nn_outputs_row, one row (r0) of any size, and
   nn_outputs_lanes, rows r0 .. r0 + NN_LOCKSTEP - 1 in lockstep (sizes constant where it is
   used), which does each lane's arithmetic as nn_outputs_row does */
#define NN_LOCKSTEP 4
#define NN_LANES 1
#define NN_VARIANT row
#include "nn_lanes.h"
#define NN_LANES NN_LOCKSTEP
#define NN_VARIANT lanes
#include "nn_lanes.h"

/* Lockstep rows pay where a vector holds four doubles (AVX): with SSE2's two, loading each
   lane's weights from its own row costs what the halved arithmetic saves
   (blocks.jung_hsia.compiled.nn has the figures).  The bits are the same either way; -DNN_LANES_ON=0 or 1 decides. */
#ifndef NN_LANES_ON
#if defined(__AVX__)
#define NN_LANES_ON 1
#else
#define NN_LANES_ON 0
#endif
#endif
/* whether this build has them, for the tests (a silent fallback to the row code would pass
   every bit-identity test) */
const int nn_lanes_on = NN_LANES_ON;

/* the paper's networks: rows NN_LOCKSTEP at a time (NN_LANES_ON), the remainder one by one */
NN_INLINE void nn_outputs_sized(const NNRows *job, const long learning, const long n,
                                const long nh, const long no)
{
    const long full = NN_LANES_ON ? job->rows - job->rows % NN_LOCKSTEP : 0;
    long r;
    for (r = 0; r < full; r += NN_LOCKSTEP) nn_outputs_lanes(job, r, learning, n, nh, no);
    for (; r < job->rows; ++r) nn_outputs_row(job, r, learning, n, nh, no);
}

PUMA_API void nn_outputs(const NNRows *job, long learning)
{
    long r;
    if (job->n == 3 && job->n_hidden == 6 && job->n_out == 9)        /* Schemes A, B */
        nn_outputs_sized(job, learning, 3, 6, 9);
    else if (job->n == 3 && job->n_hidden == 6 && job->n_out == 6)   /* Scheme C */
        nn_outputs_sized(job, learning, 3, 6, 6);
    else if (job->n == 3 && job->n_hidden == 6 && job->n_out == 3)   /* torque compensator */
        nn_outputs_sized(job, learning, 3, 6, 3);
    else  /* run-time sizes: the lanes' loops would stay loops, which do not vectorize */
        for (r = 0; r < job->rows; ++r)
            nn_outputs_row(job, r, learning, job->n, job->n_hidden, job->n_out);
}

/* the learning switch of a network without freeze_after: train, and a forward pass exists to
   train (row 0's primed flag, as NNPrefilter._learning reads it) */
PUMA_API void nn_outputs_unfrozen(const NNRows *job, long train)
{
    nn_outputs(job, train && job->rows > 0 && ROW(job->primed, 0)[0] == 1.0);
}

/* one layer's momentum step, output o's weights (bias last) by error err[o] and input in
   (n_in + 1 values, the last 1.0 for the bias: err[o] * 1.0 is err[o], and one loop of even
   length over a row of W vectorizes); W and dW are distinct states */
NN_INLINE void nn_commit_layer(double *restrict W, double *restrict dW, const long n_out,
                               const long n_in, const double *restrict err,
                               const double *restrict in, double alpha, double eta)
{
    long o, i;
    for (o = 0; o < n_out; ++o) {
        double *restrict w = W + o * (n_in + 1), *restrict dw = dW + o * (n_in + 1);
        const double e = err[o];
        for (i = 0; i <= n_in; ++i) {
            const double step = NN_STEP(dw[i], e * in[i], alpha, eta);
            dw[i] = step;
            w[i] = w[i] + step;
        }
    }
}

/* commit the step the last outputs call used (if it learned), then cache this pass */
NN_INLINE void nn_update_sized(const NNRows *job, const long n, const long nh, const long no)
{
    const long ni = 3 * n;
    const Rows sc = NN_SCALE(job);
    long r, i, j;
    for (r = 0; r < job->rows; ++r) {
        const double *grad = ROW(job->grad, r), *g = grad + 1, *delta = grad + 1 + no;
        double *W1 = ROW(job->W1, r), *W2 = ROW(job->W2, r);
        double *dW1 = ROW(job->dW1, r), *dW2 = ROW(job->dW2, r);
        double *xp = ROW(job->x_prev, r), *hp = ROW(job->h_prev, r);
        const double *x = ROW(job->x, r), *h = ROW(job->h, r);
        if (grad[0] == 1.0) {
            const double eta = ROW(job->eta, r)[0], alpha = ROW(job->alpha, r)[0];
            double xps[NN_MAX_IN + 1], hps[NN_MAX_HIDDEN + 1];
            const double *s = ROW(sc, r);
            for (i = 0; i < ni; ++i) xps[i] = xp[i] * s[i];
            xps[ni] = 1.0;
            for (j = 0; j < nh; ++j) hps[j] = hp[j];
            hps[nh] = 1.0;
            nn_commit_layer(W2, dW2, no, nh, g, hps, alpha, eta);
            nn_commit_layer(W1, dW1, nh, ni, delta, xps, alpha, eta);
        }
        for (i = 0; i < ni; ++i) xp[i] = x[i];
        for (j = 0; j < nh; ++j) hp[j] = h[j];
        if (no == n) for (i = 0; i < n; ++i) ROW(job->q_prev, r)[i] = ROW(job->q, r)[i];
        ROW(job->primed, r)[0] = 1.0;
    }
}

PUMA_API void nn_update(const NNRows *job)
{
    if (job->n == 3 && job->n_hidden == 6 && job->n_out == 9)
        nn_update_sized(job, 3, 6, 9);
    else if (job->n == 3 && job->n_hidden == 6 && job->n_out == 6)
        nn_update_sized(job, 3, 6, 6);
    else if (job->n == 3 && job->n_hidden == 6 && job->n_out == 3)
        nn_update_sized(job, 3, 6, 3);
    else
        nn_update_sized(job, job->n, job->n_hidden, job->n_out);
}
