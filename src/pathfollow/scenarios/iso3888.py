"""ISO 3888 lane changes: ``iso3888-1``, ``iso3888-2`` and the paper's ``dlc-120``.

Track geometry (b = vehicle width, x along the track, y to the left, lane 1
centred on y = 0; the lane change goes to the left):

- ISO 3888-1:2018 (severe double lane change). Sections 1-6: 15, 30, 25, 25,
  15, 15 m. Lanes: section 1 width 1.1b+0.25, section 3 width 1.2b+0.25,
  sections 5 and 6 width 1.3b+0.25; sections 2 and 4 are the free
  transitions. Our reading of the 3.5 m "lane offset" of section 3: it is the
  lateral distance between the right-hand cone line of lane 1 and the
  right-hand cone line of lane 3 (same-side lines, as the standard's figure
  dimensions it); the right-hand line of the exit lane (sections 5-6) is the
  continuation of lane 1's right-hand line, the exit lane widening to the left.
  Centre shift 1 -> 3: 3.5 + (w3 - w1)/2 = 3.59 m for b = 1.80 m.
- ISO 3888-2:2011 (obstacle avoidance). Sections 1-5: 12, 13.5, 11, 12.5,
  12 m. Widths 1.1b+0.25, b+1 (section 3), 1.3b+0.25 but at least 3 m
  (section 5). The 1 m offset is the gap between lane 1's left-hand cone line
  and lane 3's right-hand cone line; lane 5's right-hand line continues lane
  1's. Centre shift 1 -> 3: w1/2 + 1 + w3/2 = 3.515 m for b = 1.80 m.
- ``dlc-120`` (:mod:`pathfollow.scenarios.dlc120`) builds on ISO 3888-1's lanes.

Cones stand on the lane lines at both ends of every lane section and evenly
in between (at most 5 m apart for 3888-1, 3 m for 3888-2: our choice; the
standards fix the lines, not the number of cones). The reference line is the
lane centres joined by curvature-continuous S-curves: in each transition
kappa ramps 0 -> k, holds, ramps k -> -k, holds, ramps -k -> 0 (equal thirds:
ramp, hold, ramp per half), k and the arc length solved so the curve spans the
section's exact x-length and lateral shift. A straight lead-in (default 60 m)
before section 1 and a run-out (default 60 m) after the last section let the
car settle at entry and finish the manoeuvre.

The lane-centre line (``reference="centre"``) asks for far more lateral
acceleration than any car's grip at the standards' speeds (figures in
docs/iso3888.md): the standards expect the driver to use the lane widths.
``reference="min-curvature"`` (the default in v1.1; ``"max-clearance"``, iso3888_clearance.py, is the default now) does that. The car's body is taken as a segment of width b centred on the
line and square to it (length ignored); its lateral extent is
b/2*cos(heading) <= b/2 either side, so keeping line +- b/2 inside every
lane's cone lines with ``margin_m`` to spare, from b/2 before each lane to
b/2*sin(heading_max) after it (a body end reaches b/2*|sin(heading)| ahead
or behind its line point; the LP bounds |y'| <= ``MINCURV_MAX_SLOPE``), keeps
the whole body inside. In
small-angle form kappa = y''(x), and with y'' piecewise linear on a grid of
<= 0.25 m (nodes on every lane end; y cubic, C2) the problem

    minimise t  s.t.  |w_i*y''_i| <= t,  lo_i <= y_i <= hi_i in the lanes,
                      y = y' = y'' = 0 at x = 0 (end of the straight lead-in),
                      y' = y'' = 0 at the end of the last lane (straight run-out)

is a linear program (y, y' exact integrals of y''). The weights
w_i = (1 + y'_i^2)^-1.5 turn y'' into the true curvature; they are updated
from the previous solution (sequential LP, ``MINCURV_PASSES`` passes). The pure
min-max solution is bang-bang (kappa reverses within one grid cell), so a
second LP keeps the peak within ``MINCURV_PEAK_SLACK`` (2 %) of that minimum
and minimises the peak curvature rate |dkappa/dx|. The line is then the
waypoint spline (C2, curvature continuous) through the solved y on the grid,
preceded and followed by the straights. Constraints carry a 1 mm guard on top
of the margin against the spline's and the grid's interpolation error.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


from pathfollow.cache import cached_floats
from pathfollow.errors import ValidationError
from pathfollow.params.vehicle import C_CLASS
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.scenarios.base import Cones, Scenario, ScenarioBuilder, ScenarioParam, SpeedRule
from pathfollow.scenarios.iso3888_mincurv import MINCURV_GRID, min_curvature_offsets  # noqa: F401 - the v1.1 line's LP, re-exported

VERSION = "1.2"  # iso3888-1/-2; 1.1: reference="min-curvature" line besides "centre"; 1.2: "max-clearance" (the car's footprint inside, new default)
ISO1_SECTIONS = (15.0, 30.0, 25.0, 25.0, 15.0, 15.0)  # m, ISO 3888-1:2018 sections 1-6
ISO1_OFFSET = 3.5  # m, right cone line of lane 1 to right cone line of lane 3
ISO2_SECTIONS = (12.0, 13.5, 11.0, 12.5, 12.0)  # m, ISO 3888-2:2011 sections 1-5
ISO2_OFFSET = 1.0  # m, left cone line of lane 1 to right cone line of lane 3
ISO2_MIN_EXIT_WIDTH = 3.0  # m
REFERENCES = ("max-clearance", "min-curvature", "centre")  # reference lines of iso3888-1/-2; the first is the default
GRAVITY = 9.80665  # m/s^2
FRONT_FROM_CG = C_CLASS.cg_to_front_axle + C_CLASS.front_overhang  # m, the c-class body's front edge ahead of the CG (as the cone check)
SPEED_TOLERANCE_KMH = 3.0  # km/h, the speed kept from entry to exit: what a released throttle loses on ISO 3888-2 at 80 km/h (paper-notes 6.2)


@dataclasses.dataclass(frozen=True)
class Lane:
    """One coned lane: ISO section numbers it spans, x range and lateral lines (m)."""

    sections: tuple[int, ...]
    x_start: float
    x_end: float
    right: float
    width: float

    @property
    def left(self) -> float:
        return self.right + self.width

    @property
    def centre(self) -> float:
        return self.right + 0.5 * self.width


def iso3888_1_lanes(b: float, transitions: tuple[float, float] = (30.0, 25.0)) -> list[Lane]:
    """Lanes of ISO 3888-1 for vehicle width b; ``transitions`` = lengths of sections 2 and 4."""
    l1, _, l3, _, l5, l6 = ISO1_SECTIONS
    w1, w3, w5 = 1.1 * b + 0.25, 1.2 * b + 0.25, 1.3 * b + 0.25
    x3 = l1 + transitions[0]
    x5 = x3 + l3 + transitions[1]
    return [Lane((1,), 0.0, l1, -0.5 * w1, w1), Lane((3,), x3, x3 + l3, -0.5 * w1 + ISO1_OFFSET, w3), Lane((5, 6), x5, x5 + l5 + l6, -0.5 * w1, w5)]


def iso3888_2_lanes(b: float) -> list[Lane]:
    l1, l2, l3, l4, l5 = ISO2_SECTIONS
    w1, w3, w5 = 1.1 * b + 0.25, b + 1.0, max(1.3 * b + 0.25, ISO2_MIN_EXIT_WIDTH)
    x3 = l1 + l2
    x5 = x3 + l3 + l4
    return [Lane((1,), 0.0, l1, -0.5 * w1, w1), Lane((3,), x3, x3 + l3, 0.5 * w1 + ISO2_OFFSET, w3), Lane((5,), x5, x5 + l5, -0.5 * w1, w5)]


def _s_curve_knots(k: float, arc: float) -> tuple[np.ndarray, np.ndarray]:
    r = arc / 6.0  # ramp = hold = r; the reversal ramp k -> -k takes 2r
    return np.array([0.0, r, 2 * r, 4 * r, 5 * r, 6 * r]), np.array([0.0, k, k, -k, -k, 0.0])


def _s_curve_end(k: float, arc: float, n: int = 3000) -> tuple[float, float]:
    s_k, k_k = _s_curve_knots(k, arc)
    s = np.linspace(0.0, arc, n + 1)
    kappa = np.interp(s, s_k, k_k)
    heading = np.concatenate(([0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * np.diff(s))))
    return float(np.trapezoid(np.cos(heading), s)), float(np.trapezoid(np.sin(heading), s))


def s_curve(shift: float, x_length: float) -> tuple[float, float]:
    """Peak curvature k (1/m) and arc length (m) of the S-curve shifting ``shift`` m over ``x_length`` m
    (solved once per input and remembered on disk: see :mod:`pathfollow.cache`)."""
    if shift == 0.0:
        return 0.0, x_length
    k, arc = cached_floats("s-curve", __file__, [shift, x_length], lambda: _solve_s_curve(shift, x_length))
    return k, arc


def _solve_s_curve(shift: float, x_length: float) -> tuple[float, float]:
    from scipy.optimize import fsolve  # scipy loads on first use: a cached run never needs it

    def residual(z):
        x, y = _s_curve_end(z[0], z[1])
        return [x - x_length, y - shift]

    # small-angle guess: y = k*arc^2*(5/36) for this profile
    z, _info, ok, msg = fsolve(residual, [shift * 36.0 / (5.0 * x_length**2), x_length], full_output=True, xtol=1e-13)
    if ok != 1:
        raise ValidationError("lane change", (shift, x_length), f"no S-curve found ({msg})")
    return float(z[0]), float(z[1])


def reference_knots(lanes: list[Lane], lead_in: float, run_out: float) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """Curvature knots of the lane-centre line and the peak |kappa| of each transition."""
    s, k, peaks = [0.0, lead_in + (lanes[0].x_end - lanes[0].x_start)], [0.0, 0.0], []
    for prev, nxt in zip(lanes[:-1], lanes[1:]):
        kk, arc = s_curve(nxt.centre - prev.centre, nxt.x_start - prev.x_end)
        peaks.append(abs(kk))
        s_k, k_k = _s_curve_knots(kk, arc)
        s.extend(s[-1] + s_k[1:])
        k.extend(k_k[1:])
        s.append(s[-1] + (nxt.x_end - nxt.x_start))
        k.append(0.0)
    s.append(s[-1] + run_out)
    k.append(0.0)
    return np.array(s), np.array(k), peaks


def lane_cones(lanes: list[Lane], max_spacing: float, section_bounds: dict[int, float] | None = None) -> Cones:
    """Cones on both lines of every lane, at both ends and evenly in between."""
    xs, ys, sides, gates, sections = [], [], [], [], []
    for gate, lane in enumerate(lanes):
        n = int(math.ceil((lane.x_end - lane.x_start) / max_spacing - 1e-9)) + 1
        for x in np.linspace(lane.x_start, lane.x_end, n):
            # a lane spanning two sections (3888-1 sections 5-6): label by x
            sec = lane.sections[-1] if (len(lane.sections) > 1 and section_bounds and x > section_bounds[lane.sections[0]] + 1e-9) else lane.sections[0]
            for side, y in (("left", lane.left), ("right", lane.right)):
                xs.append(float(x))
                ys.append(y)
                sides.append(side)
                gates.append(gate)
                sections.append(sec)
    return Cones.from_lists(xs, ys, sides, gates, sections)


def min_curvature_path(lanes: list[Lane], vehicle_width: float, margin: float, lead_in: float, run_out: float, speed: float, name: str) -> ReferencePath:
    """Straight lead-in, the min-curvature line over the lanes, straight run-out (waypoint spline)."""
    x, y = min_curvature_offsets(tuple(lanes), float(vehicle_width), float(margin))
    return _line_path(x, y, lead_in, run_out, speed, name)


def _line_path(x: np.ndarray, y: np.ndarray, lead_in: float, run_out: float, speed: float, name: str) -> ReferencePath:
    """The waypoint spline through a line's grid offsets, with the straight lead-in and run-out."""
    n_in = int(math.ceil(lead_in / MINCURV_GRID - 1e-9))
    n_out = int(math.ceil(run_out / MINCURV_GRID - 1e-9))
    x_in = np.linspace(-lead_in, 0.0, n_in + 1)[:-1]
    x_out = np.linspace(x[-1], x[-1] + run_out, n_out + 1)[1:]
    xs = np.concatenate([x_in, x, x_out])
    ys = np.concatenate([np.zeros(n_in), y, np.full(n_out, y[-1])])
    return ReferencePath.from_waypoints(xs, ys, speed, name=name)


