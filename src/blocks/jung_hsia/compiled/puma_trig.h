/* puma_trig.h: cos and sin of x for |x| <= PUMA_TRIG_MAX (rad), within 2.1 ulp of the exact
   values (1.6 ulp for |x| < 1000; measured against mpmath, tests/codegen/test_trig_c.py, which
   holds the C to the bounds blocks.codegen.puma.TRIG_ULP): x is reduced by n pi/2
   (Cody-Waite: pi/2 split into 33 + 33 + 53 bits, so n times the first two parts is exact for
   |n| < 2^20), then polynomials of degrees 13 and 14 on [-pi/4, pi/4] whose coefficients
   minimise the relative error (blocks.codegen.minimax; below 4e-18 before rounding, against
   1e-19 for Taylor polynomials of degrees 17 and 18, which take four operations more each);
   the quadrant, bits 0 and 1 of n, is applied by selecting and flipping sign bits with
   integer masks (exact, and vectorized, where branches are not).  Beyond PUMA_TRIG_MAX (and
   for inf and NaN) the callers take libm's cos and sin.  Own code rather than libm's sincos,
   because that call was 40 % of the plant's time and a loop over rows calling it cannot be
   vectorized; this one can.

   Included by every C file of the engine that needs a sine (static: one copy per file, which
   gcc inlines and vectorizes at a lone call site). */
#ifndef PUMA_TRIG_H
#define PUMA_TRIG_H

#include <stdint.h>
#include <string.h>

#define PUMA_TRIG_MAX 1e5

/* S and C of blocks.codegen.minimax (lowest first): sin r = r + r z S(z), cos r = 1 - z/2 +
   z^2 C(z), z = r^2, |r| <= pi/4; tests/codegen/test_trig_c.py derives them again (Python
   reads them from here: blocks.codegen.puma.SIN_COEFFICIENTS, COS_COEFFICIENTS) */
static const double puma_sin_coefficients[6] = {
    -0.1666666666666663, 0.008333333333322118, -0.0001984126982958931,
    2.7557313621304234e-06, -2.5050747749746312e-08, 1.5896229377611197e-10};
static const double puma_cos_coefficients[6] = {
    0.041666666666666595, -0.0013888888888873056, 2.480158728885146e-05,
    -2.755731417922446e-07, 2.0875700831913972e-09, -1.1358535988490383e-11};

static void puma_sincos_reduced(double x, double *c, double *s)
{
    const double *S = puma_sin_coefficients, *C = puma_cos_coefficients;
    const double shift = 6755399441055744.0; /* 1.5 * 2^52: (v + shift) - shift rounds v */
    const double rounded = x * 0.63661977236758138 + shift; /* n in its low mantissa bits */
    const double n = rounded - shift;
    const double r = ((x - n * 1.5707963267341256) - n * 6.077100506303966e-11)
                     - n * 2.0222662487959506e-21;
    const double z = r * r;
    /* Horner's way, in this order (the tables are constants the compiler folds in) */
    const double sr = r + r * z * (S[0] + z * (S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * S[5])))));
    const double cr = 1.0 - 0.5 * z + z * z * (C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5])))));
    uint64_t quadrant, sin_bits, cos_bits, odd, sin_out, cos_out;
    memcpy(&quadrant, &rounded, 8); /* bits 0 and 1 of n (two's complement for n < 0) */
    memcpy(&sin_bits, &sr, 8);
    memcpy(&cos_bits, &cr, 8);
    odd = 0 - (quadrant & 1); /* all ones in quadrants 1 and 3, where sin and cos swap */
    sin_out = ((cos_bits & odd) | (sin_bits & ~odd)) ^ ((quadrant & 2) << 62); /* - in 2, 3 */
    cos_out = ((sin_bits & odd) | (cos_bits & ~odd)) ^ (((quadrant + 1) & 2) << 62); /* 1, 2 */
    memcpy(s, &sin_out, 8);
    memcpy(c, &cos_out, 8);
}

#endif /* PUMA_TRIG_H */
