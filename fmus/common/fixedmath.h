/* sin and cos with the same bits on every machine.

   libm picks its kernels by CPU (glibc on x86-64 has FMA variants of sin, cos and exp whose last
   bits differ from the plain ones), so a plant that calls it integrates differently from one
   machine to the next. These use one fixed sequence of IEEE-754 operations: a two-part
   Cody-Waite reduction by pi/2 and the classic minimax kernels on [-pi/4, pi/4] (within 1 ulp
   there). They stay exact to the bit only when the compiler neither contracts a*b+c into an FMA
   nor reorders: the build passes -ffp-contract=off and no fast-math flag.
   The reduction is accurate for |x| < 2^19 pi/2; beyond that the plant has long diverged and
   only determinism matters, which still holds. */

#ifndef NCS_FIXEDMATH_H
#define NCS_FIXEDMATH_H

static double fixed_kernel_sin(double x) {
    const double z = x * x;
    const double r = 8.33333333332248946124e-03 + z * (-1.98412698298579493134e-04 +
        z * (2.75573137070700676789e-06 + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)));
    return x + x * z * (-1.66666666666666324348e-01 + z * r);
}

static double fixed_kernel_cos(double x) {
    const double z = x * x;
    const double r = z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03 +
        z * (2.48015872894767294178e-05 + z * (-2.75573143513906633035e-07 +
        z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
    const double hz = 0.5 * z, w = 1.0 - hz;
    return w + (((1.0 - w) - hz) + z * r);
}

/* x = n pi/2 + r, |r| <= pi/4; returns n mod 4 */
static int fixed_reduce(double x, double *r) {
    const double two_over_pi = 6.36619772367581382433e-01;
    const double pio2_hi = 1.57079632673412561417e+00; /* first 33 bits of pi/2: n * pio2_hi is exact */
    const double pio2_lo = 6.07710050650619224932e-11; /* pi/2 - pio2_hi */
    double n = x * two_over_pi;
    n = (n >= 0) ? (double)(long long)(n + 0.5) : -(double)(long long)(0.5 - n);
    *r = (x - n * pio2_hi) - n * pio2_lo;
    return (int)((long long)n & 3);
}

static double fixed_sin(double x) {
    double r;
    if (!(x == x) || x - x != 0) return x - x; /* nan for nan and +-inf */
    switch (fixed_reduce(x, &r)) {
    case 0: return fixed_kernel_sin(r);
    case 1: return fixed_kernel_cos(r);
    case 2: return -fixed_kernel_sin(r);
    default: return -fixed_kernel_cos(r);
    }
}

static double fixed_cos(double x) {
    double r;
    if (!(x == x) || x - x != 0) return x - x;
    switch (fixed_reduce(x, &r)) {
    case 0: return fixed_kernel_cos(r);
    case 1: return -fixed_kernel_sin(r);
    case 2: return -fixed_kernel_cos(r);
    default: return fixed_kernel_sin(r);
    }
}

#endif