def _build(name, description, lanes, section_lengths, speed_kmh, vehicle_width, lead_in, run_out, spacing, extra, reference=None, margin=None, version=VERSION,
           footprint=None, speed_tolerance_kmh=None):
    """``reference=None``: the lane-centre line with no reference keys in params (dlc-120, unchanged);
    ``footprint``: (length, front_from_cg, curvature_slack) of the max-clearance line;
    ``speed_tolerance_kmh``: the standard's speed rule on the course (None: none, dlc-120)."""
    v = speed_kmh / 3.6
    clearance = None
    if reference == "max-clearance":
        from pathfollow.scenarios import iso3888_clearance as mc

        length, front, slack, slack_max, share = footprint
        c_beta = mc.sideslip_gain(C_CLASS, v)
        budget = share * C_CLASS.friction * GRAVITY / (v * v)  # the curvature half the grip allows at this speed
        x, y, kept = mc.max_clearance_offsets(tuple(lanes), float(vehicle_width), float(length), float(front), float(c_beta), float(slack), float(budget), float(slack_max))
        path = _line_path(x, y, lead_in, run_out, v, name)
        mids = [0.5 * (ln.x_start + ln.x_end) for ln in lanes]
        peaks = [float(np.abs(path.curvature[(path.x >= a) & (path.x <= c)]).max()) for a, c in zip(mids[:-1], mids[1:])]
        peak_lat = v * v * float(np.abs(path.curvature).max())
        clearance = {"lp_clearance_m": kept, "lane_clearance_m": mc.lane_clearances(path, lanes, width=vehicle_width, length=length, front=front, c_beta=c_beta),
                     "sideslip_gain_rad_m": c_beta}
        description += (" on the max-clearance line (the car's footprint at its heading inside every lane; clearance to the cone lines "
                        + ", ".join(f"lane {'-'.join(map(str, ln.sections))} {100 * c:.1f} cm" for ln, c in zip(lanes, clearance["lane_clearance_m"])) + ")")
    elif reference in (None, "centre"):
        s_k, k_k, peaks = reference_knots(lanes, lead_in, run_out)
        path = ReferencePath.from_curvature(s_k, k_k, v, x0=-lead_in, y0=0.0, heading0=0.0, name=name)
        peak_lat = v * v * max(peaks)
    else:
        path = min_curvature_path(lanes, vehicle_width, margin, lead_in, run_out, v, name)
        mids = [0.5 * (ln.x_start + ln.x_end) for ln in lanes]
        peaks = [float(np.abs(path.curvature[(path.x >= a) & (path.x <= c)]).max()) for a, c in zip(mids[:-1], mids[1:])]
        peak_lat = v * v * float(np.abs(path.curvature).max())
    bounds = {}
    x = 0.0
    for i, length in enumerate(section_lengths, start=1):
        x += length
        bounds[i] = x
    cones = lane_cones(lanes, spacing, bounds)
    if speed_tolerance_kmh is not None:
        # the run counts as a test at speed_kmh only if it keeps that speed from the entry line to the exit line
        rule = SpeedRule(lanes[0].x_start, lanes[-1].x_end, v, speed_tolerance_kmh / 3.6, " ".join(description.split(" ")[:2]))
        cones = dataclasses.replace(cones, speed_rule=rule)
    params = {
        "speed_kmh": speed_kmh, "vehicle_width": vehicle_width, "lead_in_m": lead_in, "run_out_m": run_out,
        "section_lengths_m": tuple(float(v_) for v_ in section_lengths),
        "lanes": [{"sections": ln.sections, "x_start_m": ln.x_start, "x_end_m": ln.x_end, "width_m": ln.width, "right_m": ln.right, "left_m": ln.left, "centre_m": ln.centre} for ln in lanes],
        "transition_peak_curvature": peaks,
        "peak_lat_accel_mps2": peak_lat,
        **extra,
    }
    if reference is not None:
        params["reference"] = reference
        params["margin_m"] = margin
        if reference != "centre":
            params["transition_peak_curvature_between"] = "lane mid-points"
        if footprint is not None:
            params.update(dict(zip(("vehicle_length_m", "front_from_cg_m", "curvature_slack", "curvature_slack_max", "lat_accel_share"), footprint)))
        if clearance is not None:
            params.update(clearance)
    if cones.speed_rule is not None:
        params["speed_rule"] = {"entry_x_m": cones.speed_rule.entry_x, "exit_x_m": cones.speed_rule.exit_x, "tolerance_kmh": speed_tolerance_kmh,
                                "rule": "vx within the tolerance of speed_kmh while the CG is between the entry and exit lines"}
    return Scenario(name=name, version=version, description=description, path=path, default_speed_kmh=speed_kmh, params=params, closed=False, cones=cones)


