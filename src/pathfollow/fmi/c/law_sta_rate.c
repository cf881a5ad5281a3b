/* sta-rate: super-twisting path following designed with the steering actuator (eq. 14 inside the
   design), a 1:1 port of pathfollow/controllers/sta_rate/law.py implicit_twist, law_step and
   sample_step (equations and sources in that module's docstring):

       s = e_dot + lambda*e,  s_dot = e_ddot + lambda*e_dot,  e_ddot = a_y - rho*V^2,  sigma = s_dot + c*s
       v = -k1*|x|^(1/2)*sign(x) - w,  w_{k+1} = w_k + T*k2*zeta_k   (implicit Euler, Brogliato et al. 2020)
       u = sat(u_ff + (-phi + v)/g_eff),  delta_cmd = steer + T*u  (inside eq. 14's angle and rate limits)

   with the estimators, filter, lag and latency compensation and preview of the sta_rate modules (ported in
   sta_rate_estimators.c, sta_rate_latency.c, sta_rate_preview.c). The packed parameter vector, the
   initial state and the feed-forward tables are the Python controller's after reset on the FMU's
   context (path, nominal car, control period), baked at export (PF_SR_PACKED, PF_SR_STATE0, PF_SR_TAB,
   PF_SR_TAY): every sta-rate parameter is a constant of the FMU. Inputs used: t, vx, steer, ay,
   yaw_rate, lateral_error_rate, lateral_error, curvature, s and beta (input or built-in observer).
   Diagnostics: sigma, sliding_variable, integral_term, feedforward, steer_rate, saturated,
   understeer_gradient, steering_lag_share, measurement_delay. */

#include "law_common.h"
#include "sta_rate_estimators.c"
#include "sta_rate_latency.c"
#include "sta_rate_preview.c"

static void sr_implicit_twist(double sigma, double w, double k1, double k2, double horizon, double dt, double *v_out, double *w_out) {
    const double a0 = sigma - horizon * w, band = horizon * dt * k2;
    double zeta, sgn, q, root, w_new;
    if (band >= fabs(a0)) {
        zeta = band > 0.0 ? a0 / band : 0.0;
        w_new = w + dt * k2 * zeta;
        *v_out = -w_new;
        *w_out = w_new;
        return;
    }
    sgn = a0 > 0.0 ? 1.0 : -1.0;
    q = horizon * k1;
    root = 0.5 * (-q + sqrt(q * q + 4.0 * (fabs(a0) - band)));
    w_new = w + dt * k2 * sgn;
    *v_out = -k1 * root * sgn - w_new;
    *w_out = w_new;
}

/* out: command, w, sigma, s, integral term, feed-forward, steer rate, saturation side */
static void sr_law_step(const double *law, const double *model, const double *limits, const double *ff, int ff_closed, const double *tab,
                        const double *tay, int n_table, double k_us, double v, double steer, double ay, double yaw_rate, double e_dot, double e,
                        double curvature, double beta, double s_path, double w_old, double u_plan, double plan_offset, double out[8]) {
    const double lam = law[0], c = law[1], k1 = law[2], k2 = law[3], horizon = law[4], drift = law[6], ff_gain = law[7], preview = law[8];
    const double mass = model[0], iz = model[1], lf = model[2], lr = model[3], cf = model[4], cr = model[5], g_nominal = model[6], g_wheelbase = model[7];
    const double amax = limits[0], rmax = limits[1], dt = limits[2];
    double s = e_dot + lam * e, v2 = v * v, e_ddot = ay - curvature * v2, s_dot = e_ddot + lam * e_dot, sigma = s_dot + c * s;
    double beta_dot, yaw_acc, beta_ddot_free, unused, fade, g, phi, s_ahead, u_ff, twist, w_new, u_raw, hi, lo, sat, u, wmax, cmd;
    pf_eq1_rates(mass, iz, lf, lr, cf, cr, v, beta, yaw_rate, steer, &beta_dot, &yaw_acc);
    pf_eq1_rates(mass, iz, lf, lr, cf, cr, v, beta_dot, yaw_acc, 0.0, &beta_ddot_free, &unused);
    fade = v2 / (v2 + g_wheelbase);
    g = g_nominal * fade;
    phi = drift * fade * v * (beta_ddot_free + yaw_acc) + lam * e_ddot + c * s_dot;
    s_ahead = s_path + v * preview;
    if (u_plan == u_plan) u_ff = ff_gain * u_plan;
    else u_ff = isfinite(s_ahead) ? ff_gain * v * sr_ff_slope_at(tab, tay, n_table, ff[0], ff[1], ff_closed, s_ahead, k_us) : 0.0;
    sigma = sigma - g * plan_offset;
    sr_implicit_twist(sigma, w_old, k1, k2, horizon, dt, &twist, &w_new);
    u_raw = u_ff + (-phi + twist) / g;
    hi = (amax - steer) / dt;
    if (hi > rmax) hi = rmax;
    lo = (-amax - steer) / dt;
    if (lo < -rmax) lo = -rmax;
    sat = 0.0;
    if (u_raw > hi) {
        u = hi;
        sat = 1.0;
    } else if (u_raw < lo) {
        u = lo;
        sat = -1.0;
    } else if (u_raw == u_raw) {
        u = u_raw;
    } else {
        u = 0.0;
        w_new = w_old;
    }
    if (sat != 0.0 && (w_new - w_old) * sat < 0.0) w_new = w_old;
    wmax = 2.0 * rmax * g;
    if (w_new > wmax) w_new = wmax;
    else if (w_new < -wmax) w_new = -wmax;
    cmd = steer + dt * u;
    cmd = cmd > amax ? amax : (cmd < -amax ? -amax : cmd);
    out[0] = cmd;
    out[1] = w_new;
    out[2] = sigma;
    out[3] = s;
    out[4] = -w_new / g;
    out[5] = u_ff;
    out[6] = u;
    out[7] = sat;
}

