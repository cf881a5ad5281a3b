"""Gain conditions of ``sta-rate`` (docs/paper-notes.md 5.9), evaluated over speed.

Closed loop on sigma (controllers/sta_rate/law.py): with b = g_true/g_nominal,

    sigma_dot = b*(-k1*|sigma|^(1/2)*sign(sigma) - w) + delta(t),   w_dot = k2*sign(sigma),

delta = what the design model's phi and the eq. 8 feed-forward leave, |d delta/dt| <= L.
For b constant (quasi-static gain uncertainty, b in [Km, KM]) this is the unit-gain
super-twisting algorithm with gains (b*k1, b*k2). Conditions used (continuous time):

- Levant (1993), unit gain: b*k2 > L and (b*k1)^2 >= 4 L (b*k2 + L)/(b*k2 - L);
- Moreno & Osorio (2012), quadratic Lyapunov function: b*k2 > L + 2 L^2/(b*k1)^2.

Both are monotone in b, so the worst case is b = Km. Sampling (ZOH, T) is covered by
an explicit margin: the conditions are checked at L*(1 + sampling_margin); the implicit
step (prediction horizon KM*T) has the small-signal factor 1 - b/KM, so it does not
overshoot for b <= KM and stays stable for b < 2*KM. Seeber & Andritsch (Automatica 173,
2025, 112027) prove for their proper implicit discretization conditions "similarly simple
as the continuous ones" and the best worst-case accuracy |sigma| <= L*T^2; our margin
stands in for their exact discrete-time condition, which we do not restate.

Rate and angle budget, per speed (c-class preset, 0.7*mu*g of lateral demand, curvature
at most half the kinematic limit tan(max_steer_angle)/L, i.e. R >= 16 m):
- angle: eq. 8 steer at 0.7*mu*g (design model) must be below max_steer_angle;
- rate: the feed-forward rate of a clothoid that builds 0.7*mu*g in 1 s, plus the
  integral's share Km*g*U_sta >= D, must fit max_steer_rate*rate_budget;
- implicit step at the car's transient gain: the nominal gain fades to V^2/L at walking pace,
  the front axle's response to a steer step does not (up to KM*g unfaded), so one step's
  small-signal factor is 1 - 1/(fade*stretch); it must stay >= -1 (stretch = max(1, 1/(2*fade)) with
  ``low_speed_horizon``, 1 without: -6.5 at 10 km/h, the low-speed steer limit cycle);
- cascade: on sigma = 0, e_ddd = -lambda*c*(lambda + c)*e near e = 0, so an offset e0
  needs a steer rate of about lambda*c*(lambda + c)*e0/(Km*g): the largest offset
  that fits the rate budget is reported (the reason lambda, c stay small).

Latency (``latency_compensation``, paper-notes 5.9 "Latency"): the reading is rolled forward over
the d commands in flight with the design model scaled by b_hat, and the implicit horizon grows to
KM*T*(1 + h*d). The small-signal sigma loop is then an integrator sigma_{k+1} = sigma_k + T*b*u_f,k
through an unmodelled first-order tyre lag tau_p (u_f), read d periods late, with
u_k = -(sigma_{k-d} + b_hat*T*sum_{j=1..d} u_{k-j})/H. Its spectral radius must stay below 1 for
every b in [Km, KM], tau_p in {0, 15, 30} ms and b_hat both at the band's centre sqrt(Km*KM) (the
start) and equal to b (the estimate converged), d = 0..3 (0-30 ms); speed-free (g cancels).

Rate-feasible preview (``rate_feasible_preview``, paper-notes 5.10): the receding plan is the plan of the
whole path, exactly, when its horizon reaches the steer range over the law's rate (samples further away
cannot touch either envelope); for any path within the angle limit that range is at most 2A, so the
condition is 2A/(r*T) <= N_PLAN_MAX; reported with the horizon in metres per speed.

Feasible reference (``feasible_reference``, paper-notes 5.12): J(V) = share*R*min(Km*g, V^2/(L + K*V^2)), so eq. 8's
steer rate along the reference is at most share*R at every speed (:func:`reference_report`).
"""

