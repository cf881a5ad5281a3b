"""Issue 11 item 5: `pathfollow plot` and `pathfollow animate` of any run."""

from __future__ import annotations

import math

import imageio.v3 as iio
import matplotlib.pyplot as plt
import numpy as np
import pytest

from pathfollow.cli import main


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "r"
    assert main(["run", "--scenario", "dlc-120", "--controller", "stanley", "--speed-kmh", "80", "--plant", "nonlinear-single-track", "--out", str(out)]) == 0
    return out


def test_plot_writes_a_png_with_every_panel(run_dir, tmp_path, capsys):
    from pathfollow.reports.run_plot import plot_run

    assert main(["plot", str(run_dir), "--out", str(tmp_path / "p.png")]) == 0
    img = iio.imread(tmp_path / "p.png")
    assert img.ndim == 3 and img.shape[0] > 900 and img.shape[1] > 900
    fig = plot_run(run_dir)
    titles = [ax.get_ylabel() for ax in fig.axes]
    assert titles == ["Y (m)", "lateral error (m)", "heading error (deg)", "road-wheel steer (deg)", "yaw rate (deg/s)", "sideslip (deg)", "speed (km/h)"]
    steer_ax = fig.axes[3]
    limits = sorted(ln.get_ydata()[0] for ln in steer_ax.get_lines() if ln.get_linestyle() == "--")
    assert limits == pytest.approx([-20.0, 20.0])  # eq. 14's angle limit, in degrees
    track = fig.axes[0]
    labels = [t.get_text() for t in track.get_legend().get_texts()]
    assert labels[0] == "reference" and "cones" in labels  # the dlc-120 path and cones rebuilt from metrics.json
    beta_labels = [t.get_text() for t in fig.axes[5].get_legend().get_texts()]
    assert beta_labels == ["true", "estimated"]
    plt.close("all")


def test_plot_run_takes_a_result_object_too(run_dir):
    import json

    import pandas as pd

    from pathfollow.reports.run_plot import plot_run

    class R:  # what pf.run(...) returns: trace as a DataFrame and metrics as a dict
        trace = pd.read_csv(run_dir / "trace.csv")
        metrics = json.loads((run_dir / "metrics.json").read_text())

    fig = plot_run(R())
    assert len(fig.axes) == 7
    np.testing.assert_allclose(fig.axes[0].get_lines()[1].get_xdata(), R.trace["x"].to_numpy())
    plt.close("all")


def test_car_outline_is_to_scale():
    from pathfollow.params.vehicle import C_CLASS
    from pathfollow.reports.run_plot import car_outline

    body, wheels = car_outline(10.0, 5.0, math.pi / 2, 0.3, C_CLASS)
    assert np.ptp(body[:, 1]) == pytest.approx(C_CLASS.length) and np.ptp(body[:, 0]) == pytest.approx(C_CLASS.width)  # heading +y
    centre = wheels[0][:4].mean(axis=0)
    assert centre == pytest.approx([10.0 - 0.5 * C_CLASS.track_front, 5.0 + C_CLASS.cg_to_front_axle])  # left front wheel
    d = wheels[0][0] - wheels[0][1]  # the wheel's long edge points along yaw + steer
    assert math.atan2(d[1], d[0]) == pytest.approx(math.pi / 2 + 0.3)


def test_animate_gif_and_mp4_have_the_frames_asked_for(run_dir, tmp_path):
    import json

    import imageio_ffmpeg

    duration = json.loads((run_dir / "metrics.json").read_text())["duration_s"]
    assert main(["animate", str(run_dir), "--out", str(tmp_path / "a.gif"), "--fps", "2", "--speedup", "2"]) == 0
    frames = iio.imread(tmp_path / "a.gif", index=None)
    assert frames.shape[0] == math.floor(duration * 2 / 2) + 1 and frames.shape[1:] == (512, 960, 3)
    assert main(["animate", str(run_dir), "--out", str(tmp_path / "a.mp4"), "--fps", "5", "--speedup", "1", "--max-frames", "12"]) == 0
    n, secs = imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "a.mp4"))
    assert n == 12 and secs == pytest.approx(12 / 5, abs=0.25)  # bounded: the speed-up grew instead
    assert not list(tmp_path.glob(".*partial*"))


def test_bad_plot_and_animate_input_exits_2(run_dir, tmp_path):
    assert main(["animate", str(run_dir), "--out", str(tmp_path / "a.avi")]) == 2
    assert main(["animate", str(run_dir), "--out", str(tmp_path / "a.gif"), "--fps", "0"]) == 2
    assert main(["plot", str(tmp_path / "nowhere")]) == 2
    assert not (tmp_path / "a.gif").exists()
