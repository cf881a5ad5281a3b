/* sta-rate's online estimators, 1:1 ports of pathfollow/controllers/sta_rate/ (each function names the
   Python it ports; the equations and sources are in those modules' docstrings):

   understeer.py estimate_step: RLS with forgetting (Ljung 1999, 11.2) on delta - L*r/V = K*a_y + D*r_dot;
   filter.py filter_step: the one-period complementary filter of a_y, e_dot, e;
   lag.py lag_step, lag_update, restart, compensate: the steering lag's share phi per period (RLS) and
     the command scaled by 1/phi;
   gain_ratio.py ratio_step: the plant/design steer-gain ratio b (RLS, clamped to [Km, KM]).

   The slot offsets (SR_<MODULE>_<NAME>) are the Python modules' constants, written into
   pathfollow_model.h at export, so the C reads the same slots of the same vectors. */

#include <math.h>

static double sr_estimate_step(const double *p, int pb, double *st, int sb, double v, double steer, double ay, double r) {
    const double alpha = p[pb], lam_f = p[pb + 1], min_ay = p[pb + 2], v_min = p[pb + 3], dt = p[pb + 4], wheelbase = p[pb + 5];
    const double k_max = p[pb + 6], p0k = p[pb + 7], p0d = p[pb + 8];
    double y = steer - wheelbase * r / v, f0, f1, f2, yf, af, rf, k_us, d_us, bf, p11, p12, p22, q1, q2, den, err, k, d, lim;
    if (st[sb + SR_UNDERSTEER_HAVE_FILTER] == 0.0 || !(y == y && ay == ay && r == r)) {
        if (y == y && ay == ay && r == r) {
            st[sb + SR_UNDERSTEER_YF] = y;
            st[sb + SR_UNDERSTEER_AF] = ay;
            st[sb + SR_UNDERSTEER_RF] = r;
            st[sb + SR_UNDERSTEER_HAVE_FILTER] = 1.0;
        }
        return st[sb + SR_UNDERSTEER_K];
    }
    f0 = st[sb + SR_UNDERSTEER_YF];
    f1 = st[sb + SR_UNDERSTEER_AF];
    f2 = st[sb + SR_UNDERSTEER_RF];
    yf = f0 + alpha * (y - f0);
    af = f1 + alpha * (ay - f1);
    rf = f2 + alpha * (r - f2);
    st[sb + SR_UNDERSTEER_YF] = yf;
    st[sb + SR_UNDERSTEER_AF] = af;
    st[sb + SR_UNDERSTEER_RF] = rf;
    k_us = st[sb + SR_UNDERSTEER_K];
    d_us = st[sb + SR_UNDERSTEER_D];
    if ((af > 0.0 ? af : -af) < min_ay || v < v_min) return k_us;
    bf = (rf - f2) / dt;
    p11 = st[sb + SR_UNDERSTEER_P11];
    p12 = st[sb + SR_UNDERSTEER_P12];
    p22 = st[sb + SR_UNDERSTEER_P22];
    q1 = p11 * af + p12 * bf;
    q2 = p12 * af + p22 * bf;
    den = lam_f + af * q1 + bf * q2;
    err = yf - k_us * af - d_us * bf;
    k = k_us + q1 / den * err;
    d = d_us + q2 / den * err;
    p11 = (p11 - q1 * q1 / den) / lam_f;
    p12 = (p12 - q1 * q2 / den) / lam_f;
    p22 = (p22 - q2 * q2 / den) / lam_f;
    if (p11 > p0k) p11 = p0k;
    if (p22 > p0d) p22 = p0d;
    lim = sqrt(p11 * p22);
    if (p12 > lim) p12 = lim;
    else if (p12 < -lim) p12 = -lim;
    st[sb + SR_UNDERSTEER_P11] = p11;
    st[sb + SR_UNDERSTEER_P12] = p12;
    st[sb + SR_UNDERSTEER_P22] = p22;
    k_us = k < 0.0 ? 0.0 : (k > k_max ? k_max : k);
    st[sb + SR_UNDERSTEER_K] = k_us;
    st[sb + SR_UNDERSTEER_D] = d < 0.0 ? 0.0 : d;
    return k_us;
}