from __future__ import annotations

import math
from typing import Any

from pathfollow.models import design_model as dm
from pathfollow.params.vehicle import C_CLASS, VehicleParams

G = 9.80665
SPEEDS_KMH = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0, 110.0, 120.0, 130.0)
LATERAL_DEMAND = 0.7  # share of mu*g the conditions assume
CLOTHOID_BUILD_S = 1.0
CURVATURE_SHARE = 0.5  # of the kinematic curvature limit tan(max_steer_angle)/L


def levant_tolerated(k1: float, k2: float) -> float:
    """Largest L with k2 > L and k1^2 >= 4 L (k2 + L)/(k2 - L) (bisection; 0 if none)."""
    if k1 <= 0.0 or k2 <= 0.0:
        return 0.0
    lo, hi = 0.0, k2
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if k2 > mid and k1 * k1 >= 4.0 * mid * (k2 + mid) / (k2 - mid):
            lo = mid
        else:
            hi = mid
    return lo


def moreno_osorio_tolerated(k1: float, k2: float) -> float:
    """Largest L with k2 > L + 2 L^2/k1^2: the positive root of 2 L^2/k1^2 + L - k2 = 0."""
    if k1 <= 0.0 or k2 <= 0.0:
        return 0.0
    a = 2.0 / (k1 * k1)
    return (-1.0 + math.sqrt(1.0 + 4.0 * a * k2)) / (2.0 * a)


def latency_loop_radius(b: float, b_hat: float, d: int, h: float, tau: float, dt: float, km_max: float) -> float:
    """Spectral radius of the small-signal sigma loop under a d-period delay (module docstring)."""
    import numpy as np

    a = 1.0 - math.exp(-dt / tau) if tau > 0.0 else 1.0
    horizon = km_max * dt * (1.0 + h * d)
    n = d + 2 + d  # sigma_k..sigma_{k-d}, u_f, u_{k-1}..u_{k-d}
    u = np.zeros(n)
    u[d] = -1.0 / horizon
    u[d + 2:] = -b_hat * dt / horizon
    m = np.zeros((n, n))
    m[d + 1] = a * u
    m[d + 1, d + 1] += 1.0 - a
    m[0] = dt * b * m[d + 1]
    m[0, 0] += 1.0
    for i in range(1, d + 1):
        m[i, i - 1] = 1.0
    if d > 0:
        m[d + 2] = u
        for j in range(1, d):
            m[d + 2 + j, d + 1 + j] = 1.0
    return float(max(abs(np.linalg.eigvals(m))))


def latency_report(p, control_dt: float) -> dict[str, Any]:
    """Worst spectral radius per delay of the latency-compensated loop (module docstring)."""
    km, kmax = p.gain_ratio_min, p.gain_ratio_max
    bs = [km + (kmax - km) * i / 10.0 for i in range(11)]
    centre = math.sqrt(km * kmax)
    rows = []
    for d in range(4):
        worst = max(latency_loop_radius(b, bh, d, p.horizon_per_delay, tau, control_dt, kmax)
                    for b in bs for bh in (centre, b) for tau in (0.0, 0.015, 0.03))
        uncompensated = max(latency_loop_radius(b, 0.0, d, 0.0, tau, control_dt, kmax) for b in bs for tau in (0.0, 0.015, 0.03))
        rows.append({"delay_s": d * control_dt, "worst_radius": worst, "worst_radius_without_roll_forward": uncompensated, "stable": bool(worst < 1.0)})
    return {
        "statement": "max |eig| < 1 over b in [Km, KM], tau_p in {0, 15, 30} ms, b_hat in {sqrt(Km*KM), b}, horizon KM*T*(1 + h*d)",
        "compensated": bool(p.latency_compensation),
        "horizon_per_delay": p.horizon_per_delay,
        "rows": rows,
        "satisfied": bool(p.latency_compensation and all(r["stable"] for r in rows)),
    }


