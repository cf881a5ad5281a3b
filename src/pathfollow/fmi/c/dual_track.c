/* pathfollow's dual-track plant, the right-hand side and its RK4 step: a 1:1 port for the standalone plant FMU.

   Ported from (same operations, same order; read the equations there):
   - pathfollow/models/dual_track.py  derivative_into, outputs, initial_state (body, transient slips,
     wheel spin, loads with filtered ax/ay transfer, PI speed loop with traction control and ABS);
   - pathfollow/models/tyres.py       combined_forces_at (the default tyre model: simplified MF 5.2,
     normalised-slip combination) and pathfollow/params/magic_formula.py, the formulas it compiles;
   - pathfollow/models/elementary.py  atan (Cephes) and sin (series on |x| <= 3 pi/2) that the unit curve uses;
   - pathfollow/sim/integrators.py    _rk4_step_into, the classical RK4 step on preallocated buffers.
   The constants (the plant's, the elementary functions', the packed parameter vector) come from
   plant_model.h, written at export from the Python modules' own values as exact hexadecimal literals.
   The Python side is compiled by numba with fast-math contraction and reciprocal flags
   (dual_track.FASTMATH); this file is built with -ffp-contract=off, so the two agree to rounding,
   not bit for bit (tests/fmi/test_c_plant_fmu.py measures it). */

#define S_X 0
#define S_Y 1
#define S_YAW 2
#define S_VX 3
#define S_VY 4
#define S_R 5
#define S_OMEGA 6
#define S_SLIP_RATIO 10
#define S_LATERAL_SLIP 14
#define S_AX 18
#define S_AY 19
#define S_SPEED_INTEGRAL 20
#define N_STATES 21

/* ------------------------------------------------------------ elementary.py */

static double pf_atan(double x) {
    double a = fabs(x), base, extra, z, zz, p, q, y;
    if (a > PF_T3P8) {
        base = PF_HALF_PI; extra = PF_MOREBITS; z = -1.0 / a;
    } else if (a <= 0.66) {
        base = 0.0; extra = 0.0; z = a;
    } else {
        base = PF_QUARTER_PI; extra = 0.5 * PF_MOREBITS; z = (a - 1.0) / (a + 1.0);
    }
    zz = z * z;
    p = (((PF_P0 * zz + PF_P1) * zz + PF_P2) * zz + PF_P3) * zz + PF_P4;
    q = ((((zz + PF_Q0) * zz + PF_Q1) * zz + PF_Q2) * zz + PF_Q3) * zz + PF_Q4;
    y = base + (z * zz * p / q + z + extra);
    if (x != x) return x;
    return x < 0.0 ? -y : y;
}

static double pf_sin(double x) {
    double z, p;
    if (!(-PF_SIN_DIRECT <= x && x <= PF_SIN_DIRECT)) return sin(x);
    if (x > PF_HALF_PI) x = PF_PI - x;
    else if (x < -PF_HALF_PI) x = -PF_PI - x;
    z = x * x;
    p = ((((((((((PF_S11 * z + PF_S10) * z + PF_S9) * z + PF_S8) * z + PF_S7) * z + PF_S6) * z + PF_S5) * z + PF_S4) * z + PF_S3) * z + PF_S2) * z + PF_S1);
    return x + x * z * p;
}

/* Python's max(a, b) and min(a, b): a unless b is strictly beyond it */
static double pf_max(double a, double b) { return b > a ? b : a; }
static double pf_min(double a, double b) { return b < a ? b : a; }

/* ------------------------------------------------------------ magic_formula.py (tyres.py's compiled form) */

static double pf_load_change(double fz, double nominal_load) { return (fz - nominal_load) * (1.0 / nominal_load); }

static double pf_cornering_stiffness(double fz, double nominal_load, double factor, double load_factor) {
    double q;
    if (fz <= 0.0) return 0.0;
    q = fz * (1.0 / nominal_load) / load_factor;
    return factor * nominal_load * 2.0 * q / (1.0 + q * q);
}

