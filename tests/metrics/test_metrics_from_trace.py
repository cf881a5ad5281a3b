"""IATE, IAPE and IASA of metrics.json recomputed from trace.csv by an independent integration."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import simpson

from pathfollow.cli import main


def test_iate_iape_iasa_recomputed_from_trace(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "--scenario", "dlc-120", "--speed-kmh", "70", "--plant", "linear-single-track", "--controller", "sta",
                 "--initial-offset-m", "0.2", "--out", str(out)]) == 0
    trace = pd.read_csv(out / "trace.csv")
    m = json.loads((out / "metrics.json").read_text())
    t = trace["t"].to_numpy() - trace["t"].iloc[0]
    # e_yawrate = yaw rate - vx*kappa(s) (eq. 7), from the raw columns, not from yaw_rate_ref
    err = np.abs(trace["lateral_error"]) + np.abs(trace["yaw_rate"] - trace["vx"] * trace["curvature"])
    steer = np.abs(trace["steer"].to_numpy())
    # Simpson's rule (an independent, higher-order integrator) against the trapezoid of the metrics module
    assert m["iate"] == pytest.approx(simpson(err, x=t), rel=2e-3)
    assert m["iape"] == pytest.approx(simpson(t * err, x=t), rel=2e-3)
    assert m["iasa"] == pytest.approx(simpson(steer, x=t), rel=2e-3)
    duration = t[-1]
    ne, ns = m["iwpei_norm_error"], m["iwpei_norm_steer"]
    iwpei = (m["iate"] / (ne * duration) + m["iape"] / (ne * duration**2) + m["iasa"] / (ns * duration)) / 3.0
    assert m["iwpei"] == pytest.approx(iwpei, rel=1e-9)
