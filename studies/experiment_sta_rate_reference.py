"""Experiment (issue 24, not part of the package): sta-rate on the deviation from a feasible reference.

What it prints, for sta-rate's 0.4.0 law, with ``feasible_reference`` alone (controllers/sta_rate/reference_plan.py;
docs/paper-notes.md 5.12) and as it is now (the default of 5.13: with the clearance and the horizon curvature),
dual-track tyre A, eq. 14, the `sto` observer, default gains otherwise:

- the training courses (the tuner's: curvy and slaloms, which have the lane-change-like curvature rates curvy
  lacks): verdict, max |e|, cones, share of the time at the rate limit;
- with ``--cells``, the diagnostic cells named in paper-notes 5.10-5.12 (ISO 3888-1 at 80 and 100 km/h,
  dlc-120, handling): for checking only, not for choosing;
- the reference's own peak offset from the path on each course (what the plan gives up before any tracking
  error), and the path's largest a_y rate V^3*|rho'| against J = Km*g*R.

Findings (2026-12-24, 2026-12-25): paper-notes 5.12, 5.13.

Run: PYTHONPATH=src python studies/experiment_sta_rate_reference.py [--cells] [--share 1.0] (about a minute)
"""

from __future__ import annotations

import argparse

import numpy as np

import pathfollow as pf
from pathfollow.controllers.sta_rate import reference_plan
from pathfollow.controllers.sta_rate.params import LAW_0_4_0, SuperTwistingRateParams
from pathfollow.experiments.case import resolve
from pathfollow.models import design_model as dm
from pathfollow.params.vehicle import C_CLASS

TRAINING = [("curvy", {}), ("slalom", {"speed_kmh": 40}), ("slalom", {"speed_kmh": 45}), ("slalom", {"speed_kmh": 50}),
            ("slalom", {"speed_kmh": 55}), ("slalom", {"speed_kmh": 60, "cone_spacing_m": 24}),
            ("slalom", {"speed_kmh": 80, "cone_spacing_m": 30}), ("slalom", {"speed_kmh": 100, "cone_spacing_m": 40})]
CELLS = [("iso3888-1", {"speed_kmh": 80}), ("iso3888-1", {"speed_kmh": 100}), ("dlc-120", {}), ("handling", {})]


def label(scenario: str, params: dict) -> str:
    return scenario + "".join(f" {k}={v:g}" for k, v in params.items())


def cell(result) -> str:
    m = result.metrics
    return f"{m['max_abs_lateral_error_m']:.3f} m, {m.get('cone_hits') or 0} cones, {100 * m['share_at_rate_limit']:.1f} % at R, {result.verdict}"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--cells", action="store_true", help="the diagnostic cells as well (checking only)")
    parser.add_argument("--share", type=float, default=1.0, help="reference_jerk_share (design rule: 1)")
    args = parser.parse_args()
    defaults = SuperTwistingRateParams()
    coef = dm.coefficients(C_CLASS)
    gain, k_us = defaults.gain_ratio_min * dm.steer_gain(coef), dm.understeer_gradient(coef)
    rate = C_CLASS.max_steer_rate * defaults.rate_budget
    print(f"J = {args.share:g} x R*min(Km*g, V^2/(L + K*V^2)), {args.share * gain * rate:.2f} m/s^3 above 33 km/h (the law's: reference_plan.jerk_limit)")
    for scenario, params in TRAINING + (CELLS if args.cells else []):
        case = pf.make_case(scenario, "sta-rate", reading="eq14", scenario_params=params or None)
        path = resolve(case).path
        speed = np.maximum(np.asarray(path.speed), defaults.min_speed)
        demand = float(np.max(np.abs(np.diff(speed**2 * np.asarray(path.curvature))) / path.ds * speed[:-1]))
        jerk = reference_plan.jerk_limit(speed, gain, C_CLASS.wheelbase, k_us, rate, args.share)
        _, offset, _ = reference_plan.plan(path.curvature, speed, float(path.ds), bool(path.closed), jerk)
        base = pf.run(scenario, "sta-rate", reading="eq14", scenario_params=params or None, gains=LAW_0_4_0)
        on = pf.run(scenario, "sta-rate", reading="eq14", scenario_params=params or None,
                    gains={**LAW_0_4_0, "feasible_reference": True, "reference_clearance": False, "reference_jerk_share": args.share})
        now = pf.run(scenario, "sta-rate", reading="eq14", scenario_params=params or None, gains={"reference_jerk_share": args.share})
        print(f"{label(scenario, params):32s} path asks {demand:6.1f} m/s^3 (J {float(np.min(jerk)):.2f}), reference leaves it by {np.max(np.abs(offset)):.3f} m")
        print(f"{'':32s} 0.4.0 law: {cell(base)}")
        print(f"{'':32s} reference: {cell(on)}")
        print(f"{'':32s} default (5.13: + clearance, horizon curvature): {cell(now)}")


if __name__ == "__main__":
    main()