def _speed_row(v_kmh: float, p, coef, vehicle: VehicleParams, k1e: float, k2e: float) -> dict[str, Any]:
    v = max(v_kmh / 3.6, p.min_speed)
    g_nom = dm.steer_gain(coef)
    fade = v * v / (v * v + g_nom * vehicle.wheelbase)
    g = g_nom * fade
    # friction bounds the demand at speed, road geometry at walking pace (half the kinematic authority)
    kappa = min(LATERAL_DEMAND * vehicle.friction * G / (v * v), CURVATURE_SHARE * math.tan(vehicle.max_steer_angle) / vehicle.wheelbase)
    steer_ss = dm.steady_state(coef, v, kappa)[2]
    rate = vehicle.max_steer_rate * p.rate_budget
    ff_rate = abs(p.feedforward_gain * steer_ss / CLOTHOID_BUILD_S)
    rate_left = rate - ff_rate
    cascade = p.lam * p.c * (p.lam + p.c)
    # the implicit step against the car's transient (unfaded, front-axle) gain, up to KM*g_nominal: its
    # small-signal factor 1 - (KM/fade)/(KM*stretch) must stay >= -1 (stretch: the low-speed horizon)
    stretch = max(1.0, 0.5 / fade) if getattr(p, "low_speed_horizon", False) else 1.0
    factor = 1.0 - 1.0 / (fade * stretch)
    return {
        "speed_kmh": v_kmh,
        "demand_curvature_1pm": kappa,
        "nominal_steer_gain_mps2_per_rad": g,
        "steady_steer_at_demand_rad": steer_ss,
        "angle_ok": bool(abs(steer_ss) < vehicle.max_steer_angle),
        "feedforward_rate_radps": ff_rate,
        "rate_left_for_feedback_radps": rate_left,
        "rate_ok": bool(rate_left > 0.0),
        # the integral can cancel a perturbation of sigma_dot up to Km*g*(rate left)
        "perturbation_magnitude_tolerated_mps3": max(rate_left, 0.0) * p.gain_ratio_min * g,
        "max_offset_within_rate_budget_m": max(rate_left, 0.0) * p.gain_ratio_min * g / cascade,
        "implicit_step_horizon_s": p.gain_ratio_max * 0.01 * stretch,
        "implicit_step_worst_factor": factor,
        "implicit_step_stable": bool(factor >= -1.0 - 1e-12),
        "verdict": bool(abs(steer_ss) < vehicle.max_steer_angle and rate_left > 0.0 and factor >= -1.0 - 1e-12),
    }


def preview_report(p, vehicle: VehicleParams, control_dt: float, speeds_kmh) -> dict[str, Any]:
    """The preview plan's exactness condition (module docstring) and its reach per speed."""
    from pathfollow.controllers.sta_rate.preview import N_PLAN_MAX

    rate = vehicle.max_steer_rate * p.rate_budget
    reach_s = 2.0 * vehicle.max_steer_angle / rate
    return {
        "statement": "2*max_steer_angle/(rate) <= N_PLAN_MAX*T: the receding plan equals the whole path's best sup-norm rate-feasible plan",
        "enabled": bool(p.rate_feasible_preview),
        "reach_needed_s": reach_s,
        "horizon_cap_s": N_PLAN_MAX * control_dt,
        "reach_m_by_speed": {f"{s:g}": reach_s * s / 3.6 for s in speeds_kmh},
        "satisfied": bool(reach_s <= N_PLAN_MAX * control_dt + 1e-12),
    }


