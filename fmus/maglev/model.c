/* Magnetic levitation: a steel ball held below an electromagnet by the coil current.

     gap'   = speed
     speed' = g - (k_mag / mass) (current / gap)^2

   gap is the distance from the magnet face down to the ball and speed its rate (both positive
   downward); the magnet pulls up with k_mag current^2 / gap^2. The default constants put the
   equilibrium at gap = 0.05 m with current = 1 A; there the plant is unstable with eigenvalues
   +-sqrt(2 g / gap) = +-19.8 1/s. The model leaves its domain when the ball reaches the magnet
   (gap <= gap_min).

   State x = [gap, speed]; x' = f(x, current) + [d_gap, d_speed]. */

#include "vars.h"

#define NSTATES 2

static void model_start(const double *r, double *x) {
    x[0] = r[VR_gap_start];
    x[1] = r[VR_speed_start];
}

static const char *model_derivatives(const double *r, const double *x, double *dx) {
    const double gap = x[0], ratio = r[VR_current] / gap;
    if (gap <= r[VR_gap_min]) return "the ball reached the magnet (gap <= gap_min)";
    dx[0] = x[1] + r[VR_d_gap];
    dx[1] = r[VR_g] - r[VR_k_mag] / r[VR_mass] * ratio * ratio + r[VR_d_speed];
    return NULL;
}

static void model_outputs(double *r, const double *x) {
    r[VR_gap] = x[0];
    r[VR_speed] = x[1];
}

#include "cosim.c"