static double pf_slip_stiffness(double fz, double dfz, double factor, double load_exponent) {
    if (fz <= 0.0) return 0.0;
    return factor * fz * exp(load_exponent * dfz);
}

static double pf_peak(double fz, double dfz, double friction, double peak_friction, double load_sensitivity) {
    if (fz <= 0.0) return 0.0;
    return friction * pf_max(peak_friction + load_sensitivity * dfz, 0.0) * fz;
}

static double pf_curvature_factor(double curvature, double load_sensitivity, double dfz) { return pf_min(curvature + load_sensitivity * dfz, 1.0); }

static double pf_unit_curve(double z, double shape, double curvature) { return pf_sin(shape * pf_atan(z - curvature * (z - pf_atan(z)))); }

static void pf_combined_slip_forces(double slip_ratio, double slip_angle, double kx, double ky, double peak_x, double peak_y, double shape_x,
                                    double shape_y, double curvature_x, double curvature_y, double *fx_out, double *fy_out) {
    double fx_lin, fy_lin, sx, sy, s, inv_s, fx, fy;
    if (peak_x <= 0.0 || peak_y <= 0.0) {
        *fx_out = 0.0; *fy_out = 0.0;
        return;
    }
    fx_lin = kx * slip_ratio;
    fy_lin = ky * slip_angle;
    sx = fx_lin / peak_x;
    sy = fy_lin / peak_y;
    s = sqrt(sx * sx + sy * sy);
    if (s < PF_TINY_SLIP) {
        *fx_out = fx_lin; *fy_out = fy_lin;
        return;
    }
    inv_s = 1.0 / s;
    fx = pf_unit_curve(s / shape_x, shape_x, curvature_x);
    fy = pf_unit_curve(s / shape_y, shape_y, curvature_y);
    *fx_out = peak_x * fx * sx * inv_s;
    *fy_out = peak_y * fy * sy * inv_s;
}

static void pf_combined_forces_at(double kappa, double alpha, double fz, double mu, const double *p, int base, double *fx, double *fy) {
    double fz0, dfz, kx, ky, dx, dy, ex, ey;
    if (fz <= 0.0) {
        *fx = 0.0; *fy = 0.0;
        return;
    }
    fz0 = p[base + T_NOMINAL_LOAD];
    dfz = pf_load_change(fz, fz0);
    kx = pf_slip_stiffness(fz, dfz, p[base + T_SLIP_STIFFNESS], p[base + T_SLIP_STIFFNESS_LOAD]);
    ky = pf_cornering_stiffness(fz, fz0, p[base + T_CORNERING_FACTOR], p[base + T_CORNERING_LOAD]);
    dx = pf_peak(fz, dfz, mu, p[base + T_LON_PEAK], p[base + T_LON_PEAK_LOAD]);
    dy = pf_peak(fz, dfz, mu, p[base + T_LAT_PEAK], p[base + T_LAT_PEAK_LOAD]);
    ex = pf_curvature_factor(p[base + T_LON_CURVATURE], p[base + T_LON_CURVATURE_LOAD], dfz);
    ey = pf_curvature_factor(p[base + T_LAT_CURVATURE], p[base + T_LAT_CURVATURE_LOAD], dfz);
    pf_combined_slip_forces(kappa, alpha, kx, ky, dx, dy, p[base + T_LON_SHAPE], p[base + T_LAT_SHAPE], ex, ey, fx, fy);
}

/* ------------------------------------------------------------ dual_track.py */

static double pf_smooth_sign(double z) {
    if (z > 19.0) return 1.0;
    if (z < -19.0) return -1.0;
    return tanh(z);
}