static void sr_filter_step(double *st, int slot, double gain_ay, double gain_error, double dt, double steer_gain, double *ay, double *e_dot, double *e,
                           double curvature, double v) {
    double ay_f, e_dot_f, e_f, e_pred, e_dot_pred, ay_pred;
    if (!(isfinite(*ay) && isfinite(*e_dot) && isfinite(*e))) {
        st[slot + SR_FILTER_STARTED] = 0.0;
        return;
    }
    if (st[slot + SR_FILTER_STARTED] < 0.5) {
        st[slot + SR_FILTER_STARTED] = 1.0;
        st[slot + SR_FILTER_AY] = *ay;
        st[slot + SR_FILTER_E_DOT] = *e_dot;
        st[slot + SR_FILTER_E] = *e;
        return;
    }
    ay_f = st[slot + SR_FILTER_AY];
    e_dot_f = st[slot + SR_FILTER_E_DOT];
    e_f = st[slot + SR_FILTER_E];
    e_pred = e_f + dt * e_dot_f;
    e_dot_pred = e_dot_f + dt * (ay_f - curvature * v * v);
    ay_pred = ay_f + dt * steer_gain * st[slot + SR_FILTER_LAST_RATE];
    ay_f = ay_pred + gain_ay * (*ay - ay_pred);
    e_dot_f = e_dot_pred + gain_error * (*e_dot - e_dot_pred);
    e_f = e_pred + gain_error * (*e - e_pred);
    st[slot + SR_FILTER_AY] = ay_f;
    st[slot + SR_FILTER_E_DOT] = e_dot_f;
    st[slot + SR_FILTER_E] = e_f;
    *ay = ay_f;
    *e_dot = e_dot_f;
    *e = e_f;
}

static void sr_lag_restart(const double *p, int pb, double *st, int sb, double num, double den) {
    double share;
    st[sb + SR_LAG_MOVED_TIMES_STEP] = num;
    st[sb + SR_LAG_STEP_SQUARED] = den;
    if (den > p[pb + 2]) {
        share = num / den;
        if (share >= SR_LAG_UNITY) share = 1.0;
        else if (share < p[pb + 3]) share = p[pb + 3];
        st[sb + SR_LAG_SHARE] = share;
    }
}

static double sr_lag_update(const double *p, int pb, double *st, int sb, double moved, double step) {
    if (moved != 0.0 && -p[pb + 4] <= moved && moved <= p[pb + 4]) {
        const double forget = p[pb + 1];
        double num = forget * st[sb + SR_LAG_MOVED_TIMES_STEP] + moved * step;
        double den = forget * st[sb + SR_LAG_STEP_SQUARED] + step * step;
        sr_lag_restart(p, pb, st, sb, num, den);
    }
    return st[sb + SR_LAG_SHARE];
}

static double sr_lag_step(const double *p, int pb, double *st, int sb, double steer) {
    if (st[sb + SR_LAG_SENT] > 0.5 && isfinite(steer))
        sr_lag_update(p, pb, st, sb, steer - st[sb + SR_LAG_LAST_STEER], st[sb + SR_LAG_LAST_COMMAND] - st[sb + SR_LAG_LAST_STEER]);
    return st[sb + SR_LAG_SHARE];
}

static double sr_lag_compensate(double *st, int sb, double cmd, double steer, double measured, double share, double max_angle) {
    if (share < 1.0) {
        cmd = steer + (cmd - steer) / share;
        cmd = cmd > max_angle ? max_angle : (cmd < -max_angle ? -max_angle : cmd);
    }
    st[sb + SR_LAG_SENT] = isfinite(measured) ? 1.0 : 0.0;
    st[sb + SR_LAG_LAST_COMMAND] = cmd;
    st[sb + SR_LAG_LAST_STEER] = steer;
    return cmd;
}

static double sr_ratio_step(double *st, int sb, double ay, double steer, double steer_gain, double forget, double threshold, double max_ay, double low,
                            double high) {
    if (!(isfinite(ay) && isfinite(steer))) {
        st[sb + SR_GAIN_RATIO_HAVE_PREVIOUS] = 0.0;
        return st[sb + SR_GAIN_RATIO_RATIO];
    }
    if (st[sb + SR_GAIN_RATIO_HAVE_PREVIOUS] > 0.5 && -max_ay <= ay && ay <= max_ay && -max_ay <= st[sb + SR_GAIN_RATIO_PREVIOUS_AY] &&
        st[sb + SR_GAIN_RATIO_PREVIOUS_AY] <= max_ay) {
        double x = steer_gain * (steer - st[sb + SR_GAIN_RATIO_PREVIOUS_STEER]);
        if (x != 0.0) {
            double sxy = forget * st[sb + SR_GAIN_RATIO_SUM_XY] + x * (ay - st[sb + SR_GAIN_RATIO_PREVIOUS_AY]);
            double sxx = forget * st[sb + SR_GAIN_RATIO_SUM_XX] + x * x;
            st[sb + SR_GAIN_RATIO_SUM_XY] = sxy;
            st[sb + SR_GAIN_RATIO_SUM_XX] = sxx;
            if (sxx > threshold) {
                double b = sxy / sxx;
                st[sb + SR_GAIN_RATIO_RATIO] = b < low ? low : (b > high ? high : b);
            }
        }
    }
    st[sb + SR_GAIN_RATIO_PREVIOUS_AY] = ay;
    st[sb + SR_GAIN_RATIO_PREVIOUS_STEER] = steer;
    st[sb + SR_GAIN_RATIO_HAVE_PREVIOUS] = 1.0;
    return st[sb + SR_GAIN_RATIO_RATIO];
}