def build_iso3888_1(speed_kmh: float, vehicle_width: float, lead_in_m: float, run_out_m: float, reference: str = REFERENCES[0], margin_m: float = 0.05,
                    vehicle_length_m: float = C_CLASS.length, front_from_cg_m: float = FRONT_FROM_CG, curvature_slack: float = 0.05, curvature_slack_max: float = 0.5, lat_accel_share: float = 0.5,
                    speed_tolerance_kmh: float = SPEED_TOLERANCE_KMH) -> Scenario:
    return _build("iso3888-1", "ISO 3888-1:2018 severe double lane change", iso3888_1_lanes(vehicle_width), ISO1_SECTIONS, speed_kmh, vehicle_width, lead_in_m, run_out_m, 5.0,
                  {"offset_m": ISO1_OFFSET, "offset_between": "right cone lines of lanes 1 and 3"}, reference, margin_m,
                  footprint=_footprint(reference, vehicle_length_m, front_from_cg_m, curvature_slack, curvature_slack_max, lat_accel_share), speed_tolerance_kmh=speed_tolerance_kmh)


def build_iso3888_2(speed_kmh: float, vehicle_width: float, lead_in_m: float, run_out_m: float, reference: str = REFERENCES[0], margin_m: float = 0.05,
                    vehicle_length_m: float = C_CLASS.length, front_from_cg_m: float = FRONT_FROM_CG, curvature_slack: float = 0.05, curvature_slack_max: float = 0.5, lat_accel_share: float = 0.5,
                    speed_tolerance_kmh: float = SPEED_TOLERANCE_KMH) -> Scenario:
    return _build("iso3888-2", "ISO 3888-2:2011 obstacle avoidance lane change", iso3888_2_lanes(vehicle_width), ISO2_SECTIONS, speed_kmh, vehicle_width, lead_in_m, run_out_m, 3.0,
                  {"offset_m": ISO2_OFFSET, "offset_between": "left cone line of lane 1 and right cone line of lane 3"}, reference, margin_m,
                  footprint=_footprint(reference, vehicle_length_m, front_from_cg_m, curvature_slack, curvature_slack_max, lat_accel_share), speed_tolerance_kmh=speed_tolerance_kmh)


