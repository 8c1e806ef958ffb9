/* The nonlinear cart-pendulum of the paper's Appendix A (sec:sim), as printed there:

     (m1 + m2) y'' + nu y' + m1 l theta'' cos(theta) - m1 l theta'^2 sin(theta) = F
     (I + m1 l^2) theta'' + m1 g0 l sin(theta) = -m1 l y'' cos(theta)

   Conventions, chosen so that the linearization at the upright equilibrium is the paper's
   printed A and B (sysconpendulum) with no change of sign:
   - theta is measured from the downward vertical, so upright is theta = pi, and the state
     angle is phi = theta - pi (positive in the same sense as theta);
   - F is the force on the cart in the +y direction, and u = F.
   With them, at phi = 0: y'' = ((I + m1 l^2)(F - nu y') + m1^2 g0 l^2 phi) / p and
   phi'' = (m1 l (F - nu y') + m1 g0 l (m1 + m2) phi) / p, p = I (m1 + m2) + m1 m2 l^2: the
   paper's -0.1818, 2.6730, -0.4545, 31.18 and 1.818, 4.545.

   State x = [y, y', phi, phi']; x' = f(x, F) + w, w being the four disturbance inputs, each
   added to one state's derivative as in the linear model x' = A x + B u + w. */

#include "fixedmath.h"
#include "vars.h"

#define NSTATES 4

static void model_start(const double *r, double *x) {
    x[0] = r[VR_y_start];
    x[1] = r[VR_ydot_start];
    x[2] = r[VR_phi_start];
    x[3] = r[VR_phidot_start];
}

static const char *model_derivatives(const double *r, const double *x, double *dx) {
    const double m1 = r[VR_m1], m2 = r[VR_m2], nu = r[VR_nu], l = r[VR_l], I = r[VR_I], g0 = r[VR_g0];
    const double ydot = x[1], phi = x[2], phidot = x[3];
    /* theta = pi + phi: cos(theta) = -cos(phi), sin(theta) = -sin(phi), exactly and without
       the rounding of pi; fixed_cos/fixed_sin give the same bits on every machine */
    const double c = -fixed_cos(phi), s = -fixed_sin(phi);
    /* the two equations as a 2x2 linear system in (y'', theta'') */
    const double a11 = m1 + m2, a12 = m1 * l * c, a22 = I + m1 * l * l;
    const double b1 = r[VR_F] - nu * ydot + m1 * l * phidot * phidot * s;
    const double b2 = -m1 * g0 * l * s;
    const double det = a11 * a22 - a12 * a12; /* >= m2 (I + m1 l^2) + m1 I > 0 for positive constants */
    if (!(det > 0)) return "the mass matrix is singular: m1, m2, l and I must be positive";
    dx[0] = ydot + r[VR_w_y];
    dx[1] = (a22 * b1 - a12 * b2) / det + r[VR_w_ydot];
    dx[2] = phidot + r[VR_w_phi];
    dx[3] = (a11 * b2 - a12 * b1) / det + r[VR_w_phidot];
    return NULL;
}

static void model_outputs(double *r, const double *x) {
    r[VR_y] = x[0];
    r[VR_ydot] = x[1];
    r[VR_phi] = x[2];
    r[VR_phidot] = x[3];
}

#include "cosim.c"
