/* Speed-scheduled discrete LQR on the path-error model with curvature feed-forward (Rajamani,
   "Vehicle Dynamics and Control", 2nd ed., sec. 3.2-3.3), a 1:1 port of
   pathfollow/controllers/lqr.py lqr_step:

       x = (e, e_dot, e_psi, r - vx*kappa),  delta = clip(-K(|vx|) x + delta_ff, +-max_steer_angle)  (eq. 14)
       delta_ff = delta_ref - k3*beta_ref  (eqs. 7, 8: steady state on a circle of curvature kappa)
       beta_ref = (lr - lf*m*vx^2/(mu*Cr*L))*kappa,  delta_ref = L*kappa + K_us*vx^2*kappa

   K(|vx|) interpolated linearly in the gain table PF_LQR_TABLE (4 gains per grid speed,
   solved at export by pathfollow's discrete Riccati solve for the FMU's weights, nominal car
   and control period; clamped to the grid). The weights and the grid are constants of the
   FMU; the feed-forward switch is tunable. Diagnostics: feedback_term, feedforward_term,
   saturated. No state. */

#include "law_common.h"

static void pf_law_reset(double *state) { (void)state; }

static double pf_law_step(const double *r, const int *ints, const int *bools, double t, double beta, double *state, double *diag) {
    const double *table = PF_LQR_TABLE;
    const int n = PF_LQR_N;
    const double vx = r[VR_vx], curvature = r[VR_curvature];
    double f = (fabs(vx) - PF_LQR_V0) / PF_LQR_DV, w, u, k1, k2, k3, k4, fb, ff, delta, side;
    int i, lo, hi;
    (void)ints; (void)t; (void)beta; (void)state;
    if (!(f > 0.0)) {
        i = 0;
        w = 0.0;
    } else if (f >= (double)(n - 1)) {
        i = n - 2;
        w = 1.0;
    } else {
        i = (int)f;
        w = f - (double)i;
    }
    lo = 4 * i;
    hi = lo + 4;
    u = 1.0 - w;
    k1 = u * table[lo] + w * table[hi];
    k2 = u * table[lo + 1] + w * table[hi + 1];
    k3 = u * table[lo + 2] + w * table[hi + 2];
    k4 = u * table[lo + 3] + w * table[hi + 3];
    fb = -(k1 * r[VR_lateral_error] + k2 * r[VR_lateral_error_rate] + k3 * r[VR_heading_error] + k4 * (r[VR_yaw_rate] - vx * curvature));
    if (bools[VB_feedforward]) {
        double beta_ref = (PF_LR - PF_LF * PF_MASS * vx * vx / (PF_CR * (PF_LF + PF_LR))) * curvature;
        double steer_ref = (PF_LF + PF_LR) * curvature + PF_UNDERSTEER_GRADIENT * vx * vx * curvature;
        ff = steer_ref - k3 * beta_ref;
    } else {
        ff = 0.0;
    }
    delta = pf_clip_steer(fb + ff, PF_MAX_STEER_ANGLE, &side);
    diag[0] = fb;
    diag[1] = ff;
    diag[2] = fabs(side);
    return delta;
}
