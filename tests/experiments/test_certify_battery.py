"""The certify battery: the packaged file has every axis the issue asks for, and bad files are ValidationErrors naming the place and value."""

import math

import pytest

from pathfollow.errors import ValidationError
from pathfollow.experiments.certify import battery_cells, map_path_text
from pathfollow.experiments.certify_battery import battery_from_data, load_battery
from pathfollow.experiments.robustness import MASSES_KG, TIRES

AXES = ("latency", "lag", "iso3888", "robustness", "unknown-car", "low-speed", "map-path", "recovery", "noise")


def tiny(**group):
    cell = {"scenarios": ["straight"], "params": {"speed_kmh": [40], "length_m": [100]}, **group}
    return {"battery": {"name": "t", "version": 1, "plant": "linear-single-track"}, "axes": {"a": {"cells": [cell]}}}


def values(cells, key):
    return sorted({c.value(key) for c in cells})


def test_packaged_battery_has_every_axis_and_the_issue_values():
    b = load_battery()
    assert (b.name, b.version, b.plant) == ("certify", 1, "dual-track")
    assert tuple(a.name for a in b.axes) == AXES
    assert [m.name for m in b.margins] == ["latency", "lag", "iso3888-speed", "heaviest-car"]
    cells, dropped = battery_cells(b, ["stanley"], map_files={m.name: f"/x/{m.name}.csv" for m in b.maps})
    by = {a: [c for c in cells if c.axis == a] for a in AXES}
    assert values(by["latency"], "latency_ms") == [0, 10, 20, 30, 50] and values(by["latency"], "scenario") == ["dlc-120", "handling"]
    assert values(by["lag"], "steer_lag_ms") == [30, 100] and len(by["lag"]) == 20
    lag = next(c for c in by["lag"] if c.value("steer_lag_ms") == 100)
    assert lag.case.vehicle.steering_time_constant == 0.1 and lag.case.nominal_vehicle.steering_time_constant == 0.0  # the controller is not told
    delayed = next(c for c in by["latency"] if c.value("latency_ms") == 20)
    assert delayed.case.faults == ("delay:latency=0.02",)
    assert sorted(c.case.scenario_params["speed_kmh"] for c in by["iso3888"]) == [60, 80, 80, 100]
    assert [c.case.faults for c in by["iso3888"] if c.case.faults] == [("split-mu:friction_left=1.0,friction_right=0.5",)]
    assert sorted((c.case.vehicle.mass, c.case.tire) for c in by["robustness"]) == sorted((m, t) for m in MASSES_KG for t in TIRES)
    assert all(c.case.nominal_vehicle.mass == 1270.0 for c in by["robustness"] + by["unknown-car"])
    big = next(c for c in by["unknown-car"] if c.value("mass_kg") == 2200)
    car = big.case.vehicle
    assert math.isclose(car.wheelbase, 3.0) and math.isclose(car.cg_to_front_axle / car.cg_to_rear_axle, 1.015 / 1.895)
    assert math.isclose(car.yaw_inertia, 1536.7 * 2200 / 1270 * (3.0 / 2.91) ** 2)
    assert values(by["unknown-car"], "mass_kg") == [1000, 2200] and values(by["unknown-car"], "scenario") == ["dlc-120", "handling"]
    corners = by["low-speed"]
    assert {c.case.scenario for c in corners} == {"corner"} and len(corners) >= 6
    for c in corners:  # V^2/R within 0.7 mu g, computed here from the cell's own numbers
        p = c.case.scenario_params
        assert 8.0 <= p["radius_m"] <= 15.0 and 10 <= p["speed_kmh"] <= 30
        assert (p["speed_kmh"] / 3.6) ** 2 / p["radius_m"] <= 0.7 * 0.85 * 9.80665
    assert dropped == ["low-speed: corner radius_m=10 speed_kmh=30 transition_m=10: V^2*kappa 6.94 > 0.7*mu*g = 5.83 m/s^2"]
    assert sorted(c.case.path_file for c in by["map-path"]) == ["/x/noise-2cm.csv", "/x/rounded-1mm.csv"]
    rec = by["recovery"]
    assert len(rec) == 12 and all(c.recovery == (0.05, 5.0, 5.0) for c in rec)
    assert sorted({(c.value("initial_offset_m"), c.value("initial_heading_deg")) for c in rec}) == [(0, -5), (0, 5), (0.5, 0), (1.0, 0)]
    assert values(rec, "speed_kmh") == [30, 80, 120] and all(c.case.sim.duration == 10.0 for c in rec)
    assert {c.value("scenario") for c in by["noise"]} >= {"handling", "dlc-120"} and all(c.case.faults == ("sensor-noise",) for c in by["noise"])
    quick = load_battery().quick()
    assert tuple(a.name for a in quick.axes) == AXES and len(battery_cells(quick, ["stanley"], map_files={})[0]) < len(cells) / 2


