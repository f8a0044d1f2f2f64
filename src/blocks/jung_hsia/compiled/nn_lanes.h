/* nn_lanes.h: the NN prefilter's outputs (eq. 16-18: the output error, the hidden error back
   through the previous pass, the forward pass with the weights after this tick's momentum
   step) for NN_LANES rows in lockstep, written once for every lane count: nn_batch.c includes
   it twice, with one lane (nn_outputs_row: any row, any size) and with NN_LOCKSTEP lanes
   (nn_outputs_lanes: the paper's networks four rows at a time in AVX builds).  Lane l is row
   r0 + l; every quantity is an array [..][NN_LANES] and the lane loop is outermost, so that
   with four lanes and constant sizes the loops inside it unroll (NN_UNROLL) and its body has
   no loop and no branch: the compiler then does the lanes side by side in vector registers,
   four per AVX instruction (a row's sums are dependent chains, which one row cannot spread
   over a vector), and reads each lane's weights straight from its row.  With one lane the
   lane loops are no loops and the arrays [..][1] plain vectors: the row code, its loops left
   to the compiler (with constant sizes for the paper's networks, run-time ones otherwise).
   The arithmetic of a lane is the same whatever the lane count, operation for operation, so
   a row gives the same bits in a lane as alone.

   The switches a lane loop would branch on (the gradient form, the activation, whether this
   tick learns) are arguments of always-inline functions that each caller passes as a
   constant, one call per case, so the code is written once and each inlined copy has them
   folded away.

   Define NN_LANES and NN_VARIANT (the name suffix: row, lanes) before including it; it
   undefines both.  It needs nn_batch.c's NNRows, NN_INLINE, NN_STEP, NN_SCALE, nn_tanh_many and
   sizes. */
#ifndef NN_LANES
#error "define NN_LANES (the rows evaluated in lockstep) before including nn_lanes.h"
#endif
#ifndef NN_VARIANT
#error "define NN_VARIANT (the suffix of this lane count's function names) before including nn_lanes.h"
#endif

#define NN_PASTE_(name, variant) name##_##variant
#define NN_PASTE(name, variant) NN_PASTE_(name, variant)
/* this lane count's copy of a function */
#define NN_LANED(name) NN_PASTE(name, NN_VARIANT)

#if NN_LANES > 1 && defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 8
#define NN_UNROLL _Pragma("GCC unroll 64")
#else
#define NN_UNROLL  /* one lane, whose loops may have run-time sizes; or a compiler where the
                      lanes' loops may stay loops: slower, the same bits */
#endif

/* lane arrays passed where their callee only reads them: C before C2X converts a pointer to
   an array to a pointer to a const array only by a cast (-Wpedantic) */
#define NN_IN(a) ((const double (*)[NN_LANES])(a))
/* element i of lane l's row of a row view (l and r0 the caller's) */
#define LANE(rows, i) ((rows).p[(r0 + l) * (rows).step + (i)])

/* this tick's inputs x (into their row, for the update), scaled into xs, and when learning the
   previous pass's, scaled into xps; the lane loops read the rows where they compute */
NN_INLINE void NN_LANED(nn_inputs)(const NNRows *job, const long r0, const Rows sc, const long learning,
                                   const long n, double xs[restrict][NN_LANES],
                                   double xps[restrict][NN_LANES])
{
    const long ni = 3 * n;
    long i, l;
    for (l = 0; l < NN_LANES; ++l)
        NN_UNROLL for (i = 0; i < n; ++i) {
            LANE(job->x, i) = LANE(job->q_d, i);
            LANE(job->x, n + i) = LANE(job->qd_d, i);
            LANE(job->x, 2 * n + i) = LANE(job->qdd_d, i);
            xs[i][l] = LANE(job->q_d, i) * LANE(sc, i);
            xs[n + i][l] = LANE(job->qd_d, i) * LANE(sc, n + i);
            xs[2 * n + i][l] = LANE(job->qdd_d, i) * LANE(sc, 2 * n + i);
        }
    if (learning)
        for (l = 0; l < NN_LANES; ++l)
            NN_UNROLL for (i = 0; i < ni; ++i) xps[i][l] = LANE(job->x_prev, i) * LANE(sc, i);
}