def _footprint(reference: str, length: float, front: float, slack: float, slack_max: float, share: float) -> tuple[float, ...] | None:
    if reference != "max-clearance":
        return None
    if not 0.0 < front < length:
        raise ValidationError("front_from_cg_m", front, f"must lie between 0 and vehicle_length_m ({length:g} m): the CG is inside the body")
    if slack_max < slack:
        raise ValidationError("curvature_slack_max", slack_max, f"must be at least curvature_slack ({slack:g})")
    return length, front, slack, slack_max, share


@dataclasses.dataclass(frozen=True)
class ChoiceParam(ScenarioParam):
    """A parameter that takes one of a few strings (``default`` is the first choice)."""

    choices: tuple[str, ...] = ()

    def check(self, scenario: str, value):
        if not isinstance(value, str) or value not in self.choices:
            raise ValidationError(f"{scenario}.{self.name}", value, f"must be one of {', '.join(repr(c) for c in self.choices)}")
        return value


def _reference_params() -> tuple[ScenarioParam, ...]:
    return (
        ChoiceParam("reference", REFERENCES[0], "-", "reference line: 'max-clearance' (the car's footprint at its heading inside every lane with the most room "
                    "the curvature budget allows), 'min-curvature' (a b-wide segment square to the line, least peak curvature, v1.1) or 'centre' "
                    "(lane centres, v1.0)", choices=REFERENCES),
        ScenarioParam("margin_m", 0.05, "m", "min-curvature line: clearance kept between the car body (line +- b/2) and every cone line", 0.0, 0.5),
        ScenarioParam("vehicle_length_m", C_CLASS.length, "m", "max-clearance line: body length of the footprint (c-class car)", 1.0, 20.0),
        ScenarioParam("front_from_cg_m", FRONT_FROM_CG, "m", "max-clearance line: front bumper ahead of the CG (c-class: lf + front overhang)", 0.1, 15.0),
        ScenarioParam("curvature_slack", 0.05, "-", "max-clearance line: share by which its peak curvature may always exceed the least one (room bought with lateral acceleration)", 0.0, 1.0),
        ScenarioParam("curvature_slack_max", 0.5, "-", "max-clearance line: share by which its peak curvature may at most exceed the least one to buy room", 0.0, 2.0),
        ScenarioParam("lat_accel_share", 0.5, "-", "max-clearance line: room is bought with lateral acceleration up to this share of mu*g (nominal car), where that is more than curvature_slack gives", 0.0, 1.0),
        ScenarioParam("speed_tolerance_kmh", SPEED_TOLERANCE_KMH, "km/h", "the standard's speed rule: vx within this of speed_kmh from the entry line "
                      "to the exit line, else the run fails (speed) (docs/paper-notes.md 6.2)", 0.1, 50.0),
    )


def _common(speed: float) -> tuple[ScenarioParam, ...]:
    return (
        ScenarioParam("speed_kmh", speed, "km/h", "constant speed of the run", 1.0, 250.0),
        ScenarioParam("vehicle_width", 1.80, "m", "vehicle width b that sets the lane widths", 0.5, 3.0),
        ScenarioParam("lead_in_m", 60.0, "m", "straight before section 1", 1.0, 1000.0),
        ScenarioParam("run_out_m", 60.0, "m", "straight after the last section", 1.0, 1000.0),
    )


BUILDERS = {
    "iso3888-1": ScenarioBuilder("iso3888-1", VERSION, "ISO 3888-1:2018 severe double lane change, cones and a min-curvature (default) or lane-centre line", _common(80.0) + _reference_params(), build_iso3888_1),
    "iso3888-2": ScenarioBuilder("iso3888-2", VERSION, "ISO 3888-2:2011 obstacle avoidance, cones and a min-curvature (default) or lane-centre line", _common(80.0) + _reference_params(), build_iso3888_2),
}
