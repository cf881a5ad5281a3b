/* sta-rate's latency compensation, 1:1 ports of pathfollow/controllers/sta_rate/ (equations and sources
   in those modules' docstrings):

   latency.py record, roll_forward: the commands in flight (a ring buffer, newest first) and the
     reading rolled forward over them (a Smith-predictor step, O. J. M. Smith 1957) with the design
     model's response to the steer's change since the reading (eq. 1) and e, e_dot by eq. 2;
   delay.py residual, delay_step, fit, delay_and_share: the dead time estimated by least squares over
     the candidate delays 0..N_DELAY_MAX (Ljung 1999, 11.2), and the lag's share paired with it.

   Needs law_common.h (pf_eq1_rates) and sta_rate_estimators.c (the lag estimate) before it. */

#include <math.h>

static void sr_record(double *st, int sb, double cmd) {
    int j;
    for (j = SR_LATENCY_N_DELAY_MAX; j > 0; j--) st[sb + SR_LATENCY_COMMANDS + j] = st[sb + SR_LATENCY_COMMANDS + j - 1];
    if (isfinite(cmd)) st[sb + SR_LATENCY_COMMANDS] = cmd;
    if (st[sb + SR_LATENCY_COUNT] < SR_LATENCY_N_DELAY_MAX + 1) st[sb + SR_LATENCY_COUNT] += 1.0;
}

/* out: steer, a_y, yaw rate, e_dot, e, curvature, beta at the present */
static void sr_roll_forward(const double *model, double gain_ratio, const double *st, int sb, int d, double share, double dt, double max_angle, double v,
                            double steer, double ay, double yaw_rate, double e_dot, double e, double curvature, double beta, double curvature_slope,
                            double out[7]) {
    const double mass = model[0], iz = model[1], lf = model[2], lr = model[3], cf = model[4], cr = model[5], g_wheelbase = model[7];
    const double v2 = v * v, fade = gain_ratio * v2 / (v2 + g_wheelbase);
    double delta = steer, db = 0.0, dr = 0.0, a = ay, rho = curvature, nxt, b_dot, r_dot, a_end, rho_end, j0, j1;
    int j;
    for (j = d - 1; j > -1; j--) {
        nxt = delta + share * (st[sb + SR_LATENCY_COMMANDS + j] - delta);
        nxt = nxt > max_angle ? max_angle : (nxt < -max_angle ? -max_angle : nxt);
        pf_eq1_rates(mass, iz, lf, lr, cf, cr, v, db, dr, 0.5 * (delta + nxt) - steer, &b_dot, &r_dot);
        db = db + dt * b_dot;
        dr = dr + dt * r_dot;
        pf_eq1_rates(mass, iz, lf, lr, cf, cr, v, db, dr, nxt - steer, &b_dot, &r_dot);
        a_end = ay + fade * v * (b_dot + dr);
        rho_end = rho + v * dt * curvature_slope;
        j0 = a - rho * v2;
        j1 = a_end - rho_end * v2;
        e = e + dt * e_dot + dt * dt * (j0 / 3.0 + j1 / 6.0);
        e_dot = e_dot + 0.5 * dt * (j0 + j1);
        a = a_end;
        rho = rho_end;
        delta = nxt;
    }
    out[0] = delta;
    out[1] = a;
    out[2] = yaw_rate + fade * dr;
    out[3] = e_dot;
    out[4] = e;
    out[5] = rho;
    out[6] = beta + fade * db;
}

static double sr_residual(const double *st, int sb, int d) {
    const double sxx = st[sb + SR_DELAY_SXX + d], sxy = st[sb + SR_DELAY_SXY + d];
    if (sxx > 0.0 && sxy > 0.0) return st[sb + SR_DELAY_SYY] - sxy * sxy / sxx;
    return st[sb + SR_DELAY_SYY];
}

