/* Super-twisting sliding-mode sideslip observer on the linear single-track model (eq. 1), a 1:1
   port of pathfollow/observers/sideslip.py sto_step (Davila, Fridman, Levant, IEEE TAC 2005 style;
   the equations are in that module's docstring):

       r_hat_dot  = a21 vy_hat + a22 r + b2 delta + k1 |e_r|^(1/2) sign(e_r),    e_r = r - r_hat
       vy_hat_dot = a11 vy_hat + a12 r + b1 delta + (k2/a21) sign(e_r) + gamma (vy_pm - vy_hat)
       vy_pm = vy_hat + (ay - ay_hat)/a11,  ay_hat = a11 vy_hat + (a12 + v) r + b1 delta
       beta_hat = atan(vy_hat / v),  v = max(|vx|, min_speed)

   one semi-implicit Euler update per control sample (period PF_CONTROL_DT), the stiff
   (a11 - gamma) terms implicit; a sample whose time does not advance is held. The model's
   speed-free factors PF_STO_N11..PF_STO_B2 are the nominal car's (baked at export). Gains
   (tunable): sto_k1, sto_k2, sto_ay_gain, sto_min_speed. State: vy_hat, r_hat, beta_hat,
   started, t_last. Inputs used: t (the communication point), vx, yaw_rate, steer, ay. */

#include <math.h>

static void pf_observer_reset(double *o) {
    o[0] = 0.0;
    o[1] = 0.0;
    o[2] = 0.0;
    o[3] = 0.0;
    o[4] = -INFINITY;
}

static double pf_observer_update(const double *r_in, double t, double *o) {
    const double k1 = r_in[VR_sto_k1], k2 = r_in[VR_sto_k2], gamma = r_in[VR_sto_ay_gain], min_speed = r_in[VR_sto_min_speed];
    const double dt = PF_CONTROL_DT, r = r_in[VR_yaw_rate], delta = r_in[VR_steer], ay = r_in[VR_ay];
    double vy = o[0], r_hat = o[1];
    double v = fabs(r_in[VR_vx]), inv_v, a11, a12, a21, a22, e_r, sgn, r_new, inj, ay_hat, vy_pm, vy_new;
    if (v < min_speed) v = min_speed;
    if (!(v < 1e9)) return o[2];   /* non-finite or absurd speed: hold the estimate */
    if (!(t > o[4])) return o[2];  /* a held sample carries no new information */
    if (!(o[3] > 0.5)) {
        r_hat = r;
        o[3] = 1.0;
    }
    inv_v = 1.0 / v;
    a11 = PF_STO_N11 * inv_v;
    a12 = PF_STO_N12 * inv_v - v;
    a21 = PF_STO_N21 * inv_v;
    a22 = PF_STO_N22 * inv_v;
    e_r = r - r_hat;
    sgn = e_r > 0.0 ? 1.0 : (e_r < 0.0 ? -1.0 : 0.0);
    r_new = r_hat + dt * (a21 * vy + a22 * r + PF_STO_B2 * delta + k1 * sqrt(fabs(e_r)) * sgn);
    inj = a21 != 0.0 ? k2 / a21 * sgn : 0.0;
    ay_hat = a11 * vy + (a12 + v) * r + PF_STO_B1 * delta;
    vy_pm = vy + (ay - ay_hat) / a11;
    vy_new = (vy + dt * (a12 * r + PF_STO_B1 * delta + inj + gamma * vy_pm)) / (1.0 - dt * a11 + dt * gamma);
    if (vy_new == vy_new && r_new == r_new && fabs(vy_new) < 1e6 && fabs(r_new) < 1e6) {
        vy = vy_new;
        r_hat = r_new;
    }
    o[0] = vy;
    o[1] = r_hat;
    o[2] = atan(vy / v);
    o[4] = t;
    return o[2];
}
