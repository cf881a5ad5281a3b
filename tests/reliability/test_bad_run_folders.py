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