static void pf_law_reset(double *state) {
    int k;
    for (k = 0; k < SR_LAW_N_STATE; k++) state[k] = PF_SR_STATE0[k];
}

static double pf_law_step(const double *r, const int *ints, const int *bools, double t, double beta, double *st, double *diag) {
    const double *p = PF_SR_PACKED, *tab = PF_SR_TAB, *tay = PF_SR_TAY;
    const int n_table = PF_SR_N_TABLE;
    double vx = r[VR_vx], steer = r[VR_steer], ay = r[VR_ay], yaw_rate = r[VR_yaw_rate], e_dot = r[VR_lateral_error_rate], e = r[VR_lateral_error];
    double curvature = r[VR_curvature], s_path = r[VR_s], raw_steer = steer, k_us, v, amax, held, share = 1.0, ratio = 0.0, horizon, grow;
    double law[9], out[8], rolled[7], u_plan = NAN, plan_offset = 0.0, cmd;
    int repeated = t <= st[SR_LAW_S_HOLD], d = 0, k;
    (void)ints;
    (void)bools;
    if (repeated) steer = st[SR_LAW_S_HOLD + 1];
    else st[SR_LAW_S_HOLD] = t;
    k_us = p[SR_LAW_P_K_DESIGN];
    v = fabs(vx);
    if (v < p[SR_LAW_P_LAW + 5]) v = p[SR_LAW_P_LAW + 5];
    amax = p[SR_LAW_P_LIMITS];
    held = steer;
    if (!(-amax <= held && held <= amax)) held = held > amax ? amax : (held < -amax ? -amax : 0.0);
    if (p[SR_LAW_P_REFERENCE] > 0.5 && isfinite(s_path)) { /* reference_plan.deviation: the reading as the deviation from the feasible reference */
        int at = SR_TABLES_AT_REFERENCE * n_table, closed = p[SR_LAW_P_FF + 2] > 0.5;
        double ds = p[SR_LAW_P_FF], length = p[SR_LAW_P_FF + 1];
        curvature = curvature + sr_table_at(tay, at, tay, 0, n_table, ds, length, closed, s_path, 0.0);
        e = e - sr_table_at(tay, at + n_table, tay, 0, n_table, ds, length, closed, s_path, 0.0);
        e_dot = e_dot - v * sr_table_at(tay, at + 2 * n_table, tay, 0, n_table, ds, length, closed, s_path, 0.0);
    }
    if (p[SR_LAW_P_ESTIMATING] > 0.5) k_us = sr_estimate_step(p, SR_LAW_P_EST, st, SR_LAW_S_EST, v, held, ay, yaw_rate);
    if (p[SR_LAW_P_FILTER] < 1.0 || p[SR_LAW_P_FILTER + 1] < 1.0) {
        double gain = p[SR_LAW_P_MODEL + 6] * v * v / (v * v + p[SR_LAW_P_MODEL + 7]);
        sr_filter_step(st, SR_LAW_S_MEASUREMENT_FILTER, p[SR_LAW_P_FILTER], p[SR_LAW_P_FILTER + 1], p[SR_LAW_P_LIMITS + 2], gain, &ay, &e_dot, &e, curvature, v);
    }
    if (p[SR_LAW_P_LATENCY] > 0.5) {
        share = sr_delay_and_share(p, SR_LAW_P_LATENCY, SR_LAW_P_LAG, st, SR_LAW_S_DELAY, SR_LAW_S_LATENCY, SR_LAW_S_LAG, repeated, steer, &d);
        ratio = p[SR_LAW_P_LATENCY + 5];
        if (ratio <= 0.0)
            ratio = repeated ? st[SR_LAW_S_RATIO + SR_GAIN_RATIO_RATIO]
                             : sr_ratio_step(st, SR_LAW_S_RATIO, ay, steer, p[SR_LAW_P_MODEL + 6] * v * v / (v * v + p[SR_LAW_P_MODEL + 7]),
                                             p[SR_LAW_P_LATENCY + 2], p[SR_LAW_P_LATENCY + 9], p[SR_LAW_P_LATENCY + 6], p[SR_LAW_P_LATENCY + 7],
                                             p[SR_LAW_P_LATENCY + 8]);
    } else if (p[SR_LAW_P_LAG] > 0.5) {
        share = repeated ? st[SR_LAW_S_LAG + SR_LAG_SHARE] : sr_lag_step(p, SR_LAW_P_LAG, st, SR_LAW_S_LAG, steer);
    }
    if (d > 0) {
        int n = repeated && d < SR_LATENCY_N_DELAY_MAX ? d + 1 : d;
        double measured = -amax <= raw_steer && raw_steer <= amax ? raw_steer : held;
        double slope = isfinite(s_path) ? sr_ff_slope_at(tab, tab, n_table, p[SR_LAW_P_FF], p[SR_LAW_P_FF + 1], p[SR_LAW_P_FF + 2] > 0.5, s_path, 0.0) /
                                              p[SR_LAW_P_MODEL + 7] * p[SR_LAW_P_MODEL + 6]
                                        : 0.0;
        sr_roll_forward(p + 9, ratio, st, SR_LAW_S_LATENCY, n, share, p[SR_LAW_P_LIMITS + 2], amax, v, measured, ay, yaw_rate, e_dot, e, curvature, beta,
                        slope, rolled);
        held = rolled[0];
        ay = rolled[1];
        yaw_rate = rolled[2];
        e_dot = rolled[3];
        e = rolled[4];
        curvature = rolled[5];
        beta = rolled[6];
        s_path = s_path + v * (double)n * p[SR_LAW_P_LIMITS + 2];
    }
    grow = p[4] * p[SR_LAW_P_LATENCY + 10] * (double)d;
    horizon = p[4] + grow;
    if (p[SR_LAW_P_LOW_SPEED] > 0.5) {
        double stretch = 0.5 * (v * v + p[SR_LAW_P_MODEL + 7]) / (v * v);
        if (stretch > 1.0) horizon = horizon * stretch;
    }
    for (k = 0; k < 9; k++) law[k] = p[k];
    if (p[SR_LAW_P_DRIFT_FADE] > 0.5) /* low_speed_drift: the drift faded out of the command below V0 */
        law[6] = p[6] * (v * v * (v * v)) / (v * v * (v * v) + p[SR_LAW_P_MODEL + 7] * p[SR_LAW_P_MODEL + 7]);
    law[4] = horizon;
    law[8] = p[8] + grow;
    if (p[SR_LAW_P_PREVIEW] > 0.5 && isfinite(s_path)) {
        double s_ahead = s_path + v * law[8];
        double step = sr_plan_rate(tay, n_table, 2 * n_table, n_table, p[SR_LAW_P_FF], p[SR_LAW_P_FF + 1], p[SR_LAW_P_FF + 2] > 0.5, s_ahead,
                                   v * p[SR_LAW_P_LIMITS + 2], (int)p[SR_LAW_P_PREVIEW + 1], k_us, p[SR_LAW_P_PREVIEW + 2], p[SR_LAW_P_LIMITS], &plan_offset);
        u_plan = step / p[SR_LAW_P_LIMITS + 2];
    }
    if (p[SR_LAW_P_HORIZON_PATH] > 0.5 && isfinite(s_path)) { /* horizon_path.curvature_at_horizon: sigma's curvature at s + V*H */
        curvature = sr_table_at(tay, n_table, tay, 0, n_table, p[SR_LAW_P_FF], p[SR_LAW_P_FF + 1], p[SR_LAW_P_FF + 2] > 0.5, s_path + v * horizon, 0.0) /
                    (p[SR_LAW_P_MODEL + 7] / p[SR_LAW_P_MODEL + 6]);
    }
    sr_law_step(law, p + 9, p + 17, p + 20, p[22] > 0.5, tab, tay, n_table, k_us, v, held, ay, yaw_rate, e_dot, e, curvature, beta, s_path, st[SR_LAW_S_W],
                u_plan, plan_offset, out);
    cmd = out[0];
    st[SR_LAW_S_W] = out[1];
    st[SR_LAW_S_MEASUREMENT_FILTER + SR_FILTER_LAST_RATE] = out[6];
    st[SR_LAW_S_HOLD + 1] = cmd;
    if (p[SR_LAW_P_LAG] > 0.5) cmd = sr_lag_compensate(st, SR_LAW_S_LAG, cmd, held, repeated ? NAN : steer, share, amax);
    if (p[SR_LAW_P_LATENCY] > 0.5) sr_record(st, SR_LAW_S_LATENCY, cmd);
    diag[0] = out[2];
    diag[1] = out[3];
    diag[2] = out[4];
    diag[3] = out[5];
    diag[4] = out[6];
    diag[5] = out[7];
    diag[6] = k_us;
    diag[7] = share;
    diag[8] = (double)d * p[SR_LAW_P_LIMITS + 2];
    return cmd;
}