def reference_report(p, vehicle: VehicleParams, speeds_kmh) -> dict[str, Any]:
    """The feasible reference's limit per speed (controllers/sta_rate/reference_plan.py): J(V) = share*R*min(Km*g,
    V^2/(L + K*V^2)), so that eq. 8's steer rate along the reference, (L + K*V^2)*J/V^2, is at most share*R; the
    transient limit Km*g*R binds above V^2 = Km*g*L/(1 - Km*g*K) (every speed if Km*g*K >= 1)."""
    from pathfollow.controllers.sta_rate.reference_plan import jerk_limit

    coef = dm.coefficients(vehicle)
    g, k_us, wheelbase = dm.steer_gain(coef), dm.understeer_gradient(coef), float(vehicle.wheelbase)
    rate = vehicle.max_steer_rate * p.rate_budget
    km_g = p.gain_ratio_min * g
    rows = []
    for s in speeds_kmh:
        v2 = (s / 3.6) ** 2
        jerk = float(jerk_limit(s / 3.6, km_g, wheelbase, k_us, rate, p.reference_jerk_share))
        rows.append({"speed_kmh": s, "jerk_limit_mps3": jerk, "feedforward_rate_share": (wheelbase + k_us * v2) * jerk / v2 / rate,
                     "binding": "front axle" if km_g <= v2 / (wheelbase + k_us * v2) else "eq. 8 steady steer"})
    crossover = km_g * wheelbase / (1.0 - km_g * k_us) if km_g * k_us < 1.0 else 0.0
    return {
        "statement": "J(V) = share*R*min(Km*g, V^2/(L + K*V^2)): eq. 8's steer rate along the reference is at most share*R; within R when share <= 1",
        "enabled": bool(p.feasible_reference), "front_axle_limit_from_kmh": 3.6 * crossover**0.5, "rows": rows,
        "satisfied": bool(p.reference_jerk_share <= 1.0 + 1e-12),
        "clearance": clearance_report(p),
    }


def clearance_report(p) -> dict[str, Any]:
    """The reference's clearance (controllers/sta_rate/clearance.py): where the path's obstacles cannot be cleared
    within J, J x share for the least share that clears them; the car then needs a gain ratio b >= share*Km for
    eq. 8's steer rate along the reference to stay within R. Stated, not part of the verdict (a fallback)."""
    from pathfollow.controllers.sta_rate.reference_plan import escalation

    shares = escalation(p.gain_ratio_max / p.gain_ratio_min)
    return {
        "statement": "the reference keeps the path's own smallest clearance to its obstacles; where J cannot, J x share "
                     "for the least share that can (else no clearance): within R for a car whose gain ratio b >= share*Km",
        "enabled": bool(p.feasible_reference and p.reference_clearance), "shares": list(shares),
        "gain_ratio_needed": [share * p.gain_ratio_min for share in shares],
        "body_sideslip": bool(p.feasible_reference and p.reference_clearance and p.reference_sideslip),
        "sideslip_statement": "the rows turn the body by its sideslip along the reference (the design model's rear axle driven by "
                              "the reference's a_y); at each share the clearances c/1.5^k (k = 1..3) and 0 are tried before "
                              "the next share",
    }