def test_map_paths_are_deterministic_and_rounded():
    b = load_battery()
    rounded, noisy = b.maps
    text = map_path_text(rounded)
    assert text == map_path_text(rounded)
    x = [float(line.split(",")[0]) for line in text.splitlines()[2:]]
    assert all(abs(v * 1000 - round(v * 1000)) < 1e-6 for v in x)
    a = [line.split(",") for line in text.splitlines()[2:]]
    n = [line.split(",") for line in map_path_text(noisy).splitlines()[2:]]
    dy = [float(p[1]) - float(q[1]) for p, q in zip(a, n)]
    rms = math.sqrt(sum(d * d for d in dy) / len(dy))
    assert 0.015 < rms < 0.025  # 2 cm of noise per coordinate


@pytest.mark.parametrize("change, field, value", [
    ({"latency_mss": [10]}, "latency_mss", [10]),
    ({"latency_ms": [-10]}, "axes.a.cells[0].latency_ms[0]", -10),
    ({"steer_lag_ms": [float("nan")]}, "axes.a.cells[0].steer_lag_ms[0]", None),
    ({"params": {"speed_kmh": [0]}}, "axes.a.cells[0].params.speed_kmh", 0),
    ({"scenarios": ["nosuch"]}, "axes.a.cells[0].scenarios[0]", "nosuch"),
    ({"faults": ["nosuch-fault"]}, "axes.a.cells[0].faults[0]", None),
    ({"faults": ["delay:latency=-1"]}, "delay.latency", -1.0),
    ({"masses_kg": [0]}, "axes.a.cells[0].masses_kg[0]", 0),
    ({"quick": {"bogus": [1]}}, "axes.a.cells[0].quick.bogus", [1]),
    ({"recovery": True, "duration_s": 3.0, "settle_within_s": 5.0}, "settle_within_s", 5.0),
])
def test_bad_groups_name_the_key_and_value(change, field, value):
    with pytest.raises(ValidationError) as err:
        battery_from_data(tiny(**change), "mine.toml")
    assert "battery mine.toml" in err.value.field and field in err.value.field
    if value is not None:
        assert err.value.value == value


@pytest.mark.parametrize("data, field", [
    ({"battery": {"name": "t", "version": 1}, "axes": {"a": {"cells": []}}}, "axes.a.cells"),
    ({"battery": {"name": "t", "version": 0}, "axes": {}}, "battery.version"),
    ({"battery": {"name": "t", "version": 1, "plant": "nosuch"}, "axes": {}}, "battery.plant"),
    ({**tiny(), "extra": 1}, "extra"),
    ({**tiny(), "margins": {"m": {"title": "x", "axes": ["a"], "by": "colour"}}}, "margins.m.by"),
    ({**tiny(), "margins": {"m": {"title": "x", "axes": ["zz"], "by": "latency_ms"}}}, "margins.m.axes[0]"),
    ({**tiny(paths=["nomap"], scenarios=None)}, "paths"),
])
def test_bad_files_name_the_place(data, field):
    data = {k: v for k, v in data.items()}
    for axis in data.get("axes", {}).values():
        for cell in axis.get("cells", []):
            for k in [k for k, v in cell.items() if v is None]:
                del cell[k]
    with pytest.raises(ValidationError) as err:
        battery_from_data(data, "mine.toml")
    assert field in err.value.field


def test_load_battery_reads_a_file_and_refuses_bad_toml(tmp_path):
    good = tmp_path / "b.toml"
    good.write_text('[battery]\nname = "t"\nversion = 2\n[[axes.a.cells]]\nscenarios = ["straight"]\nlatency_ms = [0, 20]\nquick = false\n')
    b = load_battery(good)
    assert b.version == 2 and b.axes[0].groups[0].latency_ms == (0.0, 20.0)
    assert b.quick().axes == ()  # a group with quick = false is left out of --quick
    bad = tmp_path / "bad.toml"
    bad.write_text("[battery\n")
    with pytest.raises(ValidationError, match="not valid TOML"):
        load_battery(bad)
    with pytest.raises(ValidationError, match="no such file"):
        load_battery(tmp_path / "none.toml")


def test_corner_turns_by_its_angle_through_its_clothoids():
    from pathfollow.scenarios.registry import get_scenario

    sc = get_scenario("corner", radius_m=10.0, transition_m=10.0, angle_deg=90.0, lead_in_m=30.0, run_out_m=50.0, speed_kmh=20.0)
    p = sc.path
    assert math.isclose(p.length, 30 + 10 + (math.pi / 2 * 10 - 10) + 10 + 50, rel_tol=1e-9)
    assert math.isclose(p.heading[-1], math.pi / 2, abs_tol=1e-5)
    assert math.isclose(p.curvature.max(), 0.1, rel_tol=1e-3) and abs(p.curvature[0]) < 1e-12
    assert math.isclose(p.curvature_at(30.0 + 5.0), 0.05, rel_tol=1e-2)  # half way along the entry clothoid
    with pytest.raises(ValidationError, match="corner.transition_m"):
        get_scenario("corner", radius_m=10.0, transition_m=16.0)