/* the output error g (gradients.output_error, diagonal gains): the plant model's error m
   mapped to the outputs, literal (the paper's form) or residual; literal a constant.  With
   n outputs (the torque compensator, n = 3: torque.torque_output_error) g = D̂(q_prev)⁻¹ m */
NN_INLINE void NN_LANED(nn_output_error)(const NNRows *job, const long r0, const long literal,
                                         const long n, const long no, double g[restrict][NN_LANES])
{
    long i, l;
    for (l = 0; l < NN_LANES; ++l) {
        NN_UNROLL for (i = 0; i < n; ++i) {
            const double kp = LANE(job->kp, i), kd = LANE(job->kd, i);
            const double e = LANE(job->eps, i), ed = LANE(job->eps_dot, i);
            double m = literal ? e / kp + ed / kd : e * kp + ed * kd;
            if (no != 2 * n) m += LANE(job->eps_ddot, i);
            if (no == n) {
                g[i][l] = m;
                continue;
            }
            g[i][l] = literal ? m * kp : m / kp;
            g[n + i][l] = literal ? m * kd : m / kd;
            if (no == 3 * n) g[2 * n + i][l] = m;
        }
        if (no == n && n == 3) {
            const double qd_zero[3] = {0.0, 0.0, 0.0};
            double D[9], h[3], grav[3], m[3], x[3];
            for (i = 0; i < 3; ++i) m[i] = g[i][l];
            job->terms(job->merged, &LANE(job->q_prev, 0), qd_zero, D, h, grav);
            puma_solve3(D, m, x);
            for (i = 0; i < 3; ++i) g[i][l] = x[i];
        }
    }
}

/* the hidden error delta: g back through W2 before this step, times the activation's slope
   at the previous pass's hidden values, which land in hp; sigmoid a constant */
NN_INLINE void NN_LANED(nn_hidden_error)(const NNRows *job, const long r0, const long sigmoid,
                                         const long nh, const long no,
                                         const double g[restrict][NN_LANES],
                                         double hp[restrict][NN_LANES],
                                         double delta[restrict][NN_LANES])
{
    long j, o, l;
    for (l = 0; l < NN_LANES; ++l)
        NN_UNROLL for (j = 0; j < nh; ++j) {
            const double v = LANE(job->h_prev, j);
            double s = 0.0;
            NN_UNROLL for (o = 0; o < no; ++o) s += g[o][l] * LANE(job->W2, o * (nh + 1) + j);
            hp[j][l] = v;
            delta[j][l] = s * (sigmoid ? v * (1.0 - v) : 1.0 - v * v);
        }
}

/* one layer's sums: out[o] = sum over i < n_in of w[o][i] in[i], plus the bias w[o][n_in];
   where stepped (a constant) each weight after the step of eq. 18 by error err[o] and the
   previous pass's input in_prev[i] (1 for the bias), as the update will commit it.  (The bias
   as one more input, 1.0, inside the loop gives the same bits but measured 8 % slower for one
   row without learning.) */
NN_INLINE void NN_LANED(nn_layer)(const NNRows *job, const long r0, const Rows W, const Rows dW,
                                  const long stepped, const long n_out, const long n_in,
                                  const double in[restrict][NN_LANES],
                                  const double err[restrict][NN_LANES],
                                  const double in_prev[restrict][NN_LANES],
                                  double out[restrict][NN_LANES])
{
    long o, i, l;
    for (l = 0; l < NN_LANES; ++l) {
        const double alpha = LANE(job->alpha, 0), eta = LANE(job->eta, 0);
        NN_UNROLL for (o = 0; o < n_out; ++o) {
            const long bias = o * (n_in + 1) + n_in;
            double s = 0.0;
            NN_UNROLL for (i = 0; i < n_in; ++i) {
                const long k = o * (n_in + 1) + i;
                const double w = stepped ? LANE(W, k) + NN_STEP(LANE(dW, k), err[o][l] * in_prev[i][l], alpha, eta)
                                         : LANE(W, k);
                s += w * in[i][l];
            }
            out[o][l] = s + (stepped ? LANE(W, bias) + NN_STEP(LANE(dW, bias), err[o][l], alpha, eta)
                                     : LANE(W, bias));
        }
    }
}

