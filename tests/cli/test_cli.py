"""The CLI contracts: commands, options, files, JSON keys and exit codes."""

import json
import subprocess
import sys

import pandas as pd
import pytest

from pathfollow.cli import main

TRACE_COLUMNS = ["t", "s", "x", "y", "yaw", "vx", "vy", "yaw_rate", "beta", "steer_cmd", "steer", "lateral_error", "heading_error",
                 "lateral_error_rate", "curvature", "yaw_rate_ref", "ay", "step_time_us"]
METRIC_KEYS = ["completed", "status", "sim_time_s", "wall_time_s", "max_abs_lateral_error_m", "rms_lateral_error_m", "config", "version",
               "iate", "iape", "iasa", "iwpei", "iwpei_norm_error", "iwpei_norm_steer", "steer_tv_per_s", "cone_hits",
               "step_time_median_us", "step_time_p99_us", "step_time_max_us", "solver_failures", "seed"]


def test_run_writes_trace_and_metrics(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", "--scenario", "dlc-120", "--controller", "pure-pursuit", "--plant", "linear-single-track", "--speed-kmh", "60",
               "--initial-offset-m", "0.3", "--seed", "3", "--out", str(out)])
    assert rc == 0
    trace = pd.read_csv(out / "trace.csv")
    assert set(TRACE_COLUMNS) <= set(trace.columns)
    metrics = json.loads((out / "metrics.json").read_text())
    for key in METRIC_KEYS:
        assert key in metrics, key
    assert metrics["config"]["controller"] == "pure-pursuit"
    assert metrics["config"]["sim"]["seed"] == 3
    assert metrics["seed"] == 3
    assert trace["lateral_error"].iloc[0] == pytest.approx(0.3)
    assert "pure-pursuit" in capsys.readouterr().out