static void pf_derivative_into(const double *x, const double *u, const double *p, double *dx) {
    double m = p[P_MASS], lf = p[P_LF], lr = p[P_LR], wheelbase = lf + lr, h = p[P_CG_HEIGHT], radius = p[P_WHEEL_RADIUS];
    double inertia = p[P_WHEEL_INERTIA], mu = p[P_MU], yaw = x[S_YAW], vx = x[S_VX], vy = x[S_VY], r = x[S_R], delta = u[0];
    double cos_d = cos(delta), sin_d = sin(delta);
    double err, a_cmd, a_lim, drag, rolling, torque, drive, brake, a_applied, drive_front, drive_rear, brake_front, brake_rear;
    double ax_f, ay_f, long_transfer, lat_front, lat_rear, sum_fx = 0.0, sum_fy = 0.0, sum_mz = 0.0, ax_body, ay_body;
    int i;

    /* speed controller */
    err = u[1] - vx;
    a_cmd = p[P_SPEED_KP] * err + p[P_SPEED_KI] * x[S_SPEED_INTEGRAL];
    a_lim = pf_min(pf_max(a_cmd, -p[P_MAX_DECEL]), p[P_MAX_ACCEL]);
    drag = p[P_DRAG] * vx * fabs(vx);
    rolling = p[P_ROLLING] * m * PF_GRAVITY * pf_smooth_sign(vx / (radius * SPIN_SMOOTHING));
    torque = radius * (p[P_EQUIVALENT_MASS] * a_lim + drag + rolling);
    drive = pf_min(pf_max(torque, 0.0), p[P_MAX_DRIVE_TORQUE]);
    brake = pf_min(pf_max(-torque, 0.0), p[P_MAX_BRAKE_TORQUE]);
    a_applied = ((drive - brake) / radius - drag - rolling) / p[P_EQUIVALENT_MASS];
    if ((err > 0.0 && a_applied < a_cmd - 1e-9) || (err < 0.0 && a_applied > a_cmd + 1e-9)) {
        dx[S_SPEED_INTEGRAL] = 0.0; /* demand cut off: integrating would only wind up */
    } else {
        double e = err / SPEED_INTEGRAL_BAND;
        dx[S_SPEED_INTEGRAL] = err / (1.0 + e * e);
    }
    drive_front = 0.5 * drive * p[P_FRONT_DRIVE_SHARE];
    drive_rear = 0.5 * drive * (1.0 - p[P_FRONT_DRIVE_SHARE]);
    brake_front = 0.5 * brake * p[P_FRONT_BRAKE_SHARE];
    brake_rear = 0.5 * brake * (1.0 - p[P_FRONT_BRAKE_SHARE]);

    /* wheel loads from the filtered accelerations */
    ax_f = x[S_AX];
    ay_f = x[S_AY];
    long_transfer = 0.5 * m * ax_f * h / wheelbase;
    lat_front = m * lr / wheelbase * ay_f * h / p[P_TRACK_FRONT];
    lat_rear = m * lf / wheelbase * ay_f * h / p[P_TRACK_REAR];

    for (i = 0; i < 4; i++) {
        int left = i % 2 == 0, tp;
        double xi, yi, half, fz, lat, cs, sn, t_drive, t_brake, vcx, vcy, vwx, vwy, v_relax, omega, slip_ratio, lateral_slip, mu_wheel;
        double fxw, fyw, resisting, fxb, fyb;
        if (i < 2) {
            xi = lf; half = 0.5 * p[P_TRACK_FRONT]; fz = p[P_FZ_FRONT] - long_transfer; lat = lat_front; cs = cos_d; sn = sin_d;
            t_drive = drive_front; t_brake = brake_front; tp = P_TIRE;
        } else {
            xi = -lr; half = 0.5 * p[P_TRACK_REAR]; fz = p[P_FZ_REAR] + long_transfer; lat = lat_rear; cs = 1.0; sn = 0.0;
            t_drive = drive_rear; t_brake = brake_rear; tp = P_TIRE_REAR;
        }
        if (left) {
            yi = half; fz -= lat;
        } else {
            yi = -half; fz += lat;
        }
        fz = pf_max(fz, 0.0);
        vcx = vx - r * yi;
        vcy = vy + r * xi;
        vwx = cs * vcx + sn * vcy;
        vwy = -sn * vcx + cs * vcy;
        v_relax = sqrt(vwx * vwx + SLIP_SPEED_FLOOR * SLIP_SPEED_FLOOR);
        omega = x[S_OMEGA + i];
        slip_ratio = x[S_SLIP_RATIO + i];
        lateral_slip = x[S_LATERAL_SLIP + i];
        dx[S_SLIP_RATIO + i] = (omega * radius - vwx - v_relax * slip_ratio) / p[tp + T_RELAXATION_LONGITUDINAL];
        dx[S_LATERAL_SLIP + i] = (-vwy - v_relax * lateral_slip) / p[tp + T_RELAXATION_LATERAL];
        mu_wheel = mu * (left ? p[P_MU_SCALE_LEFT] : p[P_MU_SCALE_RIGHT]);
        pf_combined_forces_at(slip_ratio, lateral_slip, fz, mu_wheel, p, tp, &fxw, &fyw);
        t_drive *= pf_min(pf_max((SLIP_RATIO_LIMIT + SLIP_RATIO_BAND - slip_ratio) / SLIP_RATIO_BAND, 0.0), 1.0);
        t_brake *= pf_min(pf_max((SLIP_RATIO_LIMIT + SLIP_RATIO_BAND + slip_ratio) / SLIP_RATIO_BAND, 0.0), 1.0);
        resisting = (t_brake + p[P_ROLLING] * fz * radius) * pf_smooth_sign(omega / SPIN_SMOOTHING);
        dx[S_OMEGA + i] = (t_drive - resisting - fxw * radius) / inertia;
        fxb = cs * fxw - sn * fyw;
        fyb = sn * fxw + cs * fyw;
        sum_fx += fxb;
        sum_fy += fyb;
        sum_mz += xi * fyb - yi * fxb;
    }

    ax_body = (sum_fx - drag) / m;
    ay_body = (sum_fy + p[P_EXT_FY]) / m;
    sum_mz += p[P_EXT_MZ];
    dx[S_X] = vx * cos(yaw) - vy * sin(yaw);
    dx[S_Y] = vx * sin(yaw) + vy * cos(yaw);
    dx[S_YAW] = r;
    dx[S_VX] = ax_body + vy * r;
    dx[S_VY] = ay_body - vx * r;
    dx[S_R] = sum_mz / p[P_YAW_INERTIA];
    dx[S_AX] = (ax_body - ax_f) / p[P_LOAD_TAU];
    dx[S_AY] = (ay_body - ay_f) / p[P_LOAD_TAU];
}

