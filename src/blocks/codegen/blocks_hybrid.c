/* blocks_hybrid.c: the compiled engine's integration of continuous states between ticks
   (fixed-step rk4 over the whole batch) and the C of the blocks a hybrid plan evaluates
   inside it; see blocks.codegen.hybrid.  Every operation is the one the numpy code does, in
   its order (the build has -ffp-contract=off: no fused multiply-adds). */
#include <math.h>
#include <string.h>

typedef struct { const double *p; long step; } View;

typedef void (*runner_fn)(void);          /* the kernel's real type is given by its kind */
typedef void (*job_fn)(void *);
typedef void (*job_long_fn)(void *, long);

/* as blocks_runner.c's: f(job), f(job, extra), f(job, tick) */
typedef struct {
    runner_fn fn; void *job;
    long kind;
    long extra;
} HybridKernel;

static void run_all(const HybridKernel *k, const HybridKernel *end, long tick)
{
    for (; k < end; ++k) {
        if (k->kind == 0) ((job_fn)k->fn)(k->job);
        else ((job_long_fn)k->fn)(k->job, k->kind == 1 ? k->extra : tick);
    }
}

/* y = A x (+ B u) per row, A (n_out, n_x) and B (n_out, n_u) row-major, each product summed
   in index order from the first term; y written after the row is computed (y may be x: the
   discrete update x = A x + B u), as LTISystem's x@A.T, u@B.T and their sum */
typedef struct {
    long rows, n_out, n_x, n_u;
    View y, x, u;
    const double *A; const double *B;     /* B NULL: y = A x */
    double *scratch;                      /* n_out doubles */
} AffineJob;

void hybrid_affine(const AffineJob *job)
{
    /* the job's fields in locals: a store through y could alias them otherwise */
    const long rows = job->rows, n_out = job->n_out, n_x = job->n_x, n_u = job->n_u;
    const long x_step = job->x.step, u_step = job->u.step, y_step = job->y.step;
    const double *A = job->A, *B = job->B;
    double *scratch = job->scratch;
    long r, i, j;
    for (r = 0; r < rows; ++r) {
        const double *x = job->x.p + r * x_step;
        const double *u = B ? job->u.p + r * u_step : 0;
        double *y = (double *)job->y.p + r * y_step;
        for (i = 0; i < n_out; ++i) {
            const double *a = A + i * n_x;
            double s = n_x ? a[0] * x[0] : 0.0;
            for (j = 1; j < n_x; ++j) s = s + a[j] * x[j];
            if (B) {
                const double *b = B + i * n_u;
                double v = n_u ? b[0] * u[0] : 0.0;
                for (j = 1; j < n_u; ++j) v = v + b[j] * u[j];
                s = s + v;
            }
            scratch[i] = s;
        }
        for (i = 0; i < n_out; ++i) y[i] = scratch[i];
    }
}

/* the time the time-reading kernels of a hybrid plan read: k T at tick k (the first kernel
   of every tick), the stage times inside the integration */
typedef struct { double *clock; double T; } ClockJob;

void hybrid_set_clock(const ClockJob *job, long tick)
{
    *job->clock = (double)tick * job->T;
}

/* Step: y = after where t >= time - 1e-9 T (time one per row, or one for all), else before;
   the levels (rows or 1, width) */
typedef struct {
    long rows, width;
    View y;
    const double *clock; double T;
    const double *time; long time_step;
    const double *before; const double *after; long level_step;
} StepJob;

void hybrid_step(const StepJob *job)
{
    const double t = *job->clock;
    long r;
    for (r = 0; r < job->rows; ++r) {
        const int stepped = t >= job->time[r * job->time_step] - 1e-9 * job->T;
        const double *src = (stepped ? job->after : job->before) + r * job->level_step;
        memcpy((double *)job->y.p + r * job->y.step, src, (size_t)job->width * sizeof(double));
    }
}

/* Sine: y = ((sin(omega t + phase)) amp) + offset element-wise, the parameters
   (rows or 1, width); one set for all rows: row 0 computed and copied, as the block does */
typedef struct {
    long rows, width;
    View y;
    const double *clock;
    const double *omega, *phase, *amp, *offset; long param_step;
} SineJob;

void hybrid_sine(const SineJob *job)
{
    const double t = *job->clock;
    long r, c;
    const long computed = job->param_step ? job->rows : 1;
    for (r = 0; r < computed; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const long o = r * job->param_step;
        for (c = 0; c < job->width; ++c) {
            double v = job->omega[o + c] * t;
            v = v + job->phase[o + c];
            v = sin(v);
            v = v * job->amp[o + c];
            y[c] = v + job->offset[o + c];
        }
    }
    for (r = computed; r < job->rows; ++r)
        memcpy((double *)job->y.p + r * job->y.step, job->y.p, (size_t)job->width * sizeof(double));
}

