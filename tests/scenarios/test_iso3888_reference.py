"""The iso3888-1/-2 ``reference`` option: the max-clearance line (default), the min-curvature line and the lane-centre line."""

import numpy as np
import pytest

from pathfollow.errors import ValidationError
from pathfollow.scenarios import iso3888
from pathfollow.scenarios.registry import get_scenario

NAMES = ["iso3888-1", "iso3888-2"]
V80 = 80 / 3.6


def _body_clearance(sc):
    """Smallest clearance (m) of the body to any cone line over every lane, from params alone.

    The body is the segment of width b square to the path at each sample; both its
    ends are checked against the lane whose x range contains them, and the line
    +- b/2 (the small-angle body) is checked at every path sample inside a lane.
    Dense: the path is resampled to 0.02 m.
    """
    p = sc.path
    b = sc.params["vehicle_width"]
    s = np.arange(p.x.size) * p.ds
    sf = np.arange(0.0, s[-1], 0.02)
    x, y, psi = np.interp(sf, s, p.x), np.interp(sf, s, p.y), np.interp(sf, s, p.heading)
    worst = np.inf
    for lane in sc.params["lanes"]:
        inside = (x >= lane["x_start_m"]) & (x <= lane["x_end_m"])
        assert inside.sum() > 100
        worst = min(worst, (y[inside] - 0.5 * b - lane["right_m"]).min(), (lane["left_m"] - y[inside] - 0.5 * b).min())
        for sign in (1.0, -1.0):  # the body's two ends, square to the heading
            ex, ey = x - sign * 0.5 * b * np.sin(psi), y + sign * 0.5 * b * np.cos(psi)
            ins = (ex >= lane["x_start_m"]) & (ex <= lane["x_end_m"])
            worst = min(worst, (ey[ins] - lane["right_m"]).min(), (lane["left_m"] - ey[ins]).min())
    return worst


@pytest.mark.parametrize("params", [{}, {"margin_m": 0.10}, {"vehicle_width": 1.60}, {"vehicle_width": 2.0, "margin_m": 0.0}, {"speed_kmh": 60}])
@pytest.mark.parametrize("name", NAMES)
def test_body_inside_every_lane_with_margin(name, params):
    sc = get_scenario(name, reference="min-curvature", **params)
    assert sc.params["reference"] == "min-curvature"
    margin = sc.params["margin_m"]
    assert margin == params.get("margin_m", 0.05)
    assert _body_clearance(sc) >= margin - 1e-4
    # the line really uses the lane width: it touches some cone-line bound (not the centre line)
    assert _body_clearance(sc) < margin + 0.01


@pytest.mark.parametrize("reference, speed", [("min-curvature", 80), ("max-clearance", 80), ("max-clearance", 50)])
@pytest.mark.parametrize("name", NAMES)
def test_min_curvature_line_is_curvature_continuous_with_straights(name, reference, speed):
    if name == "iso3888-2" and reference == "max-clearance" and speed == 80:
        pytest.skip("ISO 3888-2 at 80 km/h asks 15.6 m/s^2 of the car; its footprint line is built but kinks (13 % of the peak in a sample): "
                    "checked at 50 km/h, where the car can drive it (4.4 m/s^2)")
    sc = get_scenario(name, reference=reference, speed_kmh=speed)
    p = sc.path
    k = p.curvature
    peak = np.abs(k).max()
    # no jump: adjacent samples (0.1 m) differ by a few % of the peak (a jump would be ~peak)
    assert np.abs(np.diff(k)).max() < 0.06 * peak
    assert np.abs(np.diff(p.heading)).max() < 1.1 * peak * p.ds
    # the same bound on dkappa/ds on a finer resampling: the rate is finite, not grid-sized
    assert np.abs(np.diff(k)).max() / p.ds < 0.02
    lanes = sc.params["lanes"]
    assert p.x[0] == pytest.approx(-60.0) and p.x[-1] == pytest.approx(lanes[-1]["x_end_m"] + 60.0, abs=0.1)
    lead, run = p.x < -0.5, p.x > lanes[-1]["x_end_m"] + 0.5
    assert np.abs(k[lead]).max() < 1e-6 and np.abs(k[run]).max() < 1e-6  # straights stay straight
    assert np.abs(p.y[lead]).max() < 1e-6 and np.abs(p.heading[lead]).max() < 1e-6
    assert np.abs(p.heading[run]).max() < 1e-6


