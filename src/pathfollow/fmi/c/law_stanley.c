/* Stanley steering law (Hoffmann, Tomlin, Montemerlo, Thrun, ACC 2007; the paper's benchmark I, eq. 15)
   in ISO 8855 signs, a 1:1 port of pathfollow/controllers/stanley.py stanley_step:

       delta = -heading_error_front - atan(k*e_front/(v_soft + |vx|)) - k_r*(yaw_rate - vx*kappa)   (k_r > 0 only)

   clipped to +-max_steer_angle of the nominal car (eq. 14's limit, pf_clip_steer).
   Gains (tunable): k, softening_speed, yaw_rate_gain. Diagnostics: heading_term,
   crosstrack_term, saturated. No state. */

#include "law_common.h"

static void pf_law_reset(double *state) { (void)state; }

static double pf_law_step(const double *r, const int *ints, const int *bools, double t, double beta, double *state, double *diag) {
    double heading_term = -r[VR_heading_error_front];
    double crosstrack_term = -atan(r[VR_k] * r[VR_lateral_error_front] / (r[VR_softening_speed] + fabs(r[VR_vx])));
    double delta = heading_term + crosstrack_term, side;
    (void)ints; (void)bools; (void)t; (void)beta; (void)state;
    if (r[VR_yaw_rate_gain] > 0.0) delta -= r[VR_yaw_rate_gain] * (r[VR_yaw_rate] - r[VR_vx] * r[VR_curvature]);
    delta = pf_clip_steer(delta, PF_MAX_STEER_ANGLE, &side);
    diag[0] = heading_term;
    diag[1] = crosstrack_term;
    diag[2] = fabs(side);
    return delta;
}