static void sr_fit(double *st, int sb, int sc, double prev, double y, double forget, double threshold, double switch_ratio) {
    int d;
    st[sb + SR_DELAY_SYY] = forget * st[sb + SR_DELAY_SYY] + y * y;
    for (d = 0; d < SR_LATENCY_N_DELAY_MAX + 1; d++) {
        double x = st[sc + SR_LATENCY_COMMANDS + d] - prev;
        st[sb + SR_DELAY_SXY + d] = forget * st[sb + SR_DELAY_SXY + d] + x * y;
        st[sb + SR_DELAY_SXX + d] = forget * st[sb + SR_DELAY_SXX + d] + x * x;
    }
    if (st[sb + SR_DELAY_SYY] > threshold) {
        int current = (int)st[sb + SR_DELAY_DELAY], best;
        double r_current = sr_residual(st, sb, current), r_best, r;
        if (r_current > SR_DELAY_EXACT * st[sb + SR_DELAY_SYY]) {
            best = current;
            r_best = r_current;
            for (d = 0; d < SR_LATENCY_N_DELAY_MAX + 1; d++) {
                r = sr_residual(st, sb, d);
                if (r < r_best) {
                    best = d;
                    r_best = r;
                }
            }
            if (r_best < switch_ratio * r_current) st[sb + SR_DELAY_DELAY] = (double)best;
        }
    }
}

static int sr_delay_step(double *st, int sb, int sc, double steer, double forget, double threshold, double switch_ratio, double max_move) {
    if (!isfinite(steer)) {
        st[sb + SR_DELAY_HAVE_PREVIOUS] = 0.0;
        return (int)st[sb + SR_DELAY_DELAY];
    }
    if (st[sb + SR_DELAY_HAVE_PREVIOUS] > 0.5 && st[sc + SR_LATENCY_COUNT] > SR_LATENCY_N_DELAY_MAX + 0.5) {
        double prev = st[sb + SR_DELAY_PREVIOUS], y = steer - prev;
        if (-max_move < y && y < max_move) sr_fit(st, sb, sc, prev, y, forget, threshold, switch_ratio);
    }
    st[sb + SR_DELAY_PREVIOUS] = steer;
    st[sb + SR_DELAY_HAVE_PREVIOUS] = 1.0;
    return (int)st[sb + SR_DELAY_DELAY];
}

/* returns phi; *d_out the delay */
static double sr_delay_and_share(const double *p, int pl, int pb_lag, double *st, int sb, int sc, int s_lag, int repeated, double steer, int *d_out) {
    const int fixed = (int)p[pl + 1], lag_on = p[pb_lag] > 0.5;
    int have_prev, before, estimate, d;
    double prev;
    if (repeated) {
        *d_out = fixed > 0 ? fixed : (int)st[sb + SR_DELAY_DELAY];
        return lag_on ? st[s_lag + SR_LAG_SHARE] : 1.0;
    }
    have_prev = st[sb + SR_DELAY_HAVE_PREVIOUS] > 0.5 && st[sc + SR_LATENCY_COUNT] > SR_LATENCY_N_DELAY_MAX + 0.5;
    prev = st[sb + SR_DELAY_PREVIOUS];
    before = (int)st[sb + SR_DELAY_DELAY];
    estimate = sr_delay_step(st, sb, sc, steer, p[pl + 2], p[pl + 3], p[pl + 4], 0.95 * p[pl + 11]);
    d = fixed > 0 ? fixed : estimate;
    *d_out = d;
    if (!lag_on) return 1.0;
    if (d == 0 && fixed == 0 && estimate == before) return sr_lag_step(p, pb_lag, st, s_lag, steer);
    if (fixed == 0 && estimate != before) sr_lag_restart(p, pb_lag, st, s_lag, st[sb + SR_DELAY_SXY + d], st[sb + SR_DELAY_SXX + d]);
    if (have_prev && isfinite(steer)) return sr_lag_update(p, pb_lag, st, s_lag, steer - prev, st[sc + SR_LATENCY_COMMANDS + d] - prev);
    return st[s_lag + SR_LAG_SHARE];
}
