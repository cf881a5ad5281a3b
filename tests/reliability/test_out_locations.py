"""Issue 29 item 9: a command's own earlier output file is overwritten (the README's plot command
runs twice); the filesystem root and system folders are refused as --out for every command."""

from __future__ import annotations

import pytest

from pathfollow.cli import _check_out, build_parser, main
from pathfollow.errors import ValidationError
from pathfollow.outputs import check_output_dir, check_output_file


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "r"
    assert main(["run", "--scenario", "straight", "--controller", "stanley", "--speed-kmh", "60", "--out", str(out)]) == 0
    return out


def test_plot_overwrites_its_own_earlier_file(run_dir, capsys):
    image = run_dir / "plot.png"
    assert main(["plot", str(run_dir), "--out", str(image)]) == 0
    first = image.stat().st_mtime_ns
    assert main(["plot", str(run_dir), "--out", str(image)]) == 0, capsys.readouterr().err  # the README's command, again
    assert image.stat().st_mtime_ns >= first and image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_file_of_another_kind_is_not_overwritten(run_dir, capsys):
    trace = run_dir / "trace.csv"
    before = trace.read_bytes()
    assert main(["plot", str(run_dir), "--out", str(trace)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err and ".png" in err, err
    assert trace.read_bytes() == before


@pytest.mark.parametrize("argv,name", [
    (["animate", "RUN", "--out", "FILE"], "car.gif"),
    (["plant-fmu", "--out", "FILE"], "plant.fmu"),
    (["fmu", "export", "--controller", "sta", "--out", "FILE"], "sta.fmu"),
])
def test_file_commands_accept_their_own_earlier_file(tmp_path, argv, name):
    """The --out check that refused them ('is a regular file; give a directory'), without building anything."""
    existing = tmp_path / name
    existing.write_bytes(b"an earlier output")
    args = build_parser().parse_args([str(existing) if a == "FILE" else str(tmp_path) if a == "RUN" else a for a in argv])
    _check_out(args)  # no error
    other = tmp_path / "notes.txt"
    other.write_text("mine")
    args = build_parser().parse_args([str(other) if a == "FILE" else str(tmp_path) if a == "RUN" else a for a in argv])
    with pytest.raises(ValidationError, match="another kind"):
        _check_out(args)


@pytest.mark.parametrize("path", ["/", "/etc", "/dev", "/etc/pathfollow-out", "/usr/share/pathfollow", "/tmp/../etc", "//", "/proc", "/sys/x", "/boot"])
def test_system_folders_and_the_root_are_refused(path):
    with pytest.raises(ValidationError, match="system folder|filesystem root|cannot be written|device"):
        check_output_dir("--out", path)
    with pytest.raises(ValidationError, match="system folder|filesystem root|cannot be written|device"):
        check_output_file("--out", f"{path.rstrip('/')}/trace.csv")


@pytest.mark.parametrize("path", ["/", "/etc", "/dev", "/etc/pathfollow-out", "/tmp/../etc"])
def test_root_and_system_folders_name_themselves(path):
    """Writable as root (this is how /etc/trace.csv came about): refused by name, not by permission."""
    with pytest.raises(ValidationError, match="system folder|filesystem root"):
        check_output_dir("--out", path)


def test_ordinary_locations_stay_allowed(tmp_path):
    check_output_dir("--out", tmp_path / "a")
    check_output_dir("--out", "/var/tmp/pathfollow-29-never-created")
    check_output_file("--out", tmp_path / "a.png")


@pytest.mark.parametrize("command", [
    ["run", "--scenario", "straight", "--controller", "stanley"],
    ["compare", "--scenario", "straight", "--controllers", "stanley"],
    ["sweep", "--scenario", "straight", "--controller", "stanley", "--param", "controller.k=1,2"],
    ["stability", "--controllers", "stanley", "--quick"],
    ["reproduce", "--quick"],
    ["scenario", "export", "straight"],
    ["tune", "--controller", "stanley", "--train", "curvy", "--test", "slalom"],
    ["faults", "matrix", "--controllers", "stanley", "--faults", "none"],
    ["plot", "RUN"],
    ["plant-fmu"],
])
def test_every_command_refuses_a_system_folder_before_any_work(tmp_path, command):
    """The check every command's --out goes through (cli._check_out, first thing main does), called on
    its own: a failing check here must not let a command write into /etc as root."""
    file_out = command[0] in ("faults", "plot", "plant-fmu")
    out = {"faults": "/etc/pathfollow-29.md", "plot": "/etc/pathfollow-29.png", "plant-fmu": "/etc/pathfollow-29.fmu"}.get(command[0], "/etc")
    args = build_parser().parse_args([str(tmp_path) if a == "RUN" else a for a in command] + ["--out", out])
    assert (getattr(args, "out_kind", "dir") == "file") == file_out
    with pytest.raises(ValidationError, match="system folder"):
        _check_out(args)