def test_run_from_csv_path(tmp_path):
    csv = tmp_path / "p.csv"
    csv.write_text("x,y\n0,0\n40,0\n80,2\n120,4\n160,4\n")
    out = tmp_path / "run"
    assert main(["run", "--path", str(csv), "--speed-kmh", "50", "--controller", "pure-pursuit", "--plant", "linear-single-track", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "completed"


def test_failed_run_is_a_result_exit_0(tmp_path):
    """A run that physics forbids: a 50 m circle at 120 km/h on mu = 0.3 needs v^2/R = 22.2 m/s^2
    against mu*g = 2.94 m/s^2 of grip. The car drifts out at least as fast as
    e(t) >= (v^2/R - mu*g) t^2 / 2, so it passes the 2 m off-path limit by t* = sqrt(4/(v^2/R - mu*g))."""
    out = tmp_path / "run"
    rc = main(["run", "--scenario", "circle", "--speed-kmh", "120", "--mu", "0.3", "--controller", "stanley",
               "--plant", "nonlinear-single-track", "--out", str(out)])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    v, radius, mu_g = 120 / 3.6, 50.0, 0.3 * 9.80665
    t_star = (4.0 / (v**2 / radius - mu_g)) ** 0.5  # 0.455 s
    assert m["status"] == "off-path" and m["completed"] is False, m["status"]
    assert 2.0 < m["max_abs_lateral_error_m"] < 2.5
    assert m["sim_time_s"] <= t_star + 0.02, (m["sim_time_s"], t_star)  # + two control periods of detection
    trace = pd.read_csv(out / "trace.csv")
    assert trace["t"].iloc[-1] == pytest.approx(m["sim_time_s"], abs=0.011)
    assert abs(trace["lateral_error"].iloc[-1]) > 2.0


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--scenario", "nope"], "scenario"),
        (["--scenario", "dlc-120", "--mass", "-1"], "--mass"),
        (["--scenario", "dlc-120", "--mu", "nan"], "--mu"),
        (["--scenario", "dlc-120", "--tire", "C"], "tire"),
        (["--scenario", "dlc-120", "--plant", "quad-track"], "plant"),
        (["--scenario", "dlc-120", "--control-dt", "0.0015"], "control_dt"),
        (["--scenario", "dlc-120", "--gain", "nonsense=1"], "nonsense"),
        (["--scenario", "dlc-120", "--gain", "lookahead_time"], "--gain"),
        (["--path", "/no/such/file.csv"], "--path"),
    ],
)
def test_bad_input_exit_2_names_field(tmp_path, capsys, args, needle):
    rc = main(["run", *args, "--controller", "pure-pursuit", "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err
    assert needle in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x" / "metrics.json").exists()


def test_argparse_errors_exit_2():
    proc = subprocess.run([sys.executable, "-m", "pathfollow.cli", "run", "--controller", "sta"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr


def test_scenario_list_and_export(tmp_path, capsys):
    assert main(["scenario", "list"]) == 0
    listing = capsys.readouterr().out
    for name in ("handling", "iso3888-1", "dlc-120", "iso3888-2", "circle", "slalom"):
        assert name in listing
    assert main(["scenario", "export", "iso3888-1", "--out", str(tmp_path)]) == 0
    path = pd.read_csv(tmp_path / "path.csv")
    assert list(path.columns) == ["s", "x", "y", "heading", "kappa", "v_mps"]
    cones = pd.read_csv(tmp_path / "cones.csv")
    assert list(cones.columns)[:3] == ["x", "y", "side"]
    assert main(["scenario", "export", "circle", "--param", "radius_m=50", "--out", str(tmp_path / "c")]) == 0
    circ = pd.read_csv(tmp_path / "c" / "path.csv")
    assert circ["kappa"].mean() == pytest.approx(0.02, rel=1e-3)


def test_controllers_listing(capsys):
    assert main(["controllers", "--json"]) == 0
    entries = json.loads(capsys.readouterr().out)
    names = {e["name"] for e in entries}
    assert {"pure-pursuit", "stanley", "smc", "sta", "sta-literal", "lqr"} <= names
    pp = next(e for e in entries if e["name"] == "pure-pursuit")
    assert all(p["unit"] for p in pp["parameters"])


def _bounds_27_41(l1, l2, xi):
    printed = ((l1 + l2**2 - 2 * xi) ** 2 - 8 * l2**2 * xi) / (4 * l1 * l2)  # eq. 41 as printed
    derived = ((l1 + l2**2 + 2 * xi) ** 2 - 8 * l2**2 * xi) / (4 * l1 * l2)  # from Q12 of eqs. 39/40
    return printed, derived


def _q11_derived(l1, l2, k1, k2, sigma):
    return 2 * (l1 + l2**2) * k1 - 4 * l2 * k2 + 4 * l2 * sigma


def _check_gains_report(r, k1, k2):
    import numpy as np

    l1 = l2 = 1.2
    xi = 5.0
    assert r["gains"] == {"k1": k1, "k2": k2, "lambda1": l1, "lambda2": l2, "xi_plus": xi}
    rel = r["k2_relation"]
    assert rel["required_k2"] == pytest.approx(0.5 * l2 * k1) and rel["used_k2"] == k2
    assert rel["holds"] is (abs(k2 - 0.5 * l2 * k1) < 1e-9)
    printed, derived = _bounds_27_41(l1, l2, xi)
    c = r["condition_27_41"]
    assert c["as_printed"]["bound"] == pytest.approx(printed) and c["as_printed"]["bound_positive"] is (printed > 0)
    assert c["as_printed"]["satisfied"] is False  # the printed bound is negative: eq. 41's "> 0" fails
    assert c["derived"]["bound"] == pytest.approx(derived) and c["derived"]["satisfied"] is (k1 > derived)
    assert "- 2 xi+" in c["derived"]["misprint"] and "+ 2 xi+" in c["derived"]["misprint"]
    q = r["Q_eq39"]
    for entry, sigma in zip(q["derived"], (-xi, 0.0, xi)):
        m = np.array(entry["matrix"])
        assert m[0, 0] == pytest.approx(_q11_derived(l1, l2, k1, k2, sigma)), entry["name"]
        assert m[0, 1] == m[1, 0]
        eig = np.linalg.eigvalsh(m)
        assert entry["eigenvalues"] == pytest.approx(sorted(eig))
        assert entry["positive_definite"] is bool(eig.min() > 0)
    assert q["as_printed"]["matrix"][0][0] == pytest.approx(2 * l1 + 2 * l2**2 * k1 - 4 * l2 * k2 + 4 * l2 * xi)  # k1 missing on l1
    assert "k1 missing on l1" in q["misprint"]
    mo = r["moreno_osorio"]
    assert mo["k2_min"] == pytest.approx(xi + 2 * xi**2 / k1**2)


def test_gains_json_reports_the_paper_misprints(capsys):
    assert main(["gains", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    _check_gains_report(report, 4.5, 5.0)
    assert report["k2_relation"]["required_k2"] == pytest.approx(2.7)  # against the paper's k2 = 5
    assert report["condition_27_41"]["derived"]["satisfied"] is False  # 4.5 < 17.74: the paper's gains miss it
    assert main(["gains", "--k1", "30", "--k2", "18", "--json"]) == 0
    other = json.loads(capsys.readouterr().out)
    _check_gains_report(other, 30.0, 18.0)
    assert other["k2_relation"]["holds"] is True and other["condition_27_41"]["derived"]["satisfied"] is True


def test_faults_list(capsys):
    assert main(["faults", "list"]) == 0
    out = capsys.readouterr().out
    for name in ("sensor-noise", "sensor-bias", "delay", "dropout", "actuator-lag", "rate-fault", "stuck", "mu-step", "split-mu", "crosswind", "mass-step"):
        assert name in out


def test_run_with_faults(tmp_path):
    out = tmp_path / "f"
    rc = main(["run", "--scenario", "dlc-120", "--speed-kmh", "60", "--plant", "linear-single-track", "--controller", "stanley",
               "--fault", "delay:latency=0.03", "--fault", "crosswind:force=800", "--out", str(out)])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["config"]["faults"] == ["delay:latency=0.03", "crosswind:force=800"]
    assert main(["run", "--scenario", "dlc-120", "--controller", "stanley", "--fault", "dropout:probability=3", "--out", str(out)]) == 2


def test_metrics_listing_reads_the_registry(capsys):
    from pathfollow.metrics.registry import METRICS

    assert main(["metrics", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [m["name"] for m in data["metrics"]] == list(METRICS)
    iwpei = next(m for m in data["metrics"] if m["name"] == "iwpei")
    assert iwpei["unit"] == "-" and iwpei["aggregate"] == "index" and "eq. 50" in iwpei["description"]
    assert data["views"]["compare"][:2] == ["status", "iwpei"]
    assert main(["metrics"]) == 0
    assert "max_abs_lateral_error_m" in capsys.readouterr().out


def test_experiment_commands_are_always_present():
    from pathfollow.cli import build_parser

    sub = next(a for a in build_parser()._actions if getattr(a, "choices", None) and "run" in a.choices)
    assert {"compare", "robustness", "reproduce", "sweep", "faults", "metrics"} <= set(sub.choices)
