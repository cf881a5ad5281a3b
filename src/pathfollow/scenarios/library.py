"""Simple scenarios: ``circle``, ``slalom``, ``straight``, ``corner`` and the MPC training path ``curvy``.

- circle: constant curvature 1/R at constant speed; one lap is a closed path,
  several laps an open path that winds over itself (projection searches a
  window around the last arc length, so it never jumps a lap).
- slalom: cones on a straight line ``cone_spacing_m`` apart, passed
  alternately on the right and left; the line is a C2 spline through points
  ``amplitude_m`` beside each cone, with straight lead-in and run-out.
- straight: a straight line.
- corner: a 90-degree (``angle_deg``) left corner of radius ``radius_m`` entered and left
  through clothoids of ``transition_m`` each (curvature linear in s, so the steer ramps),
  with a straight lead-in and run-out, at constant speed: the low-speed cells of
  ``pathfollow certify``. The clothoids turn the car by transition/R together, so the
  arc is angle*R - transition long (it must not be negative).
- curvy: a training path that is neither the handling course nor a lane
  change: curvature is a fixed sum of five sinusoids (wavelengths 150-700 m,
  phases drawn from a seeded generator, so random-looking but reproducible),
  sampled every 5 m as clothoid knots and scaled to a peak of
  ``max_curvature``; speed between 60 and 90 km/h from the same
  lateral/longitudinal-limit profile as the handling course.
"""

from __future__ import annotations

import math

import numpy as np

from pathfollow.errors import ValidationError
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.scenarios.base import Cones, Scenario, ScenarioBuilder, ScenarioParam
from pathfollow.scenarios.handling import speed_profile

VERSION = "1.0"


def build_circle(radius_m: float, speed_kmh: float, laps: int) -> Scenario:
    kappa = 1.0 / radius_m
    one_lap = 2.0 * math.pi * radius_m
    closed = laps == 1
    length = one_lap * laps
    # start at the bottom of a circle centred at (0, R), heading +x (left turn)
    path = ReferencePath.from_curvature(np.array([0.0, length]), np.array([kappa, kappa]), speed_kmh / 3.6, closed=closed, name="circle")
    params = {"radius_m": radius_m, "speed_kmh": speed_kmh, "laps": laps, "run_length_m": length, "lat_accel_mps2": (speed_kmh / 3.6) ** 2 * kappa}
    return Scenario("circle", VERSION, f"circle R = {radius_m:g} m at {speed_kmh:g} km/h, {laps} lap(s)", path, speed_kmh, params, closed)


def build_slalom(cone_spacing_m: float, n_cones: int, speed_kmh: float, amplitude_m: float, lead_in_m: float, run_out_m: float) -> Scenario:
    if amplitude_m >= 0.5 * cone_spacing_m:
        raise ValidationError("slalom.amplitude_m", amplitude_m, f"must be below half the cone spacing ({0.5 * cone_spacing_m} m)")
    cone_x = np.arange(n_cones) * cone_spacing_m
    # pass the first cone on its right (cone on the car's left), then alternate
    side_y = np.where(np.arange(n_cones) % 2 == 0, -amplitude_m, amplitude_m)
    wx = np.concatenate(([-lead_in_m, -0.5 * cone_spacing_m], cone_x, [cone_x[-1] + 0.5 * cone_spacing_m, cone_x[-1] + run_out_m]))
    wy = np.concatenate(([0.0, 0.0], side_y, [0.0, 0.0]))
    path = ReferencePath.from_waypoints(wx, wy, speed_kmh / 3.6, name="slalom")
    sides = np.where(side_y < 0.0, "left", "right")
    cones = Cones.from_lists(cone_x, np.zeros(n_cones), sides, np.arange(n_cones), np.arange(1, n_cones + 1))
    params = {"cone_spacing_m": cone_spacing_m, "n_cones": n_cones, "speed_kmh": speed_kmh, "amplitude_m": amplitude_m, "lead_in_m": lead_in_m, "run_out_m": run_out_m}
    return Scenario("slalom", VERSION, f"slalom, {n_cones} cones {cone_spacing_m:g} m apart at {speed_kmh:g} km/h", path, speed_kmh, params, False, cones)


def build_straight(length_m: float, speed_kmh: float) -> Scenario:
    path = ReferencePath.from_curvature(np.array([0.0, length_m]), np.zeros(2), speed_kmh / 3.6, name="straight")
    return Scenario("straight", VERSION, f"straight {length_m:g} m at {speed_kmh:g} km/h", path, speed_kmh, {"length_m": length_m, "speed_kmh": speed_kmh}, False)


def build_corner(radius_m: float, speed_kmh: float, transition_m: float, angle_deg: float, lead_in_m: float, run_out_m: float) -> Scenario:
    kappa = 1.0 / radius_m
    arc = math.radians(angle_deg) * radius_m - transition_m
    if arc < 0.0:
        raise ValidationError("corner.transition_m", transition_m, f"must be <= angle*radius ({math.radians(angle_deg) * radius_m:.3g} m): the two clothoids alone turn by transition/R")
    lengths = np.array([0.0, lead_in_m, transition_m, arc, transition_m, run_out_m])
    s = np.cumsum(lengths)
    k = np.array([0.0, 0.0, kappa, kappa, 0.0, 0.0])
    keep = np.r_[True, np.diff(s) > 0.0]  # a zero-length arc: the clothoids meet at the apex
    path = ReferencePath.from_curvature(s[keep], k[keep], speed_kmh / 3.6, name="corner")
    params = {"radius_m": radius_m, "speed_kmh": speed_kmh, "transition_m": transition_m, "angle_deg": angle_deg, "lead_in_m": lead_in_m,
              "run_out_m": run_out_m, "lat_accel_mps2": (speed_kmh / 3.6) ** 2 * kappa}
    return Scenario("corner", VERSION, f"{angle_deg:g} deg corner R = {radius_m:g} m with {transition_m:g} m clothoids at {speed_kmh:g} km/h", path, speed_kmh, params, False)


