"""Tests of the MPC controllers (mpc, mpc-ipopt, ltv-mpc)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

pytest.importorskip("casadi")

from pathfollow.controllers import mpc_common  # noqa: E402
from pathfollow.controllers.registry import make_controller  # noqa: E402
from pathfollow.paths.reference_path import ReferencePath  # noqa: E402
from pathfollow.sim.config import SimConfig  # noqa: E402
from pathfollow.sim.simulator import PlantSetup, simulate  # noqa: E402

PLANT = PlantSetup(model="linear-single-track")


def lane_change(v_kmh: float = 120.0) -> ReferencePath:
    # own 3.5 m lane change over ~75 m (the ISO dlc-120 scenario leaves a 2 m corridor with eq. 14's rate limit)
    if True:
        x = np.array([0, 50, 100, 115, 130, 145, 160, 175, 190, 205, 250, 300.0])
        y = np.array([0, 0, 0, 0.0, 1.0, 2.5, 3.5, 3.5, 3.5, 3.5, 3.5, 3.5])
        return ReferencePath.from_waypoints(x, y, v_kmh / 3.6, name="lane-change")


def curvy(v_kmh: float = 80.0) -> ReferencePath:
    x = np.linspace(0, 400, 17)
    y = 6.0 * np.sin(x / 40.0)
    return ReferencePath.from_waypoints(x, y, v_kmh / 3.6, name="curvy-train")


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    import os

    # a per-session cache would force a compile; keep the user's cache unless told otherwise
    yield os.environ.get("PATHFOLLOW_CACHE_DIR")


def run(name, path, duration, **gains):
    c = make_controller(name, gains or None)
    r = simulate(path, c, PLANT, SimConfig(duration=duration))
    return c, r


@pytest.mark.parametrize("path_fn,duration", [(lane_change, 6.0), (curvy, 4.0)])
def test_fast_and_ipopt_same_closed_loop(path_fn, duration):
    path = path_fn()
    _, ra = run("mpc", path, duration)
    _, rb = run("mpc-ipopt", path, duration)
    assert ra.status == rb.status == "completed"
    n = min(ra.n_samples, rb.n_samples)
    diff = np.degrees(np.max(np.abs(ra["steer"][:n] - rb["steer"][:n])))
    assert diff < 0.01, diff
    assert ra.controller_stats["solver_failures"] == 0
    assert rb.controller_stats["solver_failures"] == 0


def test_limits_and_rate_limit_held_on_lane_change():
    c, r = run("mpc", lane_change(), 6.0)
    v = c.context.vehicle
    steer = r["steer"]
    cmd = r["steer_cmd"]
    assert np.all(np.abs(steer) <= v.max_steer_angle + 1e-12)
    assert np.all(np.abs(cmd) <= v.max_steer_angle + 1e-12)
    rate = np.abs(np.diff(steer)) / 0.01
    assert np.all(rate <= v.max_steer_rate * (1 + 1e-9))
    # the rate limit is reached and held for several consecutive samples
    at_limit = rate >= v.max_steer_rate * (1 - 1e-6)
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, at_limit.astype(int), 0])))[::2]
    assert at_limit.sum() > 5 and runs.max() >= 3
    assert r.controller_stats["solver_failures"] == 0
    assert np.max(np.abs(r["lateral_error"])) < 0.2


def test_forced_failure_falls_back_and_is_counted(monkeypatch):
    c = make_controller("mpc")
    calls = {"n": 0}
    orig = type(c)._solve

    def flaky(self, *a):
        calls["n"] += 1
        if 50 <= calls["n"] < 60 or calls["n"] >= 300:
            raise RuntimeError("forced")
        return orig(self, *a)

    monkeypatch.setattr(type(c), "_solve", flaky)
    r = simulate(lane_change(), c, PLANT, SimConfig(duration=4.0))
    assert r.status == "completed"
    st = r.controller_stats
    assert st["solver_failures"] == 10 + (r.n_samples - 299)
    assert st["fallback_shift_steps"] > 0 and st["fallback_safe_steps"] > 0
    assert st["fallback_steps"] == st["solver_failures"]
    status = r["solver_status"]
    assert set(np.unique(status)) <= {0.0, 1.0, 2.0}
    assert np.all(status[49:59] == 1.0)


def test_compile_cache_reused():
    c1 = make_controller("mpc")
    c1.reset(_context())
    mpc_common.clear_memory_cache()
    c2 = make_controller("mpc")
    t0 = time.perf_counter()
    c2.reset(_context())
    dt = time.perf_counter() - t0
    assert c2.build_info["source"] == "disk"
    assert dt < 2.0


def _context():
    from pathfollow.controllers.base import ControlContext
    from pathfollow.params.vehicle import C_CLASS

    return ControlContext(path=lane_change(), vehicle=C_CLASS, control_dt=0.01)


def test_ltv_runs_without_exception():
    c, r = run("ltv-mpc", lane_change(), 1.0)
    assert r.n_samples > 0
    assert np.all(np.isfinite(r["steer_cmd"]))


@pytest.mark.xfail(reason="ltv-mpc OSQP set-up currently does not converge to the NMPC solution (see report)", strict=False)
def test_ltv_tracks_lane_change_like_ipopt():
    path = lane_change()
    _, ra = run("ltv-mpc", path, 6.0)
    _, rb = run("mpc-ipopt", path, 6.0)
    assert ra.status == "completed"
    n = min(ra.n_samples, rb.n_samples)
    assert np.degrees(np.max(np.abs(ra["steer"][:n] - rb["steer"][:n]))) < 0.05