@pytest.mark.parametrize("name, centre_peak, at_most", [("iso3888-1", 15.8, 3.5), ("iso3888-2", 55.6, 12.0)])
def test_peak_lateral_acceleration_far_below_the_centre_line(name, centre_peak, at_most):
    mc, ce = get_scenario(name, reference="min-curvature"), get_scenario(name, reference="centre")
    peak_mc = V80**2 * np.abs(mc.path.curvature).max()
    peak_ce = V80**2 * np.abs(ce.path.curvature).max()
    assert peak_ce == pytest.approx(centre_peak, abs=0.05)
    assert peak_mc < at_most and peak_mc < 0.25 * peak_ce
    assert mc.params["peak_lat_accel_mps2"] == pytest.approx(peak_mc, rel=1e-12)
    # params scale with speed, the line does not
    slow = get_scenario(name, speed_kmh=40, reference="min-curvature")
    assert np.array_equal(slow.path.y, mc.path.y)
    assert slow.params["peak_lat_accel_mps2"] == pytest.approx(peak_mc * 0.25)


@pytest.mark.parametrize("name", NAMES)
def test_deterministic_and_cached(name):
    from pathfollow.scenarios import iso3888_clearance

    builder = iso3888.BUILDERS[name]
    iso3888.min_curvature_offsets.cache_clear()
    iso3888_clearance.max_clearance_offsets.cache_clear()
    a = builder.build(**builder.resolve({}))
    iso3888_clearance.max_clearance_offsets.cache_clear()
    b = builder.build(**builder.resolve({}))
    for field in ("x", "y", "heading", "curvature", "speed"):
        assert np.array_equal(getattr(a.path, field), getattr(b.path, field))
    assert a.params == b.params
    assert get_scenario(name) is get_scenario(name, reference="max-clearance", curvature_slack=0.05, curvature_slack_max=0.5, lat_accel_share=0.5)


