"""``sta-rate``: super-twisting path following designed with the steering actuator.

Eq. 14 is part of the plant: the road-wheel angle delta is a state, its rate
u = delta_dot the control, |u| <= max_steer_rate, |delta| <= max_steer_angle.
The output is the angle the actuator reaches in one control period T from the
applied angle in the measurement, ``delta_cmd = m.steer + T*u``, inside both
limits by construction (the simulator's eq. 14 actuator never clips it).

Sliding variables (ISO 8855 signs, e > 0 left of the path):

    s       = e_dot + lambda*e                               (eq. 16)
    s_dot   = e_ddot + lambda*e_dot,   e_ddot = a_y - rho*V^2 (eq. 2, a_y measured)
    sigma   = s_dot + c*s              relative degree one in u

With the design model (eq. 1, ``pathfollow.models.design_model``) at the
observed beta, measured r and applied delta:

    sigma_dot = phi + g*u,  g = mu*Cf/m (steer_gain),
    phi = V*(a11*beta_dot + a12*r_dot + r_dot) + lambda*e_ddot + c*s_dot  (+ path terms)

Law (super-twisting on sigma, Levant 1993; implicit Euler discretization,
Brogliato, Polyakov & Efimov, IEEE TAC 65(8), 2020, with the prediction gain
raised to the upper control-gain bound so that it cannot overshoot):

    v     = -k1*|x|^(1/2)*sign(x) - w,   w_{k+1} = w_k + T*k2*zeta_k
    u     = sat( u_ff + (-phi + v)/g_eff )

where x is sigma one period ahead under the nominal prediction (closed form,
see :func:`implicit_twist`), zeta in Sgn(x) and u_ff = d(delta_ref)/dt of
eq. 8 along the path preview. The nominal gain g_eff = g*V^2/(V^2 + g*L)
blends in the kinematic gain V^2/L at walking pace (design model alone:
g, independent of V, far above what the car gives below 7 m/s). Below V0 = sqrt(g*L) the prediction horizon is
stretched by (V^2 + g*L)/(2*V^2) (``low_speed_horizon``): the car's transient, front-axle gain does
not fade with g_eff, and one period must not overshoot it by more than the stability bound.

Anti-windup (conditioning): when u saturates, the integral increment that
would deepen the saturation is dropped, and |w| is bounded by g_eff times
the rate budget (the integral can never ask for more than the actuator has).

Options (docs/paper-notes.md 5.9): ``latency_compensation`` (on; inert, bit for bit, without a delay),
the reading rolled forward over the commands in flight by the delay, given (``latency``) or estimated
from the measured steer against the commands sent (:mod:`pathfollow.controllers.sta_rate.latency`,
:mod:`pathfollow.controllers.sta_rate.delay`, :mod:`pathfollow.controllers.sta_rate.gain_ratio`);
``lag_compensation`` (on; inert, bit for bit, without a
lag), the steering lag's share per period measured and the step scaled by its inverse
(:mod:`pathfollow.controllers.sta_rate.lag`: with a lag the command is no longer within R*T of
the applied steer, the wheels' expected move is); off by default, ``understeer_estimation``, eq. 8's K
estimated online (:mod:`pathfollow.controllers.sta_rate.understeer`; it finds the plant's K but
tracks worse than the design K), and ``filter_time_ay`` / ``filter_time_error``, a complementary
filter of the measured a_y, e_dot and e against sensor noise (:mod:`pathfollow.controllers.sta_rate.filter`), and
``rate_feasible_preview``, the feed-forward from the best sup-norm rate-feasible plan of eq. 8's steer with sigma
taken from the plan (:mod:`pathfollow.controllers.sta_rate.preview`; off: it tracked worse, paper-notes 5.10);
``horizon_curvature``, sigma's curvature read at the implicit step's horizon point s + V*H
(:mod:`pathfollow.controllers.sta_rate.horizon_path`, paper-notes 5.11); ``feasible_reference``, the law on the
deviation from a reference planned at reset within the a_y rate Km*g*R (:mod:`pathfollow.controllers.sta_rate.reference_plan`,
paper-notes 5.12).

Code: :func:`sample_step` (estimators, filter, :func:`law_step`, compensation) on a packed parameter vector
and a state vector, plain arithmetic. ``compute`` calls it compiled by numba (2.7 us where the
Python law took 9.4 us: ``benchmarks/bench_controllers.py``) and the simulator's compiled
loop compiles the same function, so both give the same bits.

Gain conditions: ``pathfollow.analysis.gains`` (sta-rate section) and
docs/paper-notes.md 5.9.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pathfollow.controllers.base import CompiledLaw, Controller, Measurement
from pathfollow.controllers.sta_rate import filter as measurement_filter
from pathfollow.controllers.sta_rate import lag as lag_slots
from pathfollow.controllers.sta_rate import understeer as understeer
from pathfollow.controllers.sta_rate.filter import blend_gain, filter_step
from pathfollow.controllers.sta_rate import delay as delay_slots
from pathfollow.controllers.sta_rate import latency as latency_slots
from pathfollow.controllers.sta_rate import gain_ratio as ratio_slots
from pathfollow.controllers.sta_rate.delay import delay_and_share
from pathfollow.controllers.sta_rate.gain_ratio import ratio_step
from pathfollow.controllers.sta_rate.lag import compensate, lag_step
from pathfollow.controllers.sta_rate.latency import N_DELAY_MAX, record, roll_forward
from pathfollow.controllers.sta_rate.understeer import estimate_step
from pathfollow.models import design_model as dm
from pathfollow.models.design_model import eq1_rates
from pathfollow.controllers.sta_rate.params import SuperTwistingRateParams
from pathfollow.controllers.sta_rate import preview as preview_plan
from pathfollow.controllers.sta_rate.preview import ff_slope_at, plan_rate
from pathfollow.controllers.sta_rate.horizon_path import curvature_at_horizon
from pathfollow.controllers.sta_rate import reference_plan, tables
from pathfollow.controllers.sta_rate.reference_plan import deviation
from pathfollow.controllers.sta_rate.clearance import reference_clearance


def implicit_twist(sigma: float, w: float, k1: float, k2: float, horizon: float, dt: float) -> tuple[float, float]:
    """One implicit-Euler step of the super-twisting law for sigma_dot = v.

    Solves x = sigma + H*v, v = -k1*|x|^0.5*sign(x) - w', w' = w + T*k2*zeta,
    zeta in Sgn(x), H = ``horizon`` (prediction), T = ``dt`` (integral step);
    returns (v, w'). If |sigma - H*w| <= H*T*k2 the solution is x = 0 with
    zeta = (sigma - H*w)/(H*T*k2), so v = -sigma/H; otherwise |x|^0.5 = r solves
    r^2 + H*k1*r = |sigma - H*w| - H*T*k2.
    """
    a0 = sigma - horizon * w
    band = horizon * dt * k2
    if band >= abs(a0):
        zeta = a0 / band if band > 0.0 else 0.0
        w_new = w + dt * k2 * zeta
        return -w_new, w_new
    sgn = 1.0 if a0 > 0.0 else -1.0
    q = horizon * k1
    root = 0.5 * (-q + math.sqrt(q * q + 4.0 * (abs(a0) - band)))
    w_new = w + dt * k2 * sgn
    return -k1 * root * sgn - w_new, w_new


def law_step(law, model, limits, ff, tab, tay, k_us, v, steer, ay, yaw_rate, e_dot, e, curvature, beta, s_path, w_old, u_plan, plan_offset):
    """One sample of the law (module docstring), plain arithmetic on floats: :func:`sample_step`
    calls it, for the Python controller and the compiled loop alike (the same code, so the same
    bits). ``v``: the speed, at least the law's minimum; ``steer``: the measured steer within the
    angle limit (sample_step floors and clamps both once). ``law``, ``model``, ``limits``, ``ff``:
    the tuples packed in ``reset``; ``tab``, ``tay``: the feed-forward slope tables. Returns
    (command, w, sigma, s, integral term, feed-forward, steer rate, saturation side)."""
    lam, c, k1, k2, horizon, _min_speed, drift, ff_gain, preview = law  # the speed comes floored (sample_step)
    mass, iz, lf, lr, cf, cr, g_nominal, g_wheelbase = model
    amax, rmax, dt = limits
    s = e_dot + lam * e
    v2 = v * v
    e_ddot = ay - curvature * v2
    s_dot = e_ddot + lam * e_dot
    sigma = s_dot + c * s
    # design-model drift of a_y (eq. 1 at the observed beta, measured r, applied delta)
    beta_dot, yaw_acc = eq1_rates(mass, iz, lf, lr, cf, cr, v, beta, yaw_rate, steer)
    beta_ddot_free = eq1_rates(mass, iz, lf, lr, cf, cr, v, beta_dot, yaw_acc, 0.0)[0]
    # below V0 = sqrt(g*L) (7 m/s) the car is kinematic: fade the dynamic model out
    fade = v2 / (v2 + g_wheelbase)
    g = g_nominal * fade
    phi = drift * fade * v * (beta_ddot_free + yaw_acc) + lam * e_ddot + c * s_dot
    s_ahead = s_path + v * preview
    if u_plan == u_plan:  # the rate-feasible preview's first step (sta_rate/preview.py)
        u_ff = ff_gain * u_plan
    else:
        u_ff = ff_gain * v * ff_slope_at(tab, tay, ff[0], ff[1], ff[2], s_ahead, k_us) if math.isfinite(s_ahead) else 0.0
    # the plan holds the steer plan_offset from eq. 8's: the sigma that steer makes is the plan's, not an error
    sigma = sigma - g * plan_offset
    # prediction with the largest steer gain (KM*g): one period never overshoots
    twist, w_new = implicit_twist(sigma, w_old, k1, k2, horizon, dt)
    u_raw = u_ff + (-phi + twist) / g
    hi = (amax - steer) / dt
    if hi > rmax:
        hi = rmax
    lo = (-amax - steer) / dt
    if lo < -rmax:
        lo = -rmax
    sat = 0.0
    if u_raw > hi:
        u, sat = hi, 1.0
    elif u_raw < lo:
        u, sat = lo, -1.0
    elif u_raw == u_raw:
        u = u_raw
    else:  # non-finite input: hold the wheels, keep the integral
        u, w_new = 0.0, w_old
    # conditioning: w enters u as -w/g, so an increase of w lowers u
    if sat != 0.0 and (w_new - w_old) * sat < 0.0:
        w_new = w_old
    wmax = 2.0 * rmax * g
    if w_new > wmax:
        w_new = wmax
    elif w_new < -wmax:
        w_new = -wmax
    cmd = steer + dt * u
    cmd = amax if cmd > amax else (-amax if cmd < -amax else cmd)
    return cmd, w_new, sigma, s, -w_new / g, u_ff, u, sat


# packed parameters (built in reset): law, design model, limits, feed-forward grid, K of eq. 8, the
# estimator's switch and constants, the measurement filter's blend gains (a_y; e and e_dot), the lag's
P_LAW, P_MODEL, P_LIMITS, P_FF, P_K_DESIGN, P_ESTIMATING, P_EST = 0, 9, 17, 20, 23, 24, 25
P_FILTER = P_EST + understeer.N_CONSTANTS
P_LAG = P_FILTER + measurement_filter.N_CONSTANTS
P_LATENCY = P_LAG + lag_slots.N_CONSTANTS  # switch, fixed delay (periods), forgetting, excitation, switch ratio
P_LOW_SPEED = P_LATENCY + 12  # the low-speed horizon's switch
P_PREVIEW = P_LOW_SPEED + 1  # the preview plan: switch, samples N, step r*T (sta_rate/preview.py)
P_HORIZON_PATH = P_PREVIEW + 3  # sigma's curvature at the horizon point (sta_rate/horizon_path.py)
P_REFERENCE = P_HORIZON_PATH + 1  # the law on the deviation from the feasible reference (sta_rate/reference_plan.py)
P_DRIFT_FADE = P_REFERENCE + 1  # the design model's drift faded out of the command below V0
N_PACKED = P_DRIFT_FADE + 1
# state: the integral w, then the slots of the estimator, the measurement filter and the lag estimate
# (named in their modules), then the held-sample pair
S_W, S_EST = 0, 1
S_MEASUREMENT_FILTER = S_EST + understeer.N_SLOTS
S_LAG = S_MEASUREMENT_FILTER + measurement_filter.N_SLOTS
S_LATENCY = S_LAG + lag_slots.N_SLOTS  # the commands sent (sta_rate/latency.py), then the delay estimate's fits
S_DELAY = S_LATENCY + latency_slots.N_SLOTS
S_RATIO = S_DELAY + delay_slots.N_SLOTS
S_HOLD = S_RATIO + ratio_slots.N_SLOTS  # time of the last fresh sample, the law's last command
N_STATE = S_HOLD + 2


def sample_step(p, tab, tay, st, t, vx, steer, ay, yaw_rate, e_dot, e, curvature, beta, s_path):
    """One sample on the packed vectors: the estimator, the measurement filter and the lag estimate
    (each when on), :func:`law_step`, the lag compensation; updates ``st`` and returns (command, sigma,
    s, integral term, feed-forward, steer rate, saturation side, K, the lag's share phi, the delay rolled
    over in s). Compiled for the Python controller and the compiled loop alike. With the latency
    compensation and a delay d > 0 the reading is rolled forward d periods first (sta_rate/latency.py).

    A sample whose time did not advance is a lost one, held (``dropout``): its steer is where the
    wheels were a period ago, and stepping from it would pull them back by the last step, so the
    law steps from its own last command instead (and the lag estimate learns nothing from it)."""
    repeated = t <= st[S_HOLD]
    raw_steer = steer
    if repeated:
        steer = st[S_HOLD + 1]
    else:
        st[S_HOLD] = t
    k_us = p[P_K_DESIGN]
    v = abs(vx)
    if v < p[P_LAW + 5]:
        v = p[P_LAW + 5]
    amax = p[P_LIMITS]
    held = steer
    if not -amax <= held <= amax:  # NaN lands here too
        held = amax if held > amax else (-amax if held < -amax else 0.0)
    if p[P_REFERENCE] > 0.5 and math.isfinite(s_path):
        curvature, e, e_dot = deviation(tay, len(tab), p[P_FF], p[P_FF + 1], p[P_FF + 2] > 0.5, s_path, v, curvature, e, e_dot)
    if p[P_ESTIMATING] > 0.5:
        k_us = estimate_step(p, P_EST, st, S_EST, v, held, ay, yaw_rate)
    if p[P_FILTER] < 1.0 or p[P_FILTER + 1] < 1.0:
        gain = p[P_MODEL + 6] * v * v / (v * v + p[P_MODEL + 7])  # g_eff of the law
        ay, e_dot, e = filter_step(st, S_MEASUREMENT_FILTER, p[P_FILTER], p[P_FILTER + 1], p[P_LIMITS + 2], gain, ay, e_dot, e, curvature, v)
    share = 1.0
    d = 0
    if p[P_LATENCY] > 0.5:  # the delay (fixed or estimated) and the lag's share paired with it
        share, d = delay_and_share(p, P_LATENCY, P_LAG, st, S_DELAY, S_LATENCY, S_LAG, repeated, steer)
        ratio = p[P_LATENCY + 5]
        if ratio <= 0.0:
            ratio = st[S_RATIO + ratio_slots.RATIO] if repeated else ratio_step(
                st, S_RATIO, ay, steer, p[P_MODEL + 6] * v * v / (v * v + p[P_MODEL + 7]), p[P_LATENCY + 2], p[P_LATENCY + 9],
                p[P_LATENCY + 6], p[P_LATENCY + 7], p[P_LATENCY + 8])
    elif p[P_LAG] > 0.5:
        share = st[S_LAG + lag_slots.SHARE] if repeated else lag_step(p, P_LAG, st, S_LAG, steer)
    if d > 0:  # the reading rolled forward to the present (one period more for a held reading)
        n = d + 1 if repeated and d < N_DELAY_MAX else d
        measured = raw_steer if -amax <= raw_steer <= amax else held
        slope = ff_slope_at(tab, tab, p[P_FF], p[P_FF + 1], p[P_FF + 2] > 0.5, s_path, 0.0) / p[P_MODEL + 7] * p[P_MODEL + 6] if math.isfinite(s_path) else 0.0
        model = (p[9], p[10], p[11], p[12], p[13], p[14], p[15], p[16])
        held, ay, yaw_rate, e_dot, e, curvature, beta = roll_forward(model, ratio, st, S_LATENCY, n, share, p[P_LIMITS + 2], amax, v, measured, ay,
                                                                     yaw_rate, e_dot, e, curvature, beta, slope)
        s_path = s_path + v * n * p[P_LIMITS + 2]
    # the implicit prediction's horizon grows with the delay rolled over, and the preview by as much: it
    # covers the law's lags, of which the horizon is one (paper-notes 5.9, 'Latency')
    grow = p[4] * p[P_LATENCY + 10] * d
    horizon = p[4] + grow
    if p[P_LOW_SPEED] > 0.5:  # the transient gain is the unfaded KM*g: a horizon that keeps one step stable below V0
        stretch = 0.5 * (v * v + p[P_MODEL + 7]) / (v * v)
        if stretch > 1.0:
            horizon = horizon * stretch
    drift = p[6]
    if p[P_DRIFT_FADE] > 0.5:  # phi/g is the command's drift, g faded by V^2/(V^2 + g*L): fade it out of the command below V0
        drift = drift * (v * v * (v * v)) / (v * v * (v * v) + p[P_MODEL + 7] * p[P_MODEL + 7])
    law = (p[0], p[1], p[2], p[3], horizon, p[5], drift, p[7], p[8] + grow)
    model = (p[9], p[10], p[11], p[12], p[13], p[14], p[15], p[16])
    limits = (p[17], p[18], p[19])
    ff = (p[20], p[21], p[22] > 0.5)
    u_plan, plan_offset = math.nan, 0.0
    if p[P_PREVIEW] > 0.5 and math.isfinite(s_path):  # the first step of the rate-feasible plan of eq. 8's steer ahead, at the current speed
        s_ahead = s_path + v * law[8]
        n_table = len(tab)
        step, plan_offset = plan_rate(tay, n_table, 2 * n_table, n_table, p[P_FF], p[P_FF + 1], p[P_FF + 2] > 0.5, s_ahead, v * p[P_LIMITS + 2],
                                      int(p[P_PREVIEW + 1]), k_us, p[P_PREVIEW + 2], p[P_LIMITS])
        u_plan = step / p[P_LIMITS + 2]
    if p[P_HORIZON_PATH] > 0.5 and math.isfinite(s_path):  # the path term over the implicit step's horizon
        curvature = curvature_at_horizon(tay, len(tab), ff[0], ff[1], ff[2], s_path, v, horizon, p[P_MODEL + 7] / p[P_MODEL + 6])
    cmd, w_new, sigma, s, integral, u_ff, u, sat = law_step(law, model, limits, ff, tab, tay, k_us, v, held, ay, yaw_rate, e_dot, e,
                                                         curvature, beta, s_path, st[S_W], u_plan, plan_offset)
    st[S_W] = w_new
    st[S_MEASUREMENT_FILTER + measurement_filter.LAST_RATE] = u
    st[S_HOLD + 1] = cmd
    if p[P_LAG] > 0.5:
        cmd = compensate(st, S_LAG, cmd, held, math.nan if repeated else steer, share, amax)
    if p[P_LATENCY] > 0.5:
        record(st, S_LATENCY, cmd)
    return cmd, sigma, s, integral, u_ff, u, sat, k_us, share, d * p[P_LIMITS + 2]


# the Measurement slots the law reads, for the compiled loop's observation vector
_T, _VX, _STEER, _AY, _YAW_RATE = (Measurement._fields.index(n) for n in ("t", "vx", "steer", "ay", "yaw_rate"))
_E_RATE, _E, _KAPPA, _S = (Measurement._fields.index(n) for n in ("lateral_error_rate", "lateral_error", "curvature", "s"))


def compiled_compute(obs, beta, state, params, tab, tay, diag):
    """:func:`sample_step` on the simulator's observation vector; writes the diagnostics into
    ``diag`` and returns the command. Compiled by the simulator."""
    cmd, sigma, s, integral, u_ff, u, sat, k_us, share, delay = sample_step(params, tab, tay, state, obs[_T], obs[_VX], obs[_STEER], obs[_AY], obs[_YAW_RATE],
                                                             obs[_E_RATE], obs[_E], obs[_KAPPA], beta, obs[_S])
    diag[0], diag[1], diag[2], diag[3], diag[4], diag[5], diag[6], diag[7], diag[8] = sigma, s, integral, u_ff, u, sat, k_us, share, delay
    return cmd


_SAMPLE_STEP: list[Any] = []  # sample_step compiled, once per process (numba's disk cache makes it a load)


def _compiled_sample_step():
    if not _SAMPLE_STEP:
        from pathfollow.jit import compiled  # numba: loaded at the first reset, not at import

        _SAMPLE_STEP.append(compiled(sample_step))
    return _SAMPLE_STEP[0]


class SuperTwistingRateController(Controller):
    name = "sta-rate"
    params_type = SuperTwistingRateParams
    description = "super-twisting on sigma = s_dot + c*s with the steer rate as control (eq. 14 inside the design): never clipped by the actuator"
    diagnostic_names = ("sigma", "sliding_variable", "integral_term", "feedforward", "steer_rate", "saturated", "understeer_gradient",
                        "steering_lag_share", "measurement_delay")
    diagnostic_units = {"sigma": "m/s^2", "integral_term": "rad/s", "feedforward": "rad/s", "steer_rate": "rad/s",
                        "understeer_gradient": "rad*s^2/m", "steering_lag_share": "1", "measurement_delay": "s"}
    needs_beta = True

    def _clearance(self, path, vehicle) -> tuple:
        """(rows, shares, sideslip, relaxed) of the reference's clearance (clearance.reference_clearance)."""
        p = self.params
        if not p.reference_clearance or path.obstacles is None:
            return None, (1.0,), None, ()
        return reference_clearance(path, vehicle, p.gain_ratio_max / p.gain_ratio_min, p.reference_sideslip)

    def reset(self, context) -> None:
        super().reset(context)
        v = context.vehicle
        p = self.params
        coef = dm.coefficients(v)
        g = dm.steer_gain(coef)
        dt = float(context.control_dt)
        law = (p.lam, p.c, p.k1, p.k2, dt * p.gain_ratio_max, p.min_speed, p.model_drift, p.feedforward_gain, p.preview_time)
        limits = (float(v.max_steer_angle), float(v.max_steer_rate) * p.rate_budget, dt)
        path = context.path
        speed = np.maximum(path.speed, p.min_speed)  # floored once, for J and the tables
        jerk = reference_plan.jerk_limit(speed, p.gain_ratio_min * g, float(v.wheelbase), float(dm.understeer_gradient(coef)), limits[1],
                                         p.reference_jerk_share)
        plan = reference_plan.plan_cached(path.curvature, speed, path.ds, path.closed, jerk, *self._clearance(path, v)) if p.feasible_reference else None
        self._ff_slope, self._ff_slope_ay = tables.path_tables(path, float(v.wheelbase), speed, plan)
        ff = (float(path.ds), float(path.length), 1.0 if path.closed else 0.0)
        # the estimator starts at the design model (Table I): K of eq. 8 and
        # D = Iz/L*(1/(mu Cf) + 1/(mu Cr)), the r_dot coefficient of the same relation
        wheelbase = float(v.wheelbase)
        self._k_design = float(dm.understeer_gradient(coef))
        d_design = coef.yaw_inertia / wheelbase * (1.0 / coef.axle_stiffness_front + 1.0 / coef.axle_stiffness_rear)
        p0 = ((p.estimator_prior_ratio * self._k_design) ** 2, (p.estimator_prior_ratio * d_design) ** 2)
        estimator = (dt / (p.estimator_filter_time + dt), 1.0 - dt / p.estimator_memory if p.estimator_memory > dt else 0.5,
                     p.estimator_min_ay, math.sqrt(9.81 * wheelbase), dt, wheelbase, self._k_design * p.understeer_ratio_max, *p0)
        filters = (blend_gain(dt, p.filter_time_ay), blend_gain(dt, p.filter_time_error))
        lag = (1.0 if p.lag_compensation else 0.0, 1.0 - dt / p.lag_memory if p.lag_memory > dt else 0.5, p.lag_min_step**2 * max(p.lag_memory / dt, 1.0),
               p.lag_share_min, p.lag_move_share_max * limits[1] * dt)
        delay_memory = max(p.delay_memory / dt, 1.0)
        latency = (1.0 if p.latency_compensation else 0.0, float(min(round(p.latency / dt), latency_slots.N_DELAY_MAX)), 1.0 - 1.0 / delay_memory,
                   p.lag_min_step**2 * delay_memory, p.delay_switch_ratio, p.prediction_gain_ratio,
                   0.5 * float(v.friction) * 9.81, p.gain_ratio_min, p.gain_ratio_max, (g * p.lag_min_step) ** 2 * delay_memory, p.horizon_per_delay, float(v.max_steer_rate) * dt, 1.0 if p.low_speed_horizon else 0.0)
        k_max = self._k_design * (p.understeer_ratio_max if p.understeer_estimation else 1.0)  # the largest K the feed-forward may use
        preview = preview_plan.preview_constants(p.rate_feasible_preview, self._ff_slope_ay, len(self._ff_slope), k_max, limits[0], limits[1] * dt)
        packed = (*law, *coef, g, g * wheelbase, *limits, *ff, self._k_design, 1.0 if p.understeer_estimation else 0.0, *estimator, *filters, *lag,
                  *latency, *preview, 1.0 if p.horizon_curvature else 0.0, 1.0 if p.feasible_reference else 0.0, 1.0 if p.low_speed_drift else 0.0)
        assert len(packed) == N_PACKED
        self._packed = np.array(packed, dtype=float)
        self._state = np.zeros(N_STATE)
        self._state[S_EST + understeer.P11], self._state[S_EST + understeer.P22] = p0
        self._state[S_EST + understeer.K], self._state[S_EST + understeer.D] = self._k_design, d_design
        self._state[S_LAG + lag_slots.SHARE] = 1.0  # no lag until one is measured
        self._state[S_RATIO + ratio_slots.RATIO] = math.sqrt(p.gain_ratio_min * p.gain_ratio_max)
        self._state[S_HOLD] = -math.inf
        self._diag: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, self._k_design, 1.0, 0.0)
        _compiled_sample_step()

    def compute(self, m: Measurement) -> float:
        self.context  # raises RuntimeError before reset()
        # the compiled sample_step: the same code as the compiled loop's, a few us less per call
        step = _SAMPLE_STEP[0] if _SAMPLE_STEP else _compiled_sample_step()  # (a controller unpickled after reset)
        out = step(self._packed, self._ff_slope, self._ff_slope_ay, self._state, m.t, m.vx, m.steer, m.ay, m.yaw_rate,
                   m.lateral_error_rate, m.lateral_error, m.curvature, m.beta, m.s)
        self._diag = out[1:]
        return out[0]

    def compiled_unavailable(self) -> str | None:
        return None

    def compiled(self):
        """The law as arrays for the simulator's compiled loop (:func:`compiled_compute`)."""
        return CompiledLaw(compiled_compute, self._packed, self._state.copy(), (self._ff_slope, self._ff_slope_ay), self._sync_compiled)

    def _sync_compiled(self, state, diag) -> None:
        self._state[:] = state
        self._diag = tuple(float(d) for d in diag)

    def diagnostics(self) -> tuple[float, ...]:
        return self._diag
