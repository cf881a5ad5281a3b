"""Issue 29: input that should be exit 2 naming the file or option, not a traceback and exit 1 --
run folders with a broken metrics.json or trace, an image suffix no writer knows, a scheduler
address distributed cannot use. Each was an internal error (exit 1) before."""

from __future__ import annotations

import shutil

import pytest

from pathfollow.cli import main


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    d = tmp_path_factory.mktemp("runs") / "good"
    assert main(["run", "--scenario", "straight", "--controller", "stanley", "--plant", "linear-single-track", "--out", str(d)]) == 0
    return d


def _broken(good, tmp_path, name, content):
    d = tmp_path / "broken"
    shutil.copytree(good, d)
    (d / name).write_bytes(content)
    return d


@pytest.mark.parametrize("name, content, words", [
    ("metrics.json", b"", "is not JSON"),               # JSONDecodeError before
    ("metrics.json", b"\n", "is not JSON"),
    ("metrics.json", b"[1, 2]", "must hold a JSON object"),  # AttributeError before
    ("trace.csv", b"", "is not a pathfollow trace"),    # pandas' EmptyDataError before
    ("trace.csv", b"a,b\n1,2\n", "has no t column"),
    ("trace.parquet", b"garbage", "is not a pathfollow trace"),  # ArrowInvalid before
])
@pytest.mark.parametrize("command", ["plot", "animate", "export"])
def test_a_broken_run_folder_is_exit_2_naming_the_file(good, tmp_path, capsys, name, content, words, command):
    d = _broken(good, tmp_path, name, content)
    out = {"plot": ["--out", str(tmp_path / "p.png")], "animate": ["--out", str(tmp_path / "a.gif")],
           "export": ["--commonroad", str(tmp_path / "e.xml")]}[command]
    assert main([command, str(d), *out]) == 2
    err = capsys.readouterr().err
    assert words in err and name.split(".")[0] in err and "internal error" not in err, err


def test_an_image_suffix_no_writer_knows_is_exit_2_before_any_work(good, tmp_path, capsys):
    assert main(["plot", str(good), "--out", str(tmp_path / "x.bmpx")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and ".bmpx" in err and ".png" in err and not (tmp_path / "x.bmpx").exists()


@pytest.mark.parametrize("address, words", [("tcp://127.0.0.1", "port"), ("tcp://127.0.0.1:0", "port"), ("http://x:1", "scheme 'http'"),
                                            ("inproc://x", "scheme 'inproc'")])
def test_a_scheduler_address_distributed_cannot_use_is_exit_2(tmp_path, capsys, address, words):
    pytest.importorskip("distributed")
    argv = ["sweep", "--scenario", "straight", "--controller", "stanley", "--param", "plant.mass=1270,1300", "--scheduler", address,
            "--out", str(tmp_path / "s")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--scheduler" in err and words in err and "internal error" not in err, err


def test_a_random_range_too_wide_to_draw_from_is_exit_2(tmp_path, capsys):
    plan = tmp_path / "wide.toml"
    plan.write_text('[base]\nscenario = "straight"\ncontroller = "stanley"\n[axes]\n"plant.mass" = {low = -1.7e308, high = 1.7e308}\n'
                    '[sweep]\nmode = "random"\nsamples = 2\n')  # numpy's uniform: OverflowError before
    assert main(["sweep", str(plan), "--out", str(tmp_path / "o")]) == 2
    assert "high - low must be a finite number" in capsys.readouterr().err


def test_a_sweep_folder_whose_cases_is_a_file_is_exit_2(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "cases").write_text("x")  # mkdir's FileExistsError before
    argv = ["sweep", "--scenario", "straight", "--controller", "stanley", "--plant", "linear-single-track", "--param", "plant.mass=1270,1300",
            "--out", str(out)]
    assert main(argv) == 2
    assert "holds a file named cases" in capsys.readouterr().err and (out / "cases").read_text() == "x"


def test_a_tuning_budget_beyond_the_bound_is_exit_2(tmp_path, capsys):
    argv = ["tune", "--controller", "stanley", "--train", "curvy", "--test", "slalom", "--budget", "1000000000", "--out", str(tmp_path / "t")]
    assert main(argv) == 2  # accepted before, and ran until killed
    assert "--budget" in capsys.readouterr().err and not (tmp_path / "t").exists()


def test_numpy_scalars_are_numbers_and_stored_as_python_floats():
    """np.int64 was refused as "must be a finite number"; a numpy float kept in a case made its record unwritable as JSON."""
    import json

    import numpy as np

    from pathfollow.errors import ValidationError
    from pathfollow.experiments.case import Case
    from pathfollow.params.vehicle import C_CLASS
    from pathfollow.sim.config import SimConfig

    a = Case(scenario="straight", controller="stanley", vehicle=C_CLASS.replace(mass=np.int64(1300)), sim=SimConfig(duration=np.float32(2.5)))
    b = Case(scenario="straight", controller="stanley", vehicle=C_CLASS.replace(mass=1300), sim=SimConfig(duration=2.5))
    assert type(a.vehicle.mass) is float and a.key() == b.key() and json.dumps(a.to_dict()) == json.dumps(b.to_dict())
    with pytest.raises(ValidationError, match="finite number"):
        C_CLASS.replace(mass=np.bool_(True))
