"""Sweep plans (TOML) and axes: every case built and checked before anything runs."""

import math

import pytest

from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case
from pathfollow.experiments.readings import READINGS
from pathfollow.experiments.sweep import axes_from_params, parse_axis, sweep_points
from pathfollow.experiments.sweep_plan import load_plan, plan_from_mapping, validated_points

ISSUE_PLAN = """
[base]
scenario = "dlc-120"
controller = "sta-rate"
[axes]
"plant.mass" = [1270, 1470, 1670]
"plant.tire" = ["A", "B"]
"plant.friction" = [0.6, 0.85, 1.0]
"scenario.speed_kmh" = [100, 110, 120]
[sweep]
mode = "grid"
"""


def test_the_issue_plan_makes_its_54_cases(tmp_path):
    path = tmp_path / "plan.toml"
    path.write_text(ISSUE_PLAN)
    points = validated_points(load_plan(path).points())
    assert len(points) == 3 * 2 * 3 * 3
    combos = {(p.case.vehicle.mass, p.case.tire, p.case.vehicle.friction, p.case.scenario_params["speed_kmh"]) for p in points}
    assert len(combos) == 54 and (1470.0, "B", 0.6, 110) in combos
    assert all(p.case.controller == "sta-rate" and p.case.nominal_vehicle.mass == 1270.0 for p in points)
    first = points[0]
    assert first.values == {"plant.mass": 1270, "plant.tire": "A", "plant.friction": 0.6, "scenario.speed_kmh": 100}
    assert first.case.label == "plant.mass=1270,plant.tire=A,plant.friction=0.6,scenario.speed_kmh=100"


def _plan(axes, sweep=None, base=None):
    data = {"base": base or {"scenario": "dlc-120", "controller": "stanley", "plant": "linear-single-track"}, "axes": axes}
    if sweep is not None:
        data["sweep"] = sweep
    return plan_from_mapping(data, "p.toml")


@pytest.mark.parametrize("data, field", [
    ({"base": {"scenario": "dlc-120"}, "axes": {"plant.mass": [1]}, "extra": {}}, "p.toml: extra"),
    ({"base": {"scenario": "dlc-120", "colour": "red"}, "axes": {"plant.mass": [1]}}, "colour"),
    ({"base": {"scenario": "dlc-120"}, "axes": {"plant.mass": [1]}, "sweep": {"mode": "grid", "samples": 3}}, "sweep.samples"),
    ({"base": {"scenario": "dlc-120"}, "axes": {"plant.mass": [1]}, "sweep": {"mode": "latin"}}, "sweep.mode"),
    ({"base": {"scenario": "dlc-120"}, "axes": {"plant.mass": [1]}, "sweep": {"mode": "grid", "chunk": 3}}, "sweep.chunk"),
    ({"base": {"scenario": "dlc-120"}, "axes": {"plant.mass": [1]}, "sweep": {"mode": "random"}}, "sweep.samples"),
    ({"base": {"scenario": "dlc-120"}, "axes": {"plant.mass": 1270}}, "axes.plant.mass"),
    ({"base": {"scenario": "dlc-120"}}, "p.toml: axes"),
    ({"base": {"scenario": "dlc-120", "reading": "eq15"}, "axes": {"plant.mass": [1]}}, "--reading"),
])
def test_unknown_keys_and_bad_values_are_named(data, field):
    with pytest.raises(ValidationError) as err:
        plan_from_mapping(data, "p.toml")
    assert field in err.value.field


def test_bad_case_values_are_found_before_anything_runs():
    with pytest.raises(ValidationError, match="plant.wings"):
        _plan({"plant.wings": [1.0, 2.0]}).points()
    with pytest.raises(ValidationError, match="vehicle.mass"):
        _plan({"plant.mass": [1270.0, -5.0]}).points()
    # a scenario speed out of range is caught by validating every case (it needs the scenario built)
    points = _plan({"scenario.speed_kmh": [60, 300]}).points()
    with pytest.raises(ValidationError, match="scenario.speed_kmh=300"):
        validated_points(points)
    with pytest.raises(ValidationError, match="controller"):
        validated_points(_plan({"controller": ["stanley", "nosuch"]}).points())


def test_duplicate_axis_values_and_repeated_param_names_are_errors():
    with pytest.raises(ValidationError, match="given twice") as err:
        _plan({"plant.mass": [1270, 1470, 1270.0]}).points()
    assert err.value.field == "axis plant.mass" and err.value.value == 1270.0
    with pytest.raises(ValidationError, match="plant.mass"):
        parse_axis("plant.mass=1270,1470,1270")
    with pytest.raises(ValidationError, match="given twice") as err:
        axes_from_params(["plant.mass=1270,1470", "controller.k=2,3", "plant.mass=1670"])
    assert err.value.value == "plant.mass"
    # two axes that make the same case (tyre B, and tyre B again under another spelling) are an error too
    with pytest.raises(ValidationError, match="same case"):
        _plan({"tire": ["B", "B-matched"], "reading": ["eq14", "matched-tyres"]}).points()


def test_sim_seed_and_true_beta_are_sweepable():
    axes = axes_from_params(["sim.seed=0,1,2", "sim.use_true_beta=true,false"])
    assert axes == {"sim.seed": [0, 1, 2], "sim.use_true_beta": [True, False]}
    assert all(type(v) is int for v in axes["sim.seed"])
    base = Case(scenario="dlc-120", controller="sta", plant="linear-single-track")
    points = validated_points(sweep_points(base, axes))
    assert [(p.case.sim.seed, p.case.sim.use_true_beta) for p in points] == [(s, b) for s in (0, 1, 2) for b in (True, False)]
    with pytest.raises(ValidationError, match="sim.seed"):
        sweep_points(base, axes_from_params(["sim.seed=0,1.5"]))


