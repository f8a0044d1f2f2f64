/* nn_batch.c: the NN prefilter's tick for blocks' compiled engine (see blocks.codegen.nn) */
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
} NNRows;

PUMA_API void nn_outputs(const NNRows *job, long learning);
PUMA_API void nn_outputs_unfrozen(const NNRows *job, long train);
PUMA_API void nn_update(const NNRows *job);

#define ROW(rows, r) ((rows).p + (r) * (rows).step)

/* tanh of the C's own (the hidden layer's activation; libm's is an expm1 call inside a tanh
   call): within 2 ulp of the exact value (1.5 ulp measured), checked against mpmath in
   tests/codegen/test_tanh_c.py.  |x| < 2^-27: x.  |x| < 0.55: x + x^3 P(x^2), P the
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

NN_INLINE void nn_scaled(double *xs, const double *x, const double *scale, long ni)
{
    long i;
    for (i = 0; i < ni; ++i) xs[i] = scale ? x[i] * scale[i] : x[i];
}

/* the sizes the engine allows (blocks.codegen.nn reads them from here: MAX_INPUTS,
   MAX_HIDDEN); n_out <= 3n = n_in, so an output-sized buffer is an input-sized one */
#define NN_MAX_IN 64
#define NN_MAX_HIDDEN 256

/* row r's tick of the outputs: the arithmetic every row gets, also in the lockstep code below */
NN_INLINE void nn_outputs_row(const NNRows *job, const long r, const long learning, const long n,
                              const long nh, const long no)
{
    const long ni = 3 * n, sigmoid = job->sigmoid, literal = job->literal;
    long i, j, o;
    double *x = ROW(job->x, r), *h = ROW(job->h, r), *grad = ROW(job->grad, r);
    double *g = grad + 1, *delta = grad + 1 + no;
    const double *W1 = ROW(job->W1, r), *W2 = ROW(job->W2, r);
    const double *dW1 = ROW(job->dW1, r), *dW2 = ROW(job->dW2, r);
    const double *scale = job->scale.p ? ROW(job->scale, r) : 0;
    const double eta = ROW(job->eta, r)[0], alpha = ROW(job->alpha, r)[0];
    const double *hp = ROW(job->h_prev, r);
    double y[NN_MAX_IN], xs[NN_MAX_IN], xps[NN_MAX_IN], pre[NN_MAX_HIDDEN];
    for (i = 0; i < n; ++i) {
        x[i] = ROW(job->q_d, r)[i];
        x[n + i] = ROW(job->qd_d, r)[i];
        x[2 * n + i] = ROW(job->qdd_d, r)[i];
    }
    nn_scaled(xs, x, scale, ni);
    grad[0] = learning ? 1.0 : 0.0;
    if (learning) {
        const double *kp = ROW(job->kp, r), *kd = ROW(job->kd, r);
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
        /* hidden error: back through the previous pass (its inputs, activations, and W2
           before this step) */
        nn_scaled(xps, ROW(job->x_prev, r), scale, ni);
        for (j = 0; j < nh; ++j) {
            double s = 0.0;
            for (o = 0; o < no; ++o) s += g[o] * W2[o * (nh + 1) + j];
            delta[j] = s * (sigmoid ? hp[j] * (1.0 - hp[j]) : 1.0 - hp[j] * hp[j]);
        }
    }
    /* forward pass with the weights after this tick's step */
    for (j = 0; j < nh; ++j) {
        const double *w = W1 + j * (ni + 1), *dw = dW1 + j * (ni + 1);
        double s = 0.0;
        if (learning) {
            for (i = 0; i < ni; ++i) s += (w[i] + NN_STEP(dw[i], delta[j] * xps[i], alpha, eta)) * xs[i];
            s += w[ni] + NN_STEP(dw[ni], delta[j], alpha, eta);
        } else {
            for (i = 0; i < ni; ++i) s += w[i] * xs[i];
            s += w[ni];
        }
        pre[j] = sigmoid ? s * 0.5 : s;
    }
    nn_tanh_many(h, pre, nh);
    if (sigmoid)
        for (j = 0; j < nh; ++j) h[j] = (h[j] + 1.0) * 0.5;
    for (o = 0; o < no; ++o) {
        const double *w = W2 + o * (nh + 1), *dw = dW2 + o * (nh + 1);
        double s = 0.0;
        if (learning) {
            for (j = 0; j < nh; ++j) s += (w[j] + NN_STEP(dw[j], g[o] * hp[j], alpha, eta)) * h[j];
            y[o] = s + (w[nh] + NN_STEP(dw[nh], g[o], alpha, eta));
        } else {
            for (j = 0; j < nh; ++j) s += w[j] * h[j];
            y[o] = s + w[nh];
        }
    }
    for (i = 0; i < n; ++i) {
        ROW(job->phi_p, r)[i] = y[i];
        ROW(job->phi_d, r)[i] = y[n + i];
        if (no == 3 * n) ROW(job->phi_a, r)[i] = y[2 * n + i];
    }
}

