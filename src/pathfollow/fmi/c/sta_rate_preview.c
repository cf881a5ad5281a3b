/* sta-rate's feed-forward tables and rate-feasible preview, 1:1 ports of
   pathfollow/controllers/sta_rate/preview.py table_at, ff_slope_at and plan_rate (equations, and the
   McShane/Whitney envelopes of the plan, in that module's docstring): eq. 8's steer slope along the
   path (delta_ref = L*rho + K*V^2*rho, tables baked at export from the FMU's reference path),
   interpolated linearly in arc length, wrapped on closed paths, clamped at the ends of open ones. */

#include <math.h>

static double sr_py_mod(double x, double y) { /* Python's float %: the sign of the divisor */
    double m = fmod(x, y);
    if (m != 0.0) {
        if ((y < 0.0) != (m < 0.0)) m += y;
    } else {
        m = copysign(0.0, y);
    }
    return m;
}

static double sr_table_at(const double *base, int base_at, const double *scaled, int scaled_at, int n, double ds, double length, int closed, double s,
                          double k_us) {
    double f, a;
    int i, j;
    if (closed) {
        f = sr_py_mod(s, length) / ds;
        i = (int)f;
        if (n - 1 < i) i = n - 1;
        j = (i + 1) % n;
    } else {
        f = s / ds;
        if (f <= 0.0) return base[base_at] + k_us * scaled[scaled_at];
        i = (int)f;
        if (i >= n - 1) return base[base_at + n - 1] + k_us * scaled[scaled_at + n - 1];
        j = i + 1;
    }
    a = base[base_at + i] + k_us * scaled[scaled_at + i];
    return a + (f - (double)i) * (base[base_at + j] + k_us * scaled[scaled_at + j] - a);
}

static double sr_ff_slope_at(const double *tab, const double *tay, int n_table, double ds, double length, int closed, double s, double k_us) {
    return sr_table_at(tab, 0, tay, 0, n_table, ds, length, closed, s, k_us);
}

/* returns p_1 - p_0; *offset = p_0 - f_0 */
static double sr_plan_rate(const double *tables, int base_at, int scaled_at, int n_table, double ds, double length, int closed, double s0,
                           double ds_step, int n, double k_us, double step, double amax, double *offset) {
    double lo0 = INFINITY, lo1 = INFINITY, up0 = -INFINITY, up1 = -INFINITY, f0 = 0.0, fj, c0, c1, p0;
    int j;
    for (j = -n; j < n + 1; j++) {
        fj = sr_table_at(tables, base_at, tables, scaled_at, n_table, ds, length, closed, s0 + (double)j * ds_step, k_us);
        fj = fj > amax ? amax : (fj < -amax ? -amax : fj);
        if (j == 0) f0 = fj;
        c0 = step * (double)(j >= 0 ? j : -j);
        c1 = step * (double)(j >= 1 ? j - 1 : 1 - j);
        if (fj + c0 < lo0) lo0 = fj + c0;
        if (fj - c0 > up0) up0 = fj - c0;
        if (fj + c1 < lo1) lo1 = fj + c1;
        if (fj - c1 > up1) up1 = fj - c1;
    }
    p0 = 0.5 * (lo0 + up0);
    *offset = p0 - f0;
    return 0.5 * (lo1 + up1) - p0;
}