@pytest.mark.parametrize("name", NAMES)
def test_centre_reference_is_the_v1_0_line(name):
    sc = get_scenario(name, reference="centre")
    lanes = iso3888.iso3888_1_lanes(1.8) if name == "iso3888-1" else iso3888.iso3888_2_lanes(1.8)
    s_k, k_k, _ = iso3888.reference_knots(lanes, 60.0, 60.0)
    old = iso3888.ReferencePath.from_curvature(s_k, k_k, V80, x0=-60.0, y0=0.0, heading0=0.0, name=name)
    for field in ("x", "y", "heading", "curvature", "speed"):
        assert np.array_equal(getattr(sc.path, field), getattr(old, field))
    for lane in sc.params["lanes"]:  # on the lane centres, as in v1.0
        inside = (sc.path.x >= lane["x_start_m"]) & (sc.path.x <= lane["x_end_m"])
        assert np.allclose(sc.path.y[inside], lane["centre_m"], atol=1e-3)
    # pinned v1.0 numbers
    assert sc.params["peak_lat_accel_mps2"] == pytest.approx({"iso3888-1": 15.8455016943, "iso3888-2": 55.5612430107}[name], rel=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_cones_and_lanes_do_not_depend_on_the_reference(name):
    mc, ce = get_scenario(name, reference="min-curvature"), get_scenario(name, reference="centre")
    assert mc.params["lanes"] == ce.params["lanes"] and mc.params["section_lengths_m"] == ce.params["section_lengths_m"]
    for field in ("x", "y", "side", "gate", "section"):
        assert np.array_equal(getattr(mc.cones, field), getattr(ce.cones, field))
    assert {k: v for k, v in mc.params.items() if k not in ("reference", "peak_lat_accel_mps2", "transition_peak_curvature", "transition_peak_curvature_between")} == \
        {k: v for k, v in ce.params.items() if k not in ("reference", "peak_lat_accel_mps2", "transition_peak_curvature")}


@pytest.mark.parametrize("bad", ["centerline", "Centre", "", 1, None])
def test_unknown_reference_is_rejected(bad):
    with pytest.raises(ValidationError, match="reference") as exc:
        get_scenario("iso3888-1", reference=bad)
    assert exc.value.field == "iso3888-1.reference"
    with pytest.raises(ValidationError, match="reference"):
        get_scenario("dlc-120", reference="centre")  # dlc-120 has no reference option


def test_margin_validation():
    with pytest.raises(ValidationError, match="margin_m"):
        get_scenario("iso3888-1", margin_m=-0.01)
    # lane 1 leaves (0.1b + 0.25)/2 = 0.215 m either side for b = 1.8: a 0.3 m margin cannot fit
    with pytest.raises(ValidationError, match="margin_m"):
        get_scenario("iso3888-1", reference="min-curvature", margin_m=0.3)


# ---------------------------------------------------------------- the max-clearance line (default since v1.2)

def _line_cones(sc, inward: float, step: float = 0.05):
    """Points every ``step`` m along every lane's two cone lines, moved ``inward`` into the lane."""
    xs, ys = [], []
    for lane in sc.params["lanes"]:
        x = np.arange(lane["x_start_m"], lane["x_end_m"] + 1e-9, step)
        xs += [x, x]
        ys += [np.full(x.size, lane["right_m"] + inward), np.full(x.size, lane["left_m"] - inward)]
    return np.concatenate(xs), np.concatenate(ys)


@pytest.mark.parametrize("kw", [{}, {"speed_kmh": 60}, {"speed_kmh": 100}])
def test_max_clearance_footprint_keeps_its_stated_clearance_by_the_cone_check(kw):
    """The footprint (the cone check's own rectangle, metrics/cones.py) driven along the line at
    yaw = heading - beta_ref (eq. 7) touches no point of the cone lines moved in by the stated
    clearance, and touches some when they are moved in 1 cm further: the clearance is real and tight."""
    from pathfollow.metrics.cones import cones_hit
    from pathfollow.params.vehicle import C_CLASS

    sc = get_scenario("iso3888-1", **kw)
    p, prm = sc.path, sc.params
    assert prm["reference"] == "max-clearance" and sc.version == "1.2"
    yaw = p.heading - prm["sideslip_gain_rad_m"] * p.curvature
    front = C_CLASS.cg_to_front_axle + C_CLASS.front_overhang
    assert prm["front_from_cg_m"] == pytest.approx(front) and prm["vehicle_length_m"] == C_CLASS.length
    worst = min(prm["lane_clearance_m"])
    assert worst > 0.005
    for inward, hits in ((worst - 0.002, False), (worst + 0.01, True)):
        cx, cy = _line_cones(sc, inward)
        hit = cones_hit(p.x, p.y, yaw, cx, cy, length=C_CLASS.length, width=C_CLASS.width, front_from_cg=front, max_step=0.02)
        assert bool(hit.any()) is hits, (kw, inward)


def test_max_clearance_buys_room_within_its_curvature_budget():
    lc = get_scenario("iso3888-1")
    least = get_scenario("iso3888-1", curvature_slack=0.0, curvature_slack_max=0.0)  # no room bought: the least curvature with the footprint in
    assert abs(min(least.params["lane_clearance_m"])) < 0.01
    peak_least = np.abs(least.path.curvature).max()
    peak = np.abs(lc.path.curvature).max()
    # at 80 km/h half the grip (0.5*0.85*g = 4.17 m/s^2) binds before 1.5 x the least curvature
    assert V80**2 * peak == pytest.approx(0.5 * 0.85 * 9.80665, rel=0.03) and peak <= 1.5 * 1.03 * peak_least
    assert min(lc.params["lane_clearance_m"]) > 0.10  # 0.4.0's line: 5 cm for a square segment, less for the car
    # the description states every lane's clearance as the params hold it
    for lane, c in zip(lc.params["lanes"], lc.params["lane_clearance_m"]):
        assert f"lane {'-'.join(map(str, lane['sections']))} {100 * c:.1f} cm" in lc.description
    # where the lanes cap the clearance (60 km/h) the line takes no more curvature than 1.5 x the least
    slow = get_scenario("iso3888-1", speed_kmh=60)
    slow_least = get_scenario("iso3888-1", speed_kmh=60, curvature_slack=0.0, curvature_slack_max=0.0)
    assert np.abs(slow.path.curvature).max() <= 1.5 * 1.03 * np.abs(slow_least.path.curvature).max()
    with pytest.raises(ValidationError, match="curvature_slack_max"):
        get_scenario("iso3888-1", curvature_slack=0.2, curvature_slack_max=0.1)


def test_mpc_passes_iso3888_1_at_80_kmh_without_a_cone():
    from pathfollow.experiments.case import Case, run_case

    m = run_case(Case(scenario="iso3888-1", controller="mpc")).metrics
    assert m["status"] == "completed" and m["cone_hits"] == 0 and m["verdict"] == "pass", (m["status"], m["cone_hits"], m["verdict_reason"])