/* Rows in lockstep: NN_LANES rows at a time, every quantity an array [..][NN_LANES] and the
   lane loop outermost, with the loops inside it unrolled (the sizes are constants where this
   is used) so that its body has no loop and no branch: the compiler then does the lanes side
   by side in vector registers, four per AVX instruction (a row's sums are dependent chains,
   which one row cannot spread over a vector), and reads each lane's weights straight from
   its row.  Each lane does exactly nn_outputs_row's operations in its order, so a row gives
   the same bits in a lane as alone. */
#define NN_LANES 4
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 8
#define NN_UNROLL _Pragma("GCC unroll 64")
#else
#define NN_UNROLL  /* elsewhere the loops may stay loops: slower, the same bits */
#endif

/* the input scale of an unscaled network in the lanes: x * 1.0 is x, bit for bit, so the lanes
   need no switch (and a loop of multiplications vectorizes where gcc leaves a plain strided copy
   scalar, whose stores the vector loads after it would wait for) */
#define NN_ONES_8 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0
static const double nn_ones[NN_MAX_IN] = {NN_ONES_8, NN_ONES_8, NN_ONES_8, NN_ONES_8,
                                          NN_ONES_8, NN_ONES_8, NN_ONES_8, NN_ONES_8};
/* every one of them a 1.0: a compile error if NN_MAX_IN and the list above part ways */
typedef char nn_ones_fill_the_table[NN_MAX_IN == 64 ? 1 : -1];

