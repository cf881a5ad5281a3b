"""Issue 11 item 1: speed units in path files, cones carried along, the export -> run round trip."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pandas as pd
import pytest

from pathfollow.cli import main
from pathfollow.errors import ValidationError
from pathfollow.paths.builders import PathFileWarning
from pathfollow.paths.reference_path import ReferencePath

RUN_ONLY = ("wall_time_s", "real_time_factor", "created_unix", "config")  # wall-clock figures and the case's own spelling


def _metrics(run_dir):
    m = json.loads((run_dir / "metrics.json").read_text())
    return {k: v for k, v in m.items() if k not in RUN_ONLY and not k.startswith("step_time")}


def test_export_then_run_replays_dlc120_exactly(tmp_path, capsys):
    assert main(["scenario", "export", "dlc-120", "--out", str(tmp_path / "dlc")]) == 0
    path = pd.read_csv(tmp_path / "dlc" / "path.csv")
    assert list(path.columns) == ["s", "x", "y", "heading", "kappa", "v_mps"]
    assert np.allclose(path["v_mps"], 120 / 3.6, rtol=0, atol=1e-12)  # m/s, not km/h: 33.33, not 120
    cones = pd.read_csv(tmp_path / "dlc" / "cones.csv")
    assert len(cones) > 10
    capsys.readouterr()

    assert main(["run", "--path", str(tmp_path / "dlc" / "path.csv"), "--controller", "stanley", "--out", str(tmp_path / "file")]) == 0
    err = capsys.readouterr().err
    assert f"cones from {tmp_path / 'dlc' / 'cones.csv'}" in err  # picked up beside the path, and said
    assert main(["run", "--scenario", "dlc-120", "--controller", "stanley", "--out", str(tmp_path / "builtin")]) == 0
    replay, builtin = _metrics(tmp_path / "file"), _metrics(tmp_path / "builtin")
    assert replay == builtin  # same path samples, speed profile and cones: the same run, to the last digit
    assert builtin["cone_hits"] > 0  # stanley spins at 120 km/h and takes cones with it: the cones were checked

    trace_file = pd.read_csv(tmp_path / "file" / "trace.csv")
    trace_builtin = pd.read_csv(tmp_path / "builtin" / "trace.csv")
    assert np.array_equal(trace_file["vx"].to_numpy(), trace_builtin["vx"].to_numpy())


def test_cones_option_and_no_cones(tmp_path, capsys):
    main(["scenario", "export", "dlc-120", "--out", str(tmp_path / "dlc")])
    alone = tmp_path / "alone"
    alone.mkdir()
    (alone / "path.csv").write_text((tmp_path / "dlc" / "path.csv").read_text())
    capsys.readouterr()
    assert main(["run", "--path", str(alone / "path.csv"), "--controller", "stanley", "--out", str(tmp_path / "none")]) == 0
    assert "cones from" not in capsys.readouterr().err
    assert json.loads((tmp_path / "none" / "metrics.json").read_text())["cone_hits"] is None  # no cones: no count, not zero
    assert main(["run", "--path", str(alone / "path.csv"), "--cones", str(tmp_path / "dlc" / "cones.csv"), "--controller", "stanley",
                 "--out", str(tmp_path / "given")]) == 0
    assert json.loads((tmp_path / "given" / "metrics.json").read_text())["cone_hits"] > 0
    assert main(["run", "--scenario", "dlc-120", "--cones", str(tmp_path / "dlc" / "cones.csv"), "--controller", "stanley", "--out", str(tmp_path / "x")]) == 2
    assert "--cones" in capsys.readouterr().err


def _write(tmp_path, name, column, values):
    x = np.linspace(0.0, 200.0, 21)
    frame = pd.DataFrame({"x": x, "y": 5.0 * np.sin(x / 40.0), column: values})
    frame.to_csv(tmp_path / name, index=False)
    return tmp_path / name


def test_speed_headers(tmp_path):
    kmh = np.linspace(40.0, 80.0, 21)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # explicit headers give no warning
        a = ReferencePath.from_csv(_write(tmp_path, "a.csv", "v_kmh", kmh))
        b = ReferencePath.from_csv(_write(tmp_path, "b.csv", "v_mps", kmh / 3.6))
    with pytest.warns(PathFileWarning, match="v_kmh.*v_mps"):
        c = ReferencePath.from_csv(_write(tmp_path, "c.csv", "v", kmh))
    assert a.speed[0] == pytest.approx(40 / 3.6) and a.speed[-1] == pytest.approx(80 / 3.6)
    assert np.allclose(a.speed, b.speed, atol=1e-12) and np.allclose(a.speed, c.speed, atol=1e-12)
    both = tmp_path / "both.csv"
    pd.DataFrame({"x": [0, 10, 20], "y": [0, 0, 0], "v_kmh": [50] * 3, "v_mps": [14] * 3}).to_csv(both, index=False)
    with pytest.raises(ValidationError, match="one speed column"):
        ReferencePath.from_csv(both)


def test_bare_v_warns_in_one_line(tmp_path, capsys):
    f = _write(tmp_path, "p.csv", "v", np.full(21, 50.0))
    assert main(["run", "--path", str(f), "--controller", "stanley", "--out", str(tmp_path / "r")]) == 0
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    assert len(lines) == 1 and lines[0].startswith("pathfollow: warning: p.csv: column 'v' read as km/h") and "v_mps" in lines[0]
    trace = pd.read_csv(tmp_path / "r" / "trace.csv")
    assert trace["vx"].iloc[0] == pytest.approx(50 / 3.6, rel=1e-3)
