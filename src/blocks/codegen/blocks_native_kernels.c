/* blocks_native_kernels.c: see blocks.codegen.native_kernels */
#include <math.h>
#include <string.h>

typedef struct { const double *p; long step; } View;

/* y = s0 u0 + s1 u1 + ..., summed left to right as blocks.library.Sum (signs +1 / -1) */
typedef struct {
    long rows, width, n;
    View y; const View *u; const long *signs;
} SumJob;

void native_sum(const SumJob *job)
{
    long r, c, i;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const double *u0 = job->u[0].p + r * job->u[0].step;
        if (job->n == 2) {
            const double *u1 = job->u[1].p + r * job->u[1].step;
            if (job->signs[1] > 0) for (c = 0; c < job->width; ++c) y[c] = u0[c] + u1[c];
            else for (c = 0; c < job->width; ++c) y[c] = u0[c] - u1[c];
            if (job->signs[0] > 0) continue;
        }
        for (c = 0; c < job->width; ++c) y[c] = job->signs[0] > 0 ? u0[c] : -u0[c];
        for (i = 1; i < job->n; ++i) {
            const double *u = job->u[i].p + r * job->u[i].step;
            if (job->signs[i] > 0) for (c = 0; c < job->width; ++c) y[c] = y[c] + u[c];
            else for (c = 0; c < job->width; ++c) y[c] = y[c] - u[c];
        }
    }
}

/* dst = src */
typedef struct { long rows, width; View dst, src; } CopyJob;

void native_copy(const CopyJob *job)
{
    long r;
    for (r = 0; r < job->rows; ++r)
        memcpy((double *)job->dst.p + r * job->dst.step, job->src.p + r * job->src.step,
               (size_t)job->width * sizeof(double));
}

/* row (tick / every) % cycle of a (cycle, sum of widths) table, split into the outputs, for
   the listed rows (NULL: rows 0 ... rows - 1) */
typedef struct {
    const double *table; long cycle, columns, every;
    long rows; const long *row_index;
    long n_out; const View *out; const long *widths;
} TableJob;

/* one row of the table into the outputs, for the job's rows */
static void copy_table_row(const TableJob *job, const double *row)
{
    long i, j, o;
    for (i = 0; i < job->rows; ++i) {
        const long r = job->row_index ? job->row_index[i] : i;
        const double *src = row;
        for (o = 0; o < job->n_out; ++o) {
            double *dst = (double *)job->out[o].p + r * job->out[o].step;
            for (j = 0; j < job->widths[o]; ++j) dst[j] = src[j];
            src += job->widths[o];
        }
    }
}

void native_table(const TableJob *job, long tick)
{
    copy_table_row(job, job->table + ((tick / job->every) % job->cycle) * job->columns);
}

/* y = ((u - previous) * inv_dt) * primed, as blocks.library.Differencer.outputs; the update
   copies u into previous and sets primed */
typedef struct { long rows, width; double inv_dt; View y, u, previous, primed; } DifferenceJob;

void native_difference(const DifferenceJob *job)
{
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const double *u = job->u.p + r * job->u.step, *p = job->previous.p + r * job->previous.step;
        const double primed = job->primed.p[r * job->primed.step];
        for (c = 0; c < job->width; ++c) y[c] = ((u[c] - p[c]) * job->inv_dt) * primed;
    }
}

/* last = sum of u_i * u_i, left to right; total += last for ticks k with t = k T in the
   window [start, stop) (less half a sample: a tick belongs to it by its index), as
   blocks.sweep.metrics.WindowedSquareSum.update */
typedef struct {
    long rows, width; double T, half, start, stop; long has_stop; View u, total, last;
} SquareSumJob;