def test_reading_controller_and_fault_axes():
    points = validated_points(_plan({
        "reading": ["eq14", "no-rate-limit", "matched-tyres"],
        "controller": ["stanley", "sta"],
        "fault.delay.latency": [0.02, 0.05],
    }, base={"scenario": "dlc-120", "plant": "linear-single-track", "faults": ["sensor-noise"]}).points())
    assert len(points) == 12
    by = {(p.values["reading"], p.values["controller"], p.values["fault.delay.latency"]): p.case for p in points}
    nrl = by[("no-rate-limit", "sta", 0.05)]
    assert nrl.vehicle.max_steer_rate == READINGS["no-rate-limit"] == nrl.nominal_vehicle.max_steer_rate
    assert by[("eq14", "sta", 0.05)].vehicle.max_steer_rate == pytest.approx(math.radians(25.0))
    assert by[("matched-tyres", "stanley", 0.02)].tire == "A-matched"
    assert by[("eq14", "stanley", 0.02)].faults == ("sensor-noise", "delay:latency=0.02")
    # a fault parameter axis replaces that parameter of a fault the base already has
    case = _plan({"fault.delay.latency": [0.1]}, base={"scenario": "dlc-120", "faults": ["delay:latency=0.3"]}).points()[0].case
    assert case.faults == ("delay:latency=0.1",)
    with pytest.raises(ValidationError):
        validated_points(_plan({"fault.delay.wobble": [0.1]}).points())
    with pytest.raises(ValidationError, match="reading"):
        _plan({"reading": ["eq14", "eq15"]}).points()


def test_zip_and_random_modes():
    zipped = _plan({"plant.mass": [1270, 1670], "controller.k": [2.0, 4.0]}, {"mode": "zip"}).points()
    assert [(p.case.vehicle.mass, p.case.gains["k"]) for p in zipped] == [(1270.0, 2.0), (1670.0, 4.0)]
    with pytest.raises(ValidationError, match="same number"):
        _plan({"plant.mass": [1270, 1670], "controller.k": [2.0]}, {"mode": "zip"}).points()
    axes = {"plant.mass": [1270, 1470, 1670], "controller.k": [1.0, 2.0, 3.0, 4.0]}
    a = _plan(axes, {"mode": "random", "samples": 7, "seed": 3}).points()
    b = _plan(axes, {"mode": "random", "samples": 7, "seed": 3}).points()
    c = _plan(axes, {"mode": "random", "samples": 7, "seed": 4}).points()
    assert [p.values for p in a] == [p.values for p in b] != [p.values for p in c]
    assert len({tuple(p.values.values()) for p in a}) == 7  # drawn without repeats from the 12 combinations
    with pytest.raises(ValidationError, match="12 distinct"):
        _plan(axes, {"mode": "random", "samples": 13}).points()
    ranged = _plan({"plant.friction": {"low": 0.5, "high": 1.0}, "sim.seed": {"low": 0, "high": 9, "integer": True}},
                   {"mode": "random", "samples": 20, "seed": 1}).points()
    assert all(0.5 <= p.case.vehicle.friction <= 1.0 and 0 <= p.case.sim.seed <= 9 for p in ranged)
    assert all(type(p.case.sim.seed) is int for p in ranged)
    with pytest.raises(ValidationError, match="random"):
        _plan({"plant.friction": {"low": 0.5, "high": 1.0}}).points()


@pytest.mark.parametrize("axes", [
    '"plant.mass" = [1270, 1470]\nplant.mass = [1670]',  # a quoted name and a TOML dotted key: one axis twice
    'plant.mass = [1670]\n"plant.mass" = [1270, 1470]',
    '"fault.delay.latency" = [0.01]\nfault.delay.latency = [0.02]',
    '"plant.mass" = [1270]\n[axes.plant]\nmass = [1670]',  # and as a sub-table
])
def test_an_axis_given_twice_under_two_spellings_is_exit_2(tmp_path, capsys, axes):
    """Issue 29 item 5: the two spellings made one nested and one flat entry, and the flat one was
    silently replaced (one case ran)."""
    from pathfollow.cli import main

    plan = tmp_path / "plan.toml"
    plan.write_text(f'[base]\nscenario = "straight"\ncontroller = "stanley"\nfaults = ["delay"]\n[axes]\n{axes}\n')
    with pytest.raises(ValidationError, match="given twice"):
        load_plan(plan)
    assert main(["sweep", str(plan), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "twice" in err and not (tmp_path / "out").exists(), err


def test_random_samples_above_the_case_bound_are_exit_2_at_once(tmp_path, capsys):
    """Issue 29: random mode took samples = 1e9 and ran 92 s into a MemoryError; it is refused before a case is drawn,
    in a plan file and through the API's combinations alike."""
    from pathfollow.cli import main
    from pathfollow.errors import ValidationError
    from pathfollow.experiments.sweep import MAX_CASES, combinations

    plan = tmp_path / "big.toml"
    plan.write_text('[base]\nscenario = "straight"\ncontroller = "stanley"\n[axes]\n"plant.mass" = {low = 1200, high = 1600}\n'
                    '[sweep]\nmode = "random"\nsamples = 1000000000\n')
    assert main(["sweep", str(plan), "--out", str(tmp_path / "out")]) == 2
    assert "sweep.samples" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # refused before the plan's folder is touched
    with pytest.raises(ValidationError, match="sweep.samples"):
        combinations({"plant.mass": {"low": 1200.0, "high": 1600.0}}, "random", samples=MAX_CASES + 1)
    assert len(combinations({"plant.mass": {"low": 1200.0, "high": 1600.0}}, "random", samples=3)) == 3
