"""One test per class of bad input: a one-line error naming the field, exit code 2, no traceback."""

import pytest

from pathfollow.cli import main


def _run(tmp_path, capsys, *args):
    rc = main(["run", *args, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    return rc, err


def _assert_refused(rc, err, needle, tmp_path):
    assert rc == 2
    assert needle in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out" / "metrics.json").exists()


@pytest.mark.parametrize(
    "text,needle",
    [
        ("x,y\n0,0\n", "at least two"),  # fewer than two distinct points
        ("x,y\n0,0\n0,0\n5,0\n", "repeats"),  # repeated consecutive points
        ("x,y\n0,0\nnan,1\n5,0\n", "finite"),  # NaN
        ("x,y\n0,0\ninf,1\n5,0\n", "finite"),  # inf
        ("x,y\n0,0\nabc,1\n5,0\n", "column 'x'"),  # non-numeric cell
        ("x\n0\n1\n", "column 'y'"),  # missing column
        ("x,y\n0,0\n10,0\n0,0.001\n", "cusps"),  # reversal
        ("x,y,v\n0,0,30\n10,0,-5\n20,0,30\n", "column 'v'"),  # negative speed
        ("", "empty"),  # zero length
    ],
)
def test_bad_path_csv(tmp_path, capsys, text, needle):
    f = tmp_path / "p.csv"
    f.write_text(text)
    header = text.splitlines()[0] if text else ""
    speed = [] if header.endswith(",v") else ["--speed-kmh", "30"]
    rc, err = _run(tmp_path, capsys, "--path", str(f), *speed, "--controller", "stanley")
    _assert_refused(rc, err, needle, tmp_path)


@pytest.mark.parametrize(
    "toml,needle",
    [
        ('scenario = "dlc-120"\ncontroller = "sta"\nbogus = 1\n', "bogus"),
        ('scenario = "dlc-120"\ncontroller = "sta"\n[vehicle]\nmas = 1\n', "vehicle.mas"),
        ('scenario = "dlc-120"\ncontroller = "sta"\n[vehicle]\nmass = -1.0\n', "vehicle.mass"),
        ('scenario = "dlc-120"\ncontroller = "sta"\n[gains]\nk1 = "fast"\n', "sta.k1"),
        ('scenario = "dlc-120"\ncontroller = 5\n', "controller"),
        ('scenario = "dlc-120"\ncontroller = "sta"\n[sim]\ncontrol_dt = 0.0015\n', "sim.control_dt"),
        ('scenario = "dlc-120"\ncontroller = "sta"\nfaults = ["delay:latency=-1"]\n', "delay.latency"),
        ("this is = = not toml", "--spec"),
    ],
)
def test_bad_spec(tmp_path, capsys, toml, needle):
    f = tmp_path / "case.toml"
    f.write_text(toml)
    rc, err = _run(tmp_path, capsys, "--spec", str(f))
    _assert_refused(rc, err, needle, tmp_path)


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--mass", "0"], "--mass"),
        (["--mu", "0"], "--mu"),
        (["--mu", "1.6"], "friction"),
        (["--speed-kmh", "-10"], "--speed-kmh"),
        (["--plant-dt", "0"], "--plant-dt"),
        (["--control-dt", "0.0005"], "control_dt"),
        (["--steer-lag", "-0.1"], "--steer-lag"),
        (["--seed", "-1"], "--seed"),
        (["--gain", "k=fast"], "stanley.k"),
        (["--gain", "k=nan"], "stanley.k"),
        (["--fault", "stuck:start=-1"], "stuck.start"),
        (["--fault", "teleport"], "--fault"),
    ],
)
def test_bad_options(tmp_path, capsys, args, needle):
    rc, err = _run(tmp_path, capsys, "--scenario", "dlc-120", "--controller", "stanley", *args)
    _assert_refused(rc, err, needle, tmp_path)


@pytest.mark.parametrize(
    "changes,needle",
    [
        ({"max_steer_angle": 0.0}, "vehicle.max_steer_angle"),
        ({"max_steer_angle": -0.3}, "vehicle.max_steer_angle"),
        ({"max_steer_rate": 0.0}, "vehicle.max_steer_rate"),
        ({"yaw_inertia": 0.0}, "vehicle.yaw_inertia"),
        ({"cornering_stiffness_rear": -1.0}, "vehicle.cornering_stiffness_rear"),
        ({"cg_to_rear_axle": -1.0}, "vehicle.cg_to_rear_axle"),
    ],
)
def test_bad_parameters(changes, needle):
    from pathfollow.errors import ValidationError
    from pathfollow.params.vehicle import C_CLASS

    with pytest.raises(ValidationError, match=needle):
        C_CLASS.replace(**changes)