/* nn_outputs_row for rows r0 .. r0 + NN_LANES - 1 (lane l is row r0 + l) */
NN_INLINE void nn_outputs_lanes(const NNRows *job, const long r0, const long learning,
                                const long n, const long nh, const long no)
{
    const long ni = 3 * n;
    const Rows sc = job->scale.p ? job->scale : (Rows){(double *)nn_ones, 0};
    double xs[NN_MAX_IN][NN_LANES], xps[NN_MAX_IN][NN_LANES];
    double m[NN_MAX_IN][NN_LANES], g[NN_MAX_IN][NN_LANES], y[NN_MAX_IN][NN_LANES];
    double hp[NN_MAX_HIDDEN][NN_LANES], delta[NN_MAX_HIDDEN][NN_LANES];
    double pre[NN_MAX_HIDDEN][NN_LANES], h[NN_MAX_HIDDEN][NN_LANES];
    long i, j, o, l;
/* element i of lane l's row of a row view */
#define LANE(rows, i) ((rows).p[(r0 + l) * (rows).step + (i)])
    /* the lane loops read the rows where they compute and hold only computed values, and the
       switches stay outside them, so that their bodies have no branch */
    for (l = 0; l < NN_LANES; ++l)
        NN_UNROLL for (i = 0; i < n; ++i) {
            xs[i][l] = LANE(job->q_d, i) * LANE(sc, i);
            xs[n + i][l] = LANE(job->qd_d, i) * LANE(sc, n + i);
            xs[2 * n + i][l] = LANE(job->qdd_d, i) * LANE(sc, 2 * n + i);
        }
    if (learning) {
        for (l = 0; l < NN_LANES; ++l)
            NN_UNROLL for (i = 0; i < ni; ++i) xps[i][l] = LANE(job->x_prev, i) * LANE(sc, i);
        if (job->literal)
            for (l = 0; l < NN_LANES; ++l)
                NN_UNROLL for (i = 0; i < n; ++i)
                    m[i][l] = LANE(job->eps, i) / LANE(job->kp, i) + LANE(job->eps_dot, i) / LANE(job->kd, i);
        else
            for (l = 0; l < NN_LANES; ++l)
                NN_UNROLL for (i = 0; i < n; ++i)
                    m[i][l] = LANE(job->eps, i) * LANE(job->kp, i) + LANE(job->eps_dot, i) * LANE(job->kd, i);
        if (no == 3 * n)
            for (l = 0; l < NN_LANES; ++l) NN_UNROLL for (i = 0; i < n; ++i) m[i][l] += LANE(job->eps_ddot, i);
        if (job->literal)
            for (l = 0; l < NN_LANES; ++l)
                NN_UNROLL for (i = 0; i < n; ++i) {
                    g[i][l] = m[i][l] * LANE(job->kp, i);
                    g[n + i][l] = m[i][l] * LANE(job->kd, i);
                }
        else
            for (l = 0; l < NN_LANES; ++l)
                NN_UNROLL for (i = 0; i < n; ++i) {
                    g[i][l] = m[i][l] / LANE(job->kp, i);
                    g[n + i][l] = m[i][l] / LANE(job->kd, i);
                }
        if (no == 3 * n)
            for (l = 0; l < NN_LANES; ++l) NN_UNROLL for (i = 0; i < n; ++i) g[2 * n + i][l] = m[i][l];
        for (l = 0; l < NN_LANES; ++l)  /* hidden error */
            NN_UNROLL for (j = 0; j < nh; ++j) {
                double s = 0.0;
                NN_UNROLL for (o = 0; o < no; ++o) s += g[o][l] * LANE(job->W2, o * (nh + 1) + j);
                delta[j][l] = s;
            }
        if (job->sigmoid)
            for (l = 0; l < NN_LANES; ++l)
                NN_UNROLL for (j = 0; j < nh; ++j) {
                    const double v = LANE(job->h_prev, j);
                    hp[j][l] = v;
                    delta[j][l] = delta[j][l] * (v * (1.0 - v));
                }
        else
            for (l = 0; l < NN_LANES; ++l)
                NN_UNROLL for (j = 0; j < nh; ++j) {
                    const double v = LANE(job->h_prev, j);
                    hp[j][l] = v;
                    delta[j][l] = delta[j][l] * (1.0 - v * v);
                }
        for (l = 0; l < NN_LANES; ++l) {  /* forward pass with the weights after this tick's step */
            const double alpha = LANE(job->alpha, 0), eta = LANE(job->eta, 0);
            NN_UNROLL for (j = 0; j < nh; ++j) {
                double s = 0.0;
                NN_UNROLL for (i = 0; i < ni; ++i)
                    s += (LANE(job->W1, j * (ni + 1) + i)
                          + NN_STEP(LANE(job->dW1, j * (ni + 1) + i), delta[j][l] * xps[i][l], alpha, eta))
                         * xs[i][l];
                pre[j][l] = s + (LANE(job->W1, j * (ni + 1) + ni)
                                 + NN_STEP(LANE(job->dW1, j * (ni + 1) + ni), delta[j][l], alpha, eta));
            }
        }
    } else {
        for (l = 0; l < NN_LANES; ++l)
            NN_UNROLL for (j = 0; j < nh; ++j) {
                double s = 0.0;
                NN_UNROLL for (i = 0; i < ni; ++i) s += LANE(job->W1, j * (ni + 1) + i) * xs[i][l];
                pre[j][l] = s + LANE(job->W1, j * (ni + 1) + ni);
            }
    }
    if (job->sigmoid)
        for (l = 0; l < NN_LANES; ++l) NN_UNROLL for (j = 0; j < nh; ++j) pre[j][l] = pre[j][l] * 0.5;
    nn_tanh_many(&h[0][0], &pre[0][0], nh * NN_LANES);  /* elementwise: the same bits */
    if (job->sigmoid)
        for (l = 0; l < NN_LANES; ++l) NN_UNROLL for (j = 0; j < nh; ++j) h[j][l] = (h[j][l] + 1.0) * 0.5;
    if (learning)
        for (l = 0; l < NN_LANES; ++l) {
            const double alpha = LANE(job->alpha, 0), eta = LANE(job->eta, 0);
            NN_UNROLL for (o = 0; o < no; ++o) {
                double s = 0.0;
                NN_UNROLL for (j = 0; j < nh; ++j)
                    s += (LANE(job->W2, o * (nh + 1) + j)
                          + NN_STEP(LANE(job->dW2, o * (nh + 1) + j), g[o][l] * hp[j][l], alpha, eta))
                         * h[j][l];
                y[o][l] = s + (LANE(job->W2, o * (nh + 1) + nh)
                               + NN_STEP(LANE(job->dW2, o * (nh + 1) + nh), g[o][l], alpha, eta));
            }
        }
    else
        for (l = 0; l < NN_LANES; ++l)
            NN_UNROLL for (o = 0; o < no; ++o) {
                double s = 0.0;
                NN_UNROLL for (j = 0; j < nh; ++j) s += LANE(job->W2, o * (nh + 1) + j) * h[j][l];
                y[o][l] = s + LANE(job->W2, o * (nh + 1) + nh);
            }
    for (l = 0; l < NN_LANES; ++l) {  /* back to the rows: outputs, and the update's inputs */
        NN_UNROLL for (i = 0; i < n; ++i) {
            LANE(job->phi_p, i) = y[i][l];
            LANE(job->phi_d, i) = y[n + i][l];
            if (no == 3 * n) LANE(job->phi_a, i) = y[2 * n + i][l];
            LANE(job->x, i) = LANE(job->q_d, i);
            LANE(job->x, n + i) = LANE(job->qd_d, i);
            LANE(job->x, 2 * n + i) = LANE(job->qdd_d, i);
        }
        NN_UNROLL for (j = 0; j < nh; ++j) LANE(job->h, j) = h[j][l];
        LANE(job->grad, 0) = learning ? 1.0 : 0.0;
        if (learning) {
            NN_UNROLL for (o = 0; o < no; ++o) LANE(job->grad, 1 + o) = g[o][l];
            NN_UNROLL for (j = 0; j < nh; ++j) LANE(job->grad, 1 + no + j) = delta[j][l];
        }
    }
#undef LANE
}

