"""Parameters of ``sta-rate`` (:mod:`pathfollow.controllers.sta_rate.law`): every field typed, with its unit,
default and the design rule that sets it (docs/paper-notes.md 5.9)."""

from __future__ import annotations

import dataclasses

from pathfollow.errors import ValidationError
from pathfollow.params.base import Params, Tunable, boolean, in_range, non_negative, param, positive


@dataclasses.dataclass(frozen=True)
class SuperTwistingRateParams(Params):
    kind = "sta-rate"

    lam: float = param(1.2, "1/s", "slope lambda of s = e_dot + lambda*e (eq. 16): e decays as exp(-lambda t) on s = 0; keep lambda < c", positive)
    c: float = param(2.5, "1/s", "slope c of sigma = s_dot + c*s: s decays as exp(-c t) on sigma = 0; keep c below ~1/(3*(T + tyre lag)) = 8 1/s", positive)
    k1: float = param(3.0, "m^0.5/s^2", "super-twisting proportional gain on |sigma|^0.5 sign(sigma); rule: k1 >= k1_min of the Levant condition for the perturbation slope L (pathfollow gains)", non_negative)
    k2: float = param(2.0, "m/s^4", "super-twisting integral gain on int sign(sigma) dt; rule: Km*k2 > L, the slope of the perturbation of sigma_dot (pathfollow gains)", non_negative)
    gain_ratio_min: float = param(1.0, "-", "Km: lower bound of true/nominal steer gain b = g_true/g (design rule: the softest car expected; Table II tyres give 2.0-2.7)", positive)
    gain_ratio_max: float = param(3.0, "-", "KM: upper bound of b; the implicit prediction uses it so one period never overshoots (small-signal factor 1 - b/KM)", positive)
    preview_time: float = param(0.2, "s", "preview of the eq. 8 steer-rate feed-forward (covers the ZOH, tyre lag and the sigma/s cascade)", non_negative)
    feedforward_gain: float = param(1.0, "-", "scale on the eq. 8 steer-rate feed-forward (1 = design model as printed)", in_range(0.0, 2.0))
    model_drift: float = param(1.0, "-", "weight of the design model's sideslip/yaw drift in phi (0 = treat it as perturbation, 1 = eq. 1)", in_range(0.0, 1.0))
    rate_budget: float = param(1.0, "-", "share of max_steer_rate the law may use (1 = all of eq. 14's rate)", in_range(0.0, 1.0, low_open=True))
    min_speed: float = param(1.0, "m/s", "floor on V in the 1/V terms of eq. 1", positive)
    perturbation_slope: float = param(0.4, "m/s^4", "L: bound of |d/dt| of what phi and the feed-forward leave in sigma_dot (gain conditions only, pathfollow gains)", positive)
    sampling_margin: float = param(1.0, "-", "conditions are checked at L*(1 + margin): explicit margin for ZOH sampling and parasitic lags (gain conditions only)", non_negative)
    understeer_estimation: bool = param(False, "-", "feed forward eq. 8 with the understeer gradient K estimated online (recursive least squares on delta - L*r/V = K*a_y + D*r_dot, measured signals only); False: the design model's K as printed", boolean)
    estimator_memory: float = param(2.0, "s", "forgetting time T/(1 - lambda_f) of the estimator; rule: longer than one manoeuvre (a lane change, 2-3 s at most) so one transient cannot swing it, short against the run", positive)
    estimator_filter_time: float = param(0.05, "s", "time constant of the state-variable filter applied alike to delta - L*r/V, a_y and r (r_dot = its filtered derivative); rule: a few control periods (noise), below the yaw-mode time constant (~0.1-0.2 s)", positive)
    estimator_min_ay: float = param(1.0, "m/s^2", "excitation threshold: the estimator updates only while |filtered a_y| >= this; rule: >= 10 x the a_y noise (0.1 m/s^2) so noise cannot bias K", positive)
    estimator_prior_ratio: float = param(3.0, "-", "prior standard deviation of K and D as a multiple of the design values (initial covariance); rule: >= 1 (the plant may be several times off), larger converges faster", positive)
    understeer_ratio_max: float = param(1.5, "-", "upper clamp of K as a multiple of the design model's; lower clamp is 0 (neutral steer: production cars understeer)", positive)
    filter_time_ay: float = param(0.0, "s", "measurement filter (sta_rate/filter.py) on a_y: time constant of the blend with its one-period prediction (design steer gain x last rate); 0 = off; rule: <= 2 control periods, a_y's lag is a lag inside the sigma loop (0.05 s doubles max |e| on curvy)", non_negative)
    filter_time_error: float = param(0.0, "s", "measurement filter on e and e_dot (kinematic prediction, no lag on what it explains); 0 = off; rule: a few periods (0.05 s took a third off the noise-driven steer TV on curvy)", non_negative)
    lag_compensation: bool = param(True, "-", "measure the share phi of each commanded step the actuator reaches in one period (RLS, sta_rate/lag.py) and command the step / phi; phi = 1 (no lag) leaves the command untouched, bit for bit", boolean)
    lag_memory: float = param(0.5, "s", "forgetting time of the lag estimate; rule: several lag time constants, short against a manoeuvre", positive)
    lag_min_step: float = param(2e-4, "rad", "excitation: the estimate moves only while the mean |commanded step| over lag_memory exceeds this; rule: well above the steer's rounding, below R*T (4.4e-3 rad)", positive)
    lag_share_min: float = param(0.05, "-", "lowest phi (a stuck or very slow actuator is not amplified beyond 1/phi)", in_range(0.0, 1.0, low_open=True))
    lag_move_share_max: float = param(0.25, "-", "only samples whose measured steer move is at most this share of R*T enter the lag estimate (a lag moves the wheels slowly, a rate limit by its full rate); rule: below the rate share a rate fault may leave, above phi", in_range(0.0, 1.0, low_open=True))
    latency_compensation: bool = param(True, "-", "roll the reading forward over the commands in flight (sta_rate/latency.py: the law steps from the steer the wheels have now and sees sigma of now, a Smith-predictor step) by the measurement delay, `latency` or else estimated from the measured steer against the commands sent (sta_rate/delay.py); a delay of 0 leaves the law untouched, bit for bit; False: the previous law (the reading taken as the present)", boolean)
    latency: float = param(0.0, "s", "a known measurement latency (rounded to control periods, at most 10); 0: estimated online (the delay estimate)", in_range(0.0, 0.1))
    delay_memory: float = param(1.0, "s", "forgetting time of the delay estimate's least-squares fits; rule: several steer reversals (a lane change is 2-3 s), long against the delay itself", positive)
    delay_switch_ratio: float = param(0.5, "-", "a candidate delay replaces the estimate only when its residual is below this share of the current one (hysteresis where a steady ramp cannot tell delay from lag)", in_range(0.0, 1.0, low_open=True))
    prediction_gain_ratio: float = param(0.0, "-", "b of the roll-forward, the plant's steer gain over the design model's: the model's response to the steer in flight is scaled by it; 0: estimated online within [gain_ratio_min, gain_ratio_max] from sqrt(Km*KM) (sta_rate/gain_ratio.py)", non_negative)
    horizon_per_delay: float = param(0.5, "-", "h: with a delay of d periods rolled over, the implicit prediction's horizon is KM*T*(1 + h*d); rule: the roll-forward cannot see the tyres' own lag, and on an integrator loop with 0-30 ms of such lag and b in [Km, KM] h = 0.5 gives the smallest worst-case root up to 3 periods (0.90 against 0.96 for h = 0; paper-notes 5.9)", non_negative)
    low_speed_horizon: bool = param(True, "-", "below V0 = sqrt(g*L) (7.1 m/s) the implicit prediction's horizon is KM*T*(V^2 + g*L)/(2*V^2): the nominal gain fades to the kinematic V^2/L there, the car's transient (front-axle) gain does not, and with KM*T alone one period's small-signal factor 1 - b/(KM*fade) falls below -1 (the 5-7 Hz steer limit cycle at 10 km/h); with it, >= -1 at every speed; False: KM*T (the previous law)", boolean)
    low_speed_drift: bool = param(True, "-", "the design model's drift in phi faded by V^4/(V^4 + (g*L)^2) besides the law's fade: the command takes phi/g with g faded by V^2/(V^2 + g*L), so the drift faded once enters the command unfaded and grows as 1/V below V0 = sqrt(g*L); with it the drift leaves the command at walking pace (2 % of eq. 1's at 10 km/h) and stays within 1 % of it from 80 km/h (3 % at 60 km/h, 0.2 % at 120 km/h; paper-notes 5.16); False: the previous law", boolean)
    rate_feasible_preview: bool = param(False, "-", "feed-forward from the best sup-norm rate-feasible plan of eq. 8's steer over the path behind and ahead (sta_rate/preview.py: it turns early where eq. 8 needs more than the law's rate, equals eq. 8 where it does not, and sigma is taken from the plan's steer); off by default: it tracked worse on the training slaloms and the ISO 3888-1 cells (paper-notes 5.10); False: eq. 8's steer rate as it comes", boolean)
    horizon_curvature: bool = param(True, "-", "sigma's path curvature read at the point the car reaches over the implicit step's horizon H, s + V*H (sta_rate/horizon_path.py): the step drives sigma to zero H ahead, and the path's term over H is V^2*(rho(s + V*H) - rho(s)), so a curvature step is met as it arrives, not H late; constant curvature: no change; on by default (paper-notes 5.13); False: rho at the car (the 0.4.0 law)", boolean)
    feasible_reference: bool = param(True, "-", "the law on the deviation from a reference the rate-limited car can follow, planned at reset (sta_rate/reference_plan.py: where the path's V^2*rho changes faster than J = reference_jerk_share*Km*g*R, a QP along the path finds the reference curvature with |d(V^2 rho_f)/dt| <= J closest to the path in least squares; elsewhere the reference is the path, bit for bit); on by default (paper-notes 5.13); False: the path itself (the 0.4.0 law, with horizon_curvature=false)", boolean)
    reference_clearance: bool = param(True, "-", "with feasible_reference: the reference keeps the path's own smallest clearance to the points its car must clear (the path's obstacles, a course's cones: sta_rate/clearance.py), planned at the least of J x 1.5^k (up to gain_ratio_max/gain_ratio_min) that keeps it, else without it; inert on a path without obstacles; False: the reference of least offset alone", boolean)
    reference_sideslip: bool = param(True, "-", "with reference_clearance: the clearance rows turn the design car's body by its sideslip along the reference (the rear axle's response to the reference's a_y, sta_rate/body_sideslip.py), not by its course alone; False: the course alone (paper-notes 5.13)", boolean)
    reference_jerk_share: float = param(1.0, "-", "J of the feasible reference as a share of Km*g*R, the a_y rate the softest car of the gain band gives at the full steer rate (design rule: 1)", in_range(0.0, 3.0, low_open=True))

    # the law's slopes, gains, preview and feed-forward scale; the gain-condition-only and estimator fields are not searched
    search_space = (Tunable("lam", 0.3, 5.0, log=True), Tunable("c", 0.5, 8.0, log=True), Tunable("k1", 0.3, 30.0, log=True),
                    Tunable("k2", 0.1, 20.0, log=True), Tunable("preview_time", 0.0, 0.5), Tunable("feedforward_gain", 0.5, 1.5))

    def validate(self) -> None:
        if self.gain_ratio_max < self.gain_ratio_min:
            raise ValidationError("sta-rate.gain_ratio_max", self.gain_ratio_max, f"must be >= gain_ratio_min ({self.gain_ratio_min})")


#: the gains that give sta-rate's 0.4.0 law (before paper-notes 5.13): the path itself, its curvature at the car
LAW_0_4_0 = {"feasible_reference": False, "horizon_curvature": False}
