"""Issue 29 item 7: values that are valid numbers but no car's (a unit mixed up) are refused
naming the field, the value and the likely mix-up; path files with a repeated column or next to
no length are refused naming them."""

from __future__ import annotations

import math

import pytest

from pathfollow.cli import main
from pathfollow.errors import ValidationError
from pathfollow.params.vehicle import C_CLASS
from pathfollow.sim.faults import parse_fault

RUN = ["run", "--scenario", "straight", "--controller", "stanley", "--speed-kmh", "60"]


def _refused(capsys, argv, *needles):
    rc = main([*argv, "--out", "/tmp/pathfollow-never-written-29"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


@pytest.mark.parametrize("argv,needles", [
    (["--vehicle", "max_steer_rate=25"], ("max_steer_rate=25", "1432 deg/s", "0.436 is 25 deg/s")),
    (["--vehicle", "max_steer_angle=20"], ("max_steer_angle=20", "1146 deg", "0.349 is 20 deg")),
    (["--vehicle", "mass=1.47"], ("mass=1.47", "1470")),
    (["--steer-lag", "100"], ("100", "0.1 is 100 ms")),
    (["--fault", "delay:latency=50"], ("latency", "0.05 is 50 ms")),
    (["--fault", "actuator-lag:time_constant=100"], ("time_constant", "0.1 is 100 ms")),
])
def test_a_unit_mix_up_is_refused_naming_it(capsys, argv, needles):
    _refused(capsys, [*RUN, *argv], *needles)


def test_the_values_in_use_stay_inside_the_ranges():
    """Robustness plants, stability maps, the certify battery, the readings and the docs: 1000-2200 kg,
    lags up to 0.2 s, latencies up to 0.1 s, the no-rate-limit reading's 1000 deg/s (17.45 rad/s)."""
    for mass in (1000.0, 1270.0, 1470.0, 2200.0):
        C_CLASS.replace(mass=mass)
    for rate in (0.2, 0.3, math.radians(25.0), 5.0, 10.0, 17.45, math.radians(1000.0)):
        C_CLASS.replace(max_steer_rate=rate)
    for lag in (0.0, 0.03, 0.1, 0.2):
        C_CLASS.replace(steering_time_constant=lag)
        if lag:
            parse_fault(f"actuator-lag:time_constant={lag}")
    for latency in (0.0, 0.01, 0.05, 0.1):
        parse_fault(f"delay:latency={latency}")
    parse_fault("mass-step:delta_kg=300").check_plant(C_CLASS)
    with pytest.raises(ValidationError, match="mass-step.delta_kg"):
        parse_fault("mass-step:delta_kg=-1200").check_plant(C_CLASS)  # 70 kg is no car


def test_a_path_file_with_a_repeated_column_is_refused(tmp_path, capsys):
    path = tmp_path / "dup.csv"
    path.write_text("x,x,y,v_kmh\n" + "".join(f"{i * 10.0},{i * 5.0},0,50\n" for i in range(30)))
    _refused(capsys, ["run", "--path", str(path), "--controller", "stanley"], "'x'", "twice")


def test_a_path_shorter_than_a_metre_is_refused(tmp_path, capsys):
    path = tmp_path / "tiny.csv"
    path.write_text("x,y,v_kmh\n" + "".join(f"{i * 1e-6},0,50\n" for i in range(100)))
    _refused(capsys, ["run", "--path", str(path), "--controller", "stanley"], "tiny.csv", "9.9e-05 m")


@pytest.mark.parametrize("field, value, words", [("wheel_radius", 1e-300, "[0.1, 1.5] m"), ("wheel_radius", 1e300, "[0.1, 1.5] m"),
                                                  ("wheel_radius", 316.0, "0.316 if you meant 316 mm"), ("cg_to_front_axle", 1015.0, "1.015 if you meant")])
def test_lengths_in_the_wrong_unit_or_absurd_are_named(field, value, words):
    """Issue 29: wheel_radius=1e-300 was a ZeroDivisionError and 1e300 an OverflowError, both exit 1."""
    from pathfollow.errors import ValidationError
    from pathfollow.params.vehicle import C_CLASS

    with pytest.raises(ValidationError, match=field) as exc:
        C_CLASS.replace(**{field: value})
    assert words in str(exc.value)


def test_lqr_weights_without_a_riccati_solution_are_a_validation_error():
    """Issue 29: --gain q_lateral=1e300 (lqr) was a LinAlgError traceback, exit 1."""
    from pathfollow.controllers.lqr import LQRParams, gain_table
    from pathfollow.errors import ValidationError
    from pathfollow.params.vehicle import C_CLASS

    with pytest.raises(ValidationError, match="no LQR gain"):
        gain_table(LQRParams(q_lateral=1e300), C_CLASS, 0.01)
    speeds, rows = gain_table(LQRParams(), C_CLASS, 0.01)
    assert len(rows) == len(speeds) and all(all(map(lambda v: v == v, r)) for r in rows)