/* rows r0 .. r0 + NN_LANES - 1's tick of the outputs: phi_p, phi_d (phi_a where n_out is 3n),
   and for the update this tick's inputs x and hidden values h, and in grad whether it learned
   and the errors g and delta */
NN_INLINE void NN_LANED(nn_outputs)(const NNRows *job, const long r0, const long learning,
                                    const long n, const long nh, const long no)
{
    const long ni = 3 * n;
    const Rows sc = NN_SCALE(job);
    double xs[NN_MAX_IN][NN_LANES], xps[NN_MAX_IN][NN_LANES];
    double g[NN_MAX_IN][NN_LANES], y[NN_MAX_IN][NN_LANES];
    double hp[NN_MAX_HIDDEN][NN_LANES], delta[NN_MAX_HIDDEN][NN_LANES];
    double pre[NN_MAX_HIDDEN][NN_LANES], h[NN_MAX_HIDDEN][NN_LANES];
    long i, j, o, l;
    NN_LANED(nn_inputs)(job, r0, sc, learning, n, xs, xps);
    if (learning) {
        if (job->literal) NN_LANED(nn_output_error)(job, r0, 1, n, no, g);
        else NN_LANED(nn_output_error)(job, r0, 0, n, no, g);
        if (job->sigmoid) NN_LANED(nn_hidden_error)(job, r0, 1, nh, no, NN_IN(g), hp, delta);
        else NN_LANED(nn_hidden_error)(job, r0, 0, nh, no, NN_IN(g), hp, delta);
        NN_LANED(nn_layer)(job, r0, job->W1, job->dW1, 1, nh, ni, NN_IN(xs), NN_IN(delta), NN_IN(xps), pre);
    } else {
        NN_LANED(nn_layer)(job, r0, job->W1, job->dW1, 0, nh, ni, NN_IN(xs), 0, 0, pre);
    }
    if (job->sigmoid)  /* the logistic function as tanh: (tanh(s / 2) + 1) / 2 */
        for (l = 0; l < NN_LANES; ++l) NN_UNROLL for (j = 0; j < nh; ++j) pre[j][l] = pre[j][l] * 0.5;
    nn_tanh_many(&h[0][0], &pre[0][0], nh * NN_LANES);  /* elementwise: the same bits */
    if (job->sigmoid)
        for (l = 0; l < NN_LANES; ++l) NN_UNROLL for (j = 0; j < nh; ++j) h[j][l] = (h[j][l] + 1.0) * 0.5;
    if (learning)
        NN_LANED(nn_layer)(job, r0, job->W2, job->dW2, 1, no, nh, NN_IN(h), NN_IN(g), NN_IN(hp), y);
    else
        NN_LANED(nn_layer)(job, r0, job->W2, job->dW2, 0, no, nh, NN_IN(h), 0, 0, y);
    for (l = 0; l < NN_LANES; ++l) {  /* back to the rows: outputs, and the update's inputs */
        NN_UNROLL for (i = 0; i < n; ++i) {
            LANE(job->phi_p, i) = y[i][l];
            if (no >= 2 * n) LANE(job->phi_d, i) = y[n + i][l];
            if (no == 3 * n) LANE(job->phi_a, i) = y[2 * n + i][l];
        }
        NN_UNROLL for (j = 0; j < nh; ++j) LANE(job->h, j) = h[j][l];
        LANE(job->grad, 0) = learning ? 1.0 : 0.0;
        if (learning) {
            NN_UNROLL for (o = 0; o < no; ++o) LANE(job->grad, 1 + o) = g[o][l];
            NN_UNROLL for (j = 0; j < nh; ++j) LANE(job->grad, 1 + no + j) = delta[j][l];
        }
    }
}

#undef LANE
#undef NN_IN
#undef NN_UNROLL
#undef NN_LANED
#undef NN_PASTE
#undef NN_PASTE_
#undef NN_VARIANT
#undef NN_LANES