/* Lockstep rows pay where a vector holds four doubles (AVX): with SSE2's two, loading each
   lane's weights from its own row costs what the halved arithmetic saves (blocks.codegen.nn
   has the figures).  The bits are the same either way; -DNN_LANES_ON=0 or 1 decides. */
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

/* the paper's networks: rows NN_LANES at a time (NN_LANES_ON), the remainder one by one */
NN_INLINE void nn_outputs_sized(const NNRows *job, const long learning, const long n,
                                const long nh, const long no)
{
    const long full = NN_LANES_ON ? job->rows - job->rows % NN_LANES : 0;
    long r;
    for (r = 0; r < full; r += NN_LANES) nn_outputs_lanes(job, r, learning, n, nh, no);
    for (; r < job->rows; ++r) nn_outputs_row(job, r, learning, n, nh, no);
}

PUMA_API void nn_outputs(const NNRows *job, long learning)
{
    long r;
    if (job->n == 3 && job->n_hidden == 6 && job->n_out == 9)        /* Schemes A, B */
        nn_outputs_sized(job, learning, 3, 6, 9);
    else if (job->n == 3 && job->n_hidden == 6 && job->n_out == 6)   /* Scheme C */
        nn_outputs_sized(job, learning, 3, 6, 6);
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
            nn_scaled(xps, xp, job->scale.p ? ROW(job->scale, r) : 0, ni);
            xps[ni] = 1.0;
            for (j = 0; j < nh; ++j) hps[j] = hp[j];
            hps[nh] = 1.0;
            nn_commit_layer(W2, dW2, no, nh, g, hps, alpha, eta);
            nn_commit_layer(W1, dW1, nh, ni, delta, xps, alpha, eta);
        }
        for (i = 0; i < ni; ++i) xp[i] = x[i];
        for (j = 0; j < nh; ++j) hp[j] = h[j];
        ROW(job->primed, r)[0] = 1.0;
    }
}

PUMA_API void nn_update(const NNRows *job)
{
    if (job->n == 3 && job->n_hidden == 6 && job->n_out == 9)
        nn_update_sized(job, 3, 6, 9);
    else if (job->n == 3 && job->n_hidden == 6 && job->n_out == 6)
        nn_update_sized(job, 3, 6, 6);
    else
        nn_update_sized(job, job->n, job->n_hidden, job->n_out);
}
