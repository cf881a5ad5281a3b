"""Per-step solve time of the MPC variants (N = 25, 50 ms sample time) on a 120 km/h lane change.

Usage: python benchmarks/bench_mpc.py [--duration 6]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "controllers"))

from pathfollow.controllers import mpc_common  # noqa: E402
from pathfollow.controllers.registry import make_controller  # noqa: E402
from pathfollow.sim.config import SimConfig  # noqa: E402
from pathfollow.sim.simulator import PlantSetup, simulate  # noqa: E402


def lane_change():
    try:
        from pathfollow.scenarios.registry import get_scenario

        return get_scenario("dlc-120").path
    except Exception:
        from test_mpc import lane_change as lc

        return lc(120.0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--variants", default="mpc,mpc-ipopt,ltv-mpc,sta")
    args = ap.parse_args()
    path = lane_change()
    rows = []
    for name in args.variants.split(","):
        try:
            c = make_controller(name)
        except ImportError:
            continue
        t0 = time.perf_counter()
        r = simulate(path, c, PlantSetup(model="linear-single-track"), SimConfig(duration=args.duration))
        wall = time.perf_counter() - t0
        st = r["step_time_us"][1:]
        info = getattr(c, "build_info", {})
        rows.append((name, np.median(st), np.percentile(st, 99), st.max(), info.get("source", "-"), info.get("compile_s", 0.0), info.get("build_s", 0.0), r.status, wall))
    print(f"{'variant':10s} {'median us':>10s} {'p99 us':>10s} {'max us':>10s} {'solver':>12s} {'compile s':>10s} {'reset s':>8s} status")
    for row in rows:
        print(f"{row[0]:10s} {row[1]:10.0f} {row[2]:10.0f} {row[3]:10.0f} {row[4]:>12s} {row[5]:10.1f} {row[6]:8.3f} {row[7]}")
    sta = [r for r in rows if r[0] == "sta"]
    if sta:
        for row in rows:
            if row[0] != "sta":
                print(f"{row[0]}/sta median ratio: {row[1] / sta[0][1]:.0f}")
    mpc_common.clear_memory_cache()


if __name__ == "__main__":
    main()