/* The integration from t_k = k T to t_k+1 = (k + 1) T of a hybrid plan, as
   blocks.core.continuous.ContinuousPart's rk4: `substeps` classical rk4 steps, the live
   outputs recomputed at every stage, the derivative kernels writing dx; then the live
   outputs get their tick values back. */
typedef struct {
    double *arena; long rows, width;
    long n; const long *cols;              /* the continuous states: arena columns, packed */
    long n_saved; const long *saved_cols;  /* the live outputs' arena columns */
    const HybridKernel *live; long n_live;
    const HybridKernel *deriv; long n_deriv;
    double *dx;                            /* (rows, n), where the derivative kernels write */
    double *work;                          /* (rows, n) x 5, then (rows, n_saved) */
    double *clock;                         /* what the live time-reading kernels read, s */
    double T; long substeps;
} Rk4Job;

/* k = f(t, X): the states into the arena, the live outputs, dx = 0, the derivatives */
static void evaluate(const Rk4Job *job, double t, const double *X, double *k, long tick)
{
    const long n = job->n, rows = job->rows, width = job->width;
    const long *cols = job->cols;
    double *arena = job->arena;
    long r, c;
    for (r = 0; r < rows; ++r)
        for (c = 0; c < n; ++c) arena[r * width + cols[c]] = X[r * n + c];
    *job->clock = t;
    run_all(job->live, job->live + job->n_live, tick);
    memset(job->dx, 0, (size_t)(rows * n) * sizeof(double));
    run_all(job->deriv, job->deriv + job->n_deriv, tick);
    memcpy(k, job->dx, (size_t)(rows * n) * sizeof(double));
}

void hybrid_rk4(const Rk4Job *job, long tick)
{
    const long n = job->n, total = job->rows * job->n;
    double *X = job->work, *k1 = X + total, *k2 = k1 + total, *k3 = k2 + total;
    double *stage = k3 + total, *saved = stage + total;
    const double t0 = (double)tick * job->T, t1 = (double)(tick + 1) * job->T;
    double h = job->T / (double)job->substeps;
    long steps = (long)ceil((t1 - t0) / h - 1e-9), s, i, r, c;
    if (steps < 1) steps = 1;
    h = (t1 - t0) / (double)steps;
    for (r = 0; r < job->rows; ++r) {
        for (c = 0; c < n; ++c) X[r * n + c] = job->arena[r * job->width + job->cols[c]];
        for (c = 0; c < job->n_saved; ++c)
            saved[r * job->n_saved + c] = job->arena[r * job->width + job->saved_cols[c]];
    }
    for (s = 0; s < steps; ++s) {
        const double ts = t0 + (double)s * h;
        const double te = s == steps - 1 ? t1 : t0 + (double)(s + 1) * h;
        const double hs = te - ts, half = 0.5 * hs, sixth = hs / 6.0;
        evaluate(job, ts, X, k1, tick);
        for (i = 0; i < total; ++i) stage[i] = X[i] + half * k1[i];
        evaluate(job, ts + half, stage, k2, tick);
        for (i = 0; i < total; ++i) stage[i] = X[i] + half * k2[i];
        evaluate(job, ts + half, stage, k3, tick);
        for (i = 0; i < total; ++i) stage[i] = X[i] + hs * k3[i];
        evaluate(job, ts + hs, stage, stage, tick);   /* k4 */
        for (i = 0; i < total; ++i)
            X[i] = X[i] + sixth * ((k1[i] + 2.0 * (k2[i] + k3[i])) + stage[i]);
    }
    for (r = 0; r < job->rows; ++r) {
        for (c = 0; c < n; ++c) job->arena[r * job->width + job->cols[c]] = X[r * n + c];
        for (c = 0; c < job->n_saved; ++c)
            job->arena[r * job->width + job->saved_cols[c]] = saved[r * job->n_saved + c];
    }
    *job->clock = t0;
}

/* The derivatives at time t of the continuous states the arena holds (what one rk4 stage
   evaluates, for a model-exchange FMU whose importer integrates): the live outputs recomputed
   at t, then the derivative kernels; out (rows, n) gets them, packed as job->cols. The live
   outputs keep their values at t. */
void hybrid_derivatives(const Rk4Job *job, double t, long tick, double *out)
{
    const long n = job->n, rows = job->rows;
    *job->clock = t;
    run_all(job->live, job->live + job->n_live, tick);
    memset(job->dx, 0, (size_t)(rows * n) * sizeof(double));
    run_all(job->deriv, job->deriv + job->n_deriv, tick);
    memcpy(out, job->dx, (size_t)(rows * n) * sizeof(double));
}
