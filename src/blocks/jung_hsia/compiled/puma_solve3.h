/* puma_solve3.h: the 3x3 solve of the PUMA forward dynamics (puma_lanes.h) */
#ifndef PUMA_SOLVE3_H
#define PUMA_SOLVE3_H

/* x = A^-1 b for a symmetric positive definite 3x3 row-major A (the inertia matrix, whose
   diagonal holds the motor inertias), as the adjugate over the determinant: one division,
   where an L D L^T factorisation takes three in a chain, each waiting on the last.  Its
   error grows with A's condition number like the factorisation's, a few times faster at the
   extremes (measured against mpmath, relative to |x|: 4e-16 and 4e-16 with no payload, cond
   6.7; 3e-15 and 5e-15 at 100 kg, cond 84; 3e-12 and 6e-13 at 1e4 kg, cond 7.9e3), so at
   the payloads an arm carries it is as accurate; tests/codegen/test_puma_c.py checks the
   forward dynamics against numpy up to 100 kg */
static void puma_solve3(const double A[9], const double b[3], double x[3])
{
    const double c00 = A[4] * A[8] - A[5] * A[5], c01 = A[2] * A[5] - A[1] * A[8];
    const double c02 = A[1] * A[5] - A[2] * A[4], c11 = A[0] * A[8] - A[2] * A[2];
    const double c12 = A[1] * A[2] - A[0] * A[5], c22 = A[0] * A[4] - A[1] * A[1];
    const double r = 1.0 / (A[0] * c00 + A[1] * c01 + A[2] * c02);
    x[0] = (c00 * b[0] + c01 * b[1] + c02 * b[2]) * r;
    x[1] = (c01 * b[0] + c11 * b[1] + c12 * b[2]) * r;
    x[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) * r;
}

#endif /* PUMA_SOLVE3_H */