def sta_rate_report(params=None, vehicle: VehicleParams = C_CLASS, control_dt: float = 0.01, speeds_kmh=SPEEDS_KMH) -> dict[str, Any]:
    """The sta-rate section of ``pathfollow gains`` (JSON-serialisable)."""
    from pathfollow.controllers.sta_rate.law import SuperTwistingRateParams

    p = SuperTwistingRateParams() if params is None else params
    coef = dm.coefficients(vehicle)
    km, kmax = p.gain_ratio_min, p.gain_ratio_max
    k1e, k2e = km * p.k1, km * p.k2  # worst case b = Km
    l_design = p.perturbation_slope * (1.0 + p.sampling_margin)
    lev = levant_tolerated(k1e, k2e)
    mo = moreno_osorio_tolerated(k1e, k2e)
    rows = [_speed_row(s, p, coef, vehicle, k1e, k2e) for s in speeds_kmh]
    levant_ok = lev > l_design
    return {
        "params": p.to_dict(),
        "closed_loop": "sigma_dot = b*(-k1|sigma|^0.5 sign(sigma) - w) + delta, w_dot = k2 sign(sigma), b in [Km, KM], |d delta/dt| <= L",
        "worst_gain_ratio": km,
        "effective_gains_at_worst": {"k1": k1e, "k2": k2e},
        "design_perturbation_slope": {"L": p.perturbation_slope, "sampling_margin": p.sampling_margin, "L_checked": l_design},
        "levant": {
            "statement": "b*k2 > L and (b*k1)^2 >= 4 L (b*k2 + L)/(b*k2 - L), at b = Km",
            "L_tolerated": lev,
            "L_tolerated_with_margin": lev / (1.0 + p.sampling_margin),
            "satisfied": bool(levant_ok),
        },
        "moreno_osorio": {
            "statement": "b*k2 > L + 2 L^2/(b*k1)^2, at b = Km",
            "L_tolerated": mo,
            "L_tolerated_with_margin": mo / (1.0 + p.sampling_margin),
            "satisfied": bool(mo > l_design),
        },
        "implicit_step": {
            "horizon_s": kmax * control_dt,
            "small_signal_factor_range": [1.0 - kmax / kmax, 1.0 - km / kmax],
            "stable_for_gain_ratio_below": 2.0 * kmax,
            "accuracy_bound_sigma": l_design * control_dt**2,
        },
        "budget_assumptions": {
            "lateral_demand_g_share_of_mu": LATERAL_DEMAND,
            "clothoid_build_time_s": CLOTHOID_BUILD_S,
            "curvature_share_of_kinematic_limit": CURVATURE_SHARE,
            "max_steer_rate_radps": vehicle.max_steer_rate * p.rate_budget,
            "max_steer_angle_rad": vehicle.max_steer_angle,
        },
        "latency": latency_report(p, control_dt),
        "preview": preview_report(p, vehicle, control_dt, speeds_kmh),
        "reference": reference_report(p, vehicle, speeds_kmh),
        "speeds": rows,
        "all_speeds_within_budget": all(r["verdict"] for r in rows),
        "verdict": bool(levant_ok and all(r["verdict"] for r in rows) and (not p.latency_compensation or latency_report(p, control_dt)["satisfied"])
                        and (not p.rate_feasible_preview or preview_report(p, vehicle, control_dt, speeds_kmh)["satisfied"])
                        and (not p.feasible_reference or reference_report(p, vehicle, speeds_kmh)["satisfied"])),
        "references": [
            "A. Levant, Sliding order and sliding accuracy in sliding mode control, Int. J. Control 58(6), 1993",
            "J. A. Moreno, M. Osorio, Strict Lyapunov functions for the super-twisting algorithm, IEEE TAC 57(4), 2012",
            "R. Seeber, B. Andritsch, Proper implicit discretization of the super-twisting controller - without and with actuator saturation, Automatica 173, 2025, 112027",
            "B. Brogliato, A. Polyakov, D. Efimov, The implicit discretization of the super-twisting sliding-mode control algorithm, IEEE TAC 65(8), 2020",
            "O. J. M. Smith, Closer control of loops with dead time, Chem. Eng. Prog. 53(5), 1957 (the roll-forward)",
        ],
    }