void native_square_sum(const SquareSumJob *job, long tick)
{
    const double t = (double)tick * job->T;
    const int inside = t >= job->start - job->half && (!job->has_stop || t < job->stop - job->half);
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        const double *u = job->u.p + r * job->u.step;
        double s = job->width ? u[0] * u[0] : 0.0;
        for (c = 1; c < job->width; ++c) s = s + u[c] * u[c];
        ((double *)job->last.p)[r * job->last.step] = s;
        if (inside) ((double *)job->total.p)[r * job->total.step] += s;
    }
}

/* y = u clipped to [lower, upper] as blocks.library.Saturation: lower if u < lower, upper if
   u > upper, else u (NaN stays). numpy's clip gives a zero of either sign where u and a
   bound are zeros of opposite signs, by memory layout, so saturation_kernel takes no zero
   bound; for any other bounds every clip gives these bits. Bounds are (rows, width). */
typedef struct { long rows, width; View y, u; const double *lower, *upper; } ClipJob;

void native_clip(const ClipJob *job)
{
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const double *u = job->u.p + r * job->u.step;
        const double *lo = job->lower + r * job->width, *hi = job->upper + r * job->width;
        for (c = 0; c < job->width; ++c)
            y[c] = u[c] < lo[c] ? lo[c] : (u[c] > hi[c] ? hi[c] : u[c]);
    }
}

/* y = u * k element by element, as np.multiply: k[r * k_step + c * k_col_step], so one
   number (steps 0, 0), one per row (k_step 1), one per element (k_col_step 1) or both */
typedef struct { long rows, width; View y, u; const double *k; long k_step, k_col_step; } ScaleJob;

void native_scale(const ScaleJob *job)
{
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const double *u = job->u.p + r * job->u.step;
        const double *k = job->k + r * job->k_step;
        for (c = 0; c < job->width; ++c) y[c] = u[c] * k[c * job->k_col_step];
    }
}

/* blocks.library.Integrator, numpy's operations one by one (no fused multiply-add: built
   with -ffp-contract=off): gain = dt/2 (trapezoidal) or dt (backward); primed is (rows, 1) */
typedef struct { long rows, width; double dt, gain; View y, u, x, primed; } IntegratorJob;

/* forward update: x += dt * u */
void native_integrate_forward(const IntegratorJob *job)
{
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *x = (double *)job->x.p + r * job->x.step;
        const double *u = job->u.p + r * job->u.step;
        for (c = 0; c < job->width; ++c) x[c] = x[c] + job->dt * u[c];
    }
}

/* backward and trapezoidal outputs: y = u * (gain * primed); y += x */
void native_integrate_outputs(const IntegratorJob *job)
{
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const double *u = job->u.p + r * job->u.step, *x = job->x.p + r * job->x.step;
        const double g = job->gain * job->primed.p[r * job->primed.step];
        for (c = 0; c < job->width; ++c) y[c] = u[c] * g;
        for (c = 0; c < job->width; ++c) y[c] = y[c] + x[c];
    }
}

/* backward update: x = y; trapezoidal: x = y, x += gain * u; then primed = 1 */
void native_integrate_update(const IntegratorJob *job, long trapezoidal)
{
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *x = (double *)job->x.p + r * job->x.step;
        const double *y = job->y.p + r * job->y.step, *u = job->u.p + r * job->u.step;
        memcpy(x, y, (size_t)job->width * sizeof(double));
        if (trapezoidal)
            for (c = 0; c < job->width; ++c) x[c] = x[c] + job->gain * u[c];
        ((double *)job->primed.p)[r * job->primed.step] = 1.0;
    }
}

void native_difference_update(const DifferenceJob *job)
{
    long r;
    for (r = 0; r < job->rows; ++r) {
        memcpy((double *)job->previous.p + r * job->previous.step, job->u.p + r * job->u.step,
               (size_t)job->width * sizeof(double));
        ((double *)job->primed.p)[r * job->primed.step] = 1.0;
    }
}

/* y = u1 o u2 o ..., left to right, each o a product (op +1) or a quotient (op -1); a leading
   quotient starts from 1 / u1, as blocks.library.Product */
