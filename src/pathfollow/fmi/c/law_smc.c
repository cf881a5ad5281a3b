/* Conventional first-order sliding-mode controller, the paper's benchmark II (eqs. 16, 19, 20),
   a 1:1 port of pathfollow/controllers/smc.py smc_step:

       s = e_dot + lambda*e                                    (eq. 16)
       delta_SW = -m/(mu*Cf)*alpha1*sign(s)                    (eq. 19; sat(s/phi) when phi > 0)
       delta = clip(delta_EQ + delta_SW, +-max_steer_angle)    (eqs. 20, 14)

   delta_EQ from law_common.h (eq. 19, nominal car's constants PF_G_BETA, PF_G_YAW_RATE,
   PF_M_OVER_MU_CF baked at export). beta: the input (or the built-in observer's estimate).
   Gains (tunable): lam, min_speed, alpha1, boundary_layer. Diagnostics: sliding_variable,
   equivalent_term, switching_term, saturated. No state. */

#include "law_common.h"

static void pf_law_reset(double *state) { (void)state; }

static double pf_law_step(const double *r, const int *ints, const int *bools, double t, double beta, double *state, double *diag) {
    double s, eq, sw, q, sw_unit, delta, side;
    const double k = PF_M_OVER_MU_CF, alpha1 = r[VR_alpha1], boundary_layer = r[VR_boundary_layer];
    (void)ints; (void)bools; (void)t; (void)state;
    pf_sliding_and_equivalent(r[VR_vx], r[VR_lateral_error_rate], r[VR_lateral_error], beta, r[VR_yaw_rate], r[VR_curvature], r[VR_lam],
                              r[VR_min_speed], PF_G_BETA, PF_G_YAW_RATE, k, &s, &eq);
    if (boundary_layer > 0.0) {
        q = s / boundary_layer;
        sw_unit = q > 1.0 ? 1.0 : (q < -1.0 ? -1.0 : q);
    } else {
        sw_unit = pf_sign(s);
    }
    sw = -k * alpha1 * sw_unit;
    delta = pf_clip_steer(eq + sw, PF_MAX_STEER_ANGLE, &side);
    diag[0] = s;
    diag[1] = eq;
    diag[2] = sw;
    diag[3] = fabs(side);
    return delta;
}