def format_sta_rate_report(r: dict[str, Any]) -> str:
    p = r["params"]
    lv, mo, d = r["levant"], r["moreno_osorio"], r["design_perturbation_slope"]
    lines = [
        "sta-rate gain conditions (super-twisting on sigma = s_dot + c*s, steer rate as control)",
        f"  gains: lam={p['lam']:g} c={p['c']:g} k1={p['k1']:g} k2={p['k2']:g}  gain ratio b in [{p['gain_ratio_min']:g}, {p['gain_ratio_max']:g}]",
        f"  {r['closed_loop']}",
        f"  design L = {d['L']:g} m/s^4, checked at L*(1+{d['sampling_margin']:g}) = {d['L_checked']:g}",
        f"Levant ({lv['statement']}): tolerates L < {lv['L_tolerated']:.4g} ({lv['L_tolerated_with_margin']:.4g} with the margin) -> {'SATISFIED' if lv['satisfied'] else 'NOT satisfied'}",
        f"Moreno-Osorio ({mo['statement']}): tolerates L < {mo['L_tolerated']:.4g} ({mo['L_tolerated_with_margin']:.4g} with the margin) -> {'SATISFIED' if mo['satisfied'] else 'NOT satisfied'}",
        f"Implicit step: horizon {r['implicit_step']['horizon_s']:.3g} s, stable for b < {r['implicit_step']['stable_for_gain_ratio_below']:g}, accuracy |sigma| ~ {r['implicit_step']['accuracy_bound_sigma']:.2g} m/s^2",
        f"Budget ({r['budget_assumptions']['lateral_demand_g_share_of_mu']:g} mu g, clothoid built in {r['budget_assumptions']['clothoid_build_time_s']:g} s; rate {math.degrees(r['budget_assumptions']['max_steer_rate_radps']):.1f} deg/s, angle {math.degrees(r['budget_assumptions']['max_steer_angle_rad']):.1f} deg):",
        "    km/h  steer_ss(deg)  ff_rate(deg/s)  rate_left(deg/s)  D_tol(m/s^3)  e0_max(m)  step(worst)  ok",
    ]
    for row in r["speeds"]:
        lines.append(
            f"  {row['speed_kmh']:6.0f}  {math.degrees(row['steady_steer_at_demand_rad']):12.2f}  {math.degrees(row['feedforward_rate_radps']):14.2f}"
            f"  {math.degrees(row['rate_left_for_feedback_radps']):16.2f}  {row['perturbation_magnitude_tolerated_mps3']:12.3g}  {row['max_offset_within_rate_budget_m']:9.3g}  {row['implicit_step_worst_factor']:11.2f}  {'yes' if row['verdict'] else 'NO'}"
        )
    lat = r["latency"]
    lines.append(f"Latency ({lat['statement']}; h = {lat['horizon_per_delay']:g}, compensation {'on' if lat['compensated'] else 'OFF'}):")
    for row in lat["rows"]:
        lines.append(f"  {row['delay_s'] * 1000:4.0f} ms  worst |eig| {row['worst_radius']:.3f}  (not rolled forward: {row['worst_radius_without_roll_forward']:.3f})  {'yes' if row['stable'] else 'NO'}")
    pv = r["preview"]
    lines.append(f"Rate-feasible preview ({'on' if pv['enabled'] else 'off'}): exact for any path when 2A/R = {pv['reach_needed_s']:.3g} s <= the horizon cap {pv['horizon_cap_s']:.3g} s"
                 f" -> {'yes' if pv['satisfied'] else 'NO'} (reach {min(pv['reach_m_by_speed'].values()):.3g}-{max(pv['reach_m_by_speed'].values()):.3g} m over the speeds)")
    ref = r["reference"]
    lines.append(f"Feasible reference ({'on' if ref['enabled'] else 'off'}): {ref['statement']} -> {'yes' if ref['satisfied'] else 'NO'}"
                 f" (J {min(x['jerk_limit_mps3'] for x in ref['rows']):.3g}-{max(x['jerk_limit_mps3'] for x in ref['rows']):.3g} m/s^3 over the speeds,"
                 f" the front axle's limit from {ref['front_axle_limit_from_kmh']:.3g} km/h)")
    cl = ref["clearance"]
    lines.append(f"Reference clearance ({'on' if cl['enabled'] else 'off'}): {cl['statement']}; shares "
                 + ", ".join(f"{x:g} (b >= {b:g})" for x, b in zip(cl["shares"], cl["gain_ratio_needed"])))
    lines.append(f"Body sideslip in the clearance ({'on' if cl['body_sideslip'] else 'off'}): {cl['sideslip_statement']}")
    lines.append(f"Verdict for the configured gains: {'HOLDS' if r['verdict'] else 'does NOT hold'} (conditions, latency loop, preview and budget over {r['speeds'][0]['speed_kmh']:g}-{r['speeds'][-1]['speed_kmh']:g} km/h)")
    return "\n".join(lines)