void native_product(const SumJob *job)
{
    long r, c, i;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const double *u0 = job->u[0].p + r * job->u[0].step;
        if (job->signs[0] > 0) for (c = 0; c < job->width; ++c) y[c] = u0[c];
        else for (c = 0; c < job->width; ++c) y[c] = 1.0 / u0[c];
        for (i = 1; i < job->n; ++i) {
            const double *u = job->u[i].p + r * job->u[i].step;
            if (job->signs[i] > 0) for (c = 0; c < job->width; ++c) y[c] = y[c] * u[c];
            else for (c = 0; c < job->width; ++c) y[c] = y[c] / u[c];
        }
    }
}

/* y = |u|: the sign bit cleared, as np.absolute */
void native_abs(const CopyJob *job)
{
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->dst.p + r * job->dst.step;
        const double *u = job->src.p + r * job->src.step;
        for (c = 0; c < job->width; ++c) y[c] = fabs(u[c]);
    }
}

/* y = on where the control passes (criterion 0: control >= threshold, 1: control > threshold,
   2: control != 0), else off; the control is one column (control_width 1) or one per element,
   the threshold one number or one per row (threshold_step 1) */
typedef struct {
    long rows, width, control_width, criterion; View y, on, control, off;
    const double *threshold; long threshold_step;
} SelectJob;

void native_select(const SelectJob *job)
{
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const double *on = job->on.p + r * job->on.step, *off = job->off.p + r * job->off.step;
        const double *s = job->control.p + r * job->control.step;
        const double th = job->threshold[r * job->threshold_step];
        for (c = 0; c < job->width; ++c) {
            const double v = s[job->control_width == 1 ? 0 : c];
            const int pass = job->criterion == 0 ? v >= th : (job->criterion == 1 ? v > th : v != 0.0);
            y[c] = pass ? on[c] : off[c];
        }
    }
}

/* blocks.library.RateLimiter: outputs y = clip(u - previous, lower, upper) + previous where
   primed, else u; the update copies y into previous and sets primed. The bounds are (rows,
   width), nonzero (so the clip's bits are fixed, as native_clip's) */
typedef struct {
    long rows, width; View y, u, previous, primed; const double *lower, *upper;
} RateLimitJob;

void native_rate_limit(const RateLimitJob *job)
{
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const double *u = job->u.p + r * job->u.step, *p = job->previous.p + r * job->previous.step;
        const double *lo = job->lower + r * job->width, *hi = job->upper + r * job->width;
        if (job->primed.p[r * job->primed.step] == 0.0) {
            for (c = 0; c < job->width; ++c) y[c] = u[c];
            continue;
        }
        for (c = 0; c < job->width; ++c) {
            const double d = u[c] - p[c];
            y[c] = (d < lo[c] ? lo[c] : (d > hi[c] ? hi[c] : d)) + p[c];
        }
    }
}

void native_rate_limit_update(const RateLimitJob *job)
{
    long r;
    for (r = 0; r < job->rows; ++r) {
        memcpy((double *)job->previous.p + r * job->previous.step, job->y.p + r * job->y.step,
               (size_t)job->width * sizeof(double));
        ((double *)job->primed.p)[r * job->primed.step] = 1.0;
    }
}

/* y = interval * rint(u / interval), rint in the default rounding mode (half to even, as
   np.rint); the interval is (rows, width) */
typedef struct { long rows, width; View y, u; const double *interval; } QuantizeJob;

void native_quantize(const QuantizeJob *job)
{
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const double *u = job->u.p + r * job->u.step, *q = job->interval + r * job->width;
        for (c = 0; c < job->width; ++c) y[c] = q[c] * rint(u[c] / q[c]);
    }
}