/* outputs(): vx, vy, yaw rate, beta, ay, ax */
static void pf_outputs(const double *x, const double *u, const double *p, double *out) {
    double dx[N_STATES];
    double vx = x[S_VX], vy = x[S_VY], r = x[S_R];
    pf_derivative_into(x, u, p, dx);
    out[0] = vx;
    out[1] = vy;
    out[2] = r;
    out[3] = atan2(vy, pf_max(vx, MIN_BETA_SPEED));
    out[4] = dx[S_VY] + vx * r;
    out[5] = dx[S_VX] - vy * r;
}

static void pf_initial_state(double x0, double y0, double yaw0, double speed, const double *p, double *x) {
    int i;
    for (i = 0; i < N_STATES; i++) x[i] = 0.0;
    x[S_X] = x0;
    x[S_Y] = y0;
    x[S_YAW] = yaw0;
    x[S_VX] = speed;
    for (i = 0; i < 4; i++) x[S_OMEGA + i] = speed / p[P_WHEEL_RADIUS];
}

/* ------------------------------------------------------------ integrators.py: _rk4_step_into */

static void pf_rk4_step(double *x, const double *u, const double *p, double dt) {
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], tmp[N_STATES];
    int i;
    pf_derivative_into(x, u, p, k1);
    for (i = 0; i < N_STATES; i++) tmp[i] = x[i] + 0.5 * dt * k1[i];
    pf_derivative_into(tmp, u, p, k2);
    for (i = 0; i < N_STATES; i++) tmp[i] = x[i] + 0.5 * dt * k2[i];
    pf_derivative_into(tmp, u, p, k3);
    for (i = 0; i < N_STATES; i++) tmp[i] = x[i] + dt * k3[i];
    pf_derivative_into(tmp, u, p, k4);
    for (i = 0; i < N_STATES; i++) x[i] = x[i] + (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}
