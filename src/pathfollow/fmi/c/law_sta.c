/* Super-twisting sliding-mode path-following controller (the paper's eq. 27), a 1:1 port of
   pathfollow/controllers/sta.py sta_step:

       s = e_dot + lambda*e                                                   (eq. 16)
       delta = delta_EQ - g*k1*|s|^(1/2)*sign(s) - g*k2*w,  w = int sign(s) dt  (eq. 27)

   g = PF_TWIST_SCALE (m/(mu*Cf) for "sta", m/Cf for "sta-literal", baked at export);
   delta_EQ from law_common.h (eq. 19). Zero-order hold at the control period T
   (PF_CONTROL_DT): w_{k+1} = w_k + T*sign(s_k) by forward Euler, skipped when the unclipped
   command exceeds +-max_steer_angle (eq. 14) and the increment would deepen the saturation
   (conditional integration). Gains (tunable): lam, min_speed, k1, k2, and lambda1, lambda2,
   xi_plus (gain conditions only: no effect on the law). State: w. Diagnostics:
   sliding_variable, equivalent_term, switching_term, integral_term, saturated. */

#include "law_common.h"

static void pf_law_reset(double *state) { state[0] = 0.0; }

static double pf_law_step(const double *r, const int *ints, const int *bools, double t, double beta, double *state, double *diag) {
    double s, eq, sgn, sw, integral, raw, delta, side;
    const double g = PF_TWIST_SCALE, w = state[0];
    (void)ints; (void)bools; (void)t;
    pf_sliding_and_equivalent(r[VR_vx], r[VR_lateral_error_rate], r[VR_lateral_error], beta, r[VR_yaw_rate], r[VR_curvature], r[VR_lam],
                              r[VR_min_speed], PF_G_BETA, PF_G_YAW_RATE, PF_M_OVER_MU_CF, &s, &eq);
    sgn = pf_sign(s);
    sw = s == s ? -g * r[VR_k1] * sqrt(fabs(s)) * sgn : 0.0;
    integral = -g * r[VR_k2] * w;
    raw = eq + sw + integral;
    delta = pf_clip_steer(raw, PF_MAX_STEER_ANGLE, &side);
    if (raw == raw && (side == 0.0 || side * sgn > 0.0)) state[0] = w + PF_CONTROL_DT * sgn;
    diag[0] = s;
    diag[1] = eq;
    diag[2] = sw;
    diag[3] = integral;
    diag[4] = fabs(side);
    return delta;
}