/* row min(tick / every, cycle - 1) of the table: a table holding its last row for ever */
void native_held_table(const TableJob *job, long tick)
{
    const long j = tick / job->every;
    copy_table_row(job, job->table + (j < job->cycle ? j : job->cycle - 1) * job->columns);
}

/* y = offset + slope * max(t - start, 0) at t = tick T; start, slope, offset (rows, width) */
typedef struct { long rows, width; double T; View y; const double *start, *slope, *offset; } RampJob;

void native_ramp(const RampJob *job, long tick)
{
    const double t = (double)tick * job->T;
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const long at = r * job->width;
        for (c = 0; c < job->width; ++c) {
            double d = t - job->start[at + c];
            d = d > 0.0 ? d : 0.0;
            y[c] = job->offset[at + c] + job->slope[at + c] * d;
        }
    }
}

/* blocks.library.Lookup1D: y = values[i] + slopes[i] * (u - x[i]), i the segment of u (the
   count of breakpoints <= u less one, NaN above all, as np.searchsorted side "right"), clipped
   to 0 ... n - 2; with clip, u <= x[0] gives values[0] and u >= x[n - 1] values[n - 1]. values
   and slopes have one row, or one per batch row (table_step n, n - 1 per row) */
typedef struct {
    long rows, width, n, clip; View y, u; const double *x, *values, *slopes; long per_row;
} InterpolateJob;

void native_interpolate(const InterpolateJob *job)
{
    const long n = job->n;
    const double *x = job->x;
    long r, c;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const double *u = job->u.p + r * job->u.step;
        const double *f = job->values + (job->per_row ? r * n : 0);
        const double *s = job->slopes + (job->per_row ? r * (n - 1) : 0);
        for (c = 0; c < job->width; ++c) {
            const double v = u[c];
            long lo = 0, hi = n, i;
            while (lo < hi) {  /* the first breakpoint above v (none is above NaN) */
                const long mid = lo + (hi - lo) / 2;
                if (x[mid] > v) hi = mid; else lo = mid + 1;
            }
            i = lo - 1;
            i = i < 0 ? 0 : (i > n - 2 ? n - 2 : i);
            if (job->clip && v <= x[0]) y[c] = f[0];
            else if (job->clip && v >= x[n - 1]) y[c] = f[n - 1];
            else y[c] = f[i] + s[i] * (v - x[i]);
        }
    }
}

/* blocks.library.Pulse at the block's sample j = tick / every: high if j >= delay and
   (j - delay) % period < high_ticks, else low; the levels (rows, width) */
typedef struct {
    long rows, width, every, period, delay, high_ticks; View y; const double *high, *low;
} PulseJob;

void native_pulse(const PulseJob *job, long tick)
{
    const long j = tick / job->every;
    const int on = j >= job->delay && (j - job->delay) % job->period < job->high_ticks;
    const double *level = on ? job->high : job->low;
    long r;
    for (r = 0; r < job->rows; ++r)
        memcpy((double *)job->y.p + r * job->y.step, level + r * job->width,
               (size_t)job->width * sizeof(double));
}

/* y = min (or max, signs[0] > 0) of u0, u1, ..., pairwise left to right, as np.minimum and
   np.maximum: a NaN operand gives NaN, and of two equal operands (+0.0 and -0.0) the second */
void native_extremum(const SumJob *job)
{
    const int largest = job->signs[0] > 0;
    long r, c, i;
    for (r = 0; r < job->rows; ++r) {
        double *y = (double *)job->y.p + r * job->y.step;
        const double *u0 = job->u[0].p + r * job->u[0].step;
        for (c = 0; c < job->width; ++c) y[c] = u0[c];
        for (i = 1; i < job->n; ++i) {
            const double *u = job->u[i].p + r * job->u[i].step;
            for (c = 0; c < job->width; ++c) {
                const double a = y[c], b = u[c];
                y[c] = ((largest ? a > b : a < b) || a != a) ? a : b;
            }
        }
    }
}