CURVY_WAVELENGTHS = (700.0, 430.0, 290.0, 210.0, 150.0)  # m
CURVY_KNOT_SPACING = 5.0  # m


def build_curvy(length_m: float, max_curvature: float, min_speed_kmh: float, max_speed_kmh: float, seed: int) -> Scenario:
    if min_speed_kmh > max_speed_kmh:
        raise ValidationError("curvy.min_speed_kmh", min_speed_kmh, f"must be <= max_speed_kmh ({max_speed_kmh})")
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0.0, 2.0 * math.pi, len(CURVY_WAVELENGTHS))
    weights = rng.uniform(0.5, 1.0, len(CURVY_WAVELENGTHS))
    n = int(math.ceil(length_m / CURVY_KNOT_SPACING))
    s = np.linspace(0.0, length_m, n + 1)
    kappa = sum(w * np.sin(2.0 * math.pi * s / lam + ph) for w, lam, ph in zip(weights, CURVY_WAVELENGTHS, phases))
    # start and end straight-ish: fade in/out over the first/last 100 m
    fade = np.clip(np.minimum(s, length_m - s) / 100.0, 0.0, 1.0)
    kappa = kappa * fade
    kappa *= max_curvature / np.max(np.abs(kappa))
    path = ReferencePath.from_curvature(s, kappa, None, name="curvy")
    # lateral limit so the tightest point is driven at min speed
    lat = (min_speed_kmh / 3.6) ** 2 * max_curvature
    v = speed_profile(path.curvature, path.ds, v_max=max_speed_kmh / 3.6, lat_accel=lat, accel=1.5, decel=2.0, closed=False)
    path = path.with_speed(v)
    params = {"length_m": length_m, "max_curvature": max_curvature, "min_speed_kmh": min_speed_kmh, "max_speed_kmh": max_speed_kmh, "seed": seed, "lat_accel_mps2": lat}
    return Scenario("curvy", VERSION, "deterministic random-looking training path for tuning (moderate curvature, 60-90 km/h)", path, float(np.mean(v)) * 3.6, params, False)


BUILDERS = {
    "circle": ScenarioBuilder("circle", VERSION, "constant-radius circle at constant speed (closed for one lap)", (
        ScenarioParam("radius_m", 50.0, "m", "circle radius", 2.0, 10000.0),
        ScenarioParam("speed_kmh", 40.0, "km/h", "constant speed", 1.0, 250.0),
        ScenarioParam("laps", 1, "-", "number of laps (1 = closed path, more = open path winding over itself)", 1, 100, integer=True),
    ), build_circle),
    "slalom": ScenarioBuilder("slalom", VERSION, "cones in a line passed alternately right and left", (
        ScenarioParam("cone_spacing_m", 18.0, "m", "distance between cones", 5.0, 100.0),
        ScenarioParam("n_cones", 8, "-", "number of cones", 2, 100, integer=True),
        ScenarioParam("speed_kmh", 40.0, "km/h", "constant speed", 1.0, 250.0),
        ScenarioParam("amplitude_m", 1.0, "m", "lateral distance of the line from each cone", 0.1, 10.0),
        ScenarioParam("lead_in_m", 40.0, "m", "straight before the first cone", 10.0, 1000.0),
        ScenarioParam("run_out_m", 40.0, "m", "straight after the last cone", 10.0, 1000.0),
    ), build_slalom),
    "straight": ScenarioBuilder("straight", VERSION, "straight line at constant speed", (
        ScenarioParam("length_m", 200.0, "m", "length", 1.0, 100000.0),
        ScenarioParam("speed_kmh", 80.0, "km/h", "constant speed", 1.0, 250.0),
    ), build_straight),
    "corner": ScenarioBuilder("corner", VERSION, "a left corner (default 90 deg) entered and left through clothoids, at constant speed", (
        ScenarioParam("radius_m", 10.0, "m", "radius of the constant-curvature arc", 2.0, 10000.0),
        ScenarioParam("speed_kmh", 20.0, "km/h", "constant speed", 1.0, 250.0),
        ScenarioParam("transition_m", 10.0, "m", "length of each clothoid (curvature 0 -> 1/R and back; > 0: a step in curvature is a step in steer)", 1.0, 1000.0),
        ScenarioParam("angle_deg", 90.0, "deg", "total turn of the path", 1.0, 180.0),
        ScenarioParam("lead_in_m", 30.0, "m", "straight before the corner", 1.0, 1000.0),
        ScenarioParam("run_out_m", 50.0, "m", "straight after the corner", 1.0, 1000.0),
    ), build_corner),
    "curvy": ScenarioBuilder("curvy", VERSION, "MPC training path: sum-of-sinusoids curvature, 60-90 km/h", (
        ScenarioParam("length_m", 3000.0, "m", "length", 500.0, 50000.0),
        ScenarioParam("max_curvature", 0.01, "1/m", "peak |curvature|", 0.0005, 0.05),
        ScenarioParam("min_speed_kmh", 60.0, "km/h", "speed at the peak curvature", 5.0, 200.0),
        ScenarioParam("max_speed_kmh", 90.0, "km/h", "speed limit", 5.0, 250.0),
        ScenarioParam("seed", 7, "-", "seed of the phases and weights", 0, 2**31 - 1, integer=True),
    ), build_curvy),
}
