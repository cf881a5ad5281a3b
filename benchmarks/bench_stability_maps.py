"""Wall time of the full stability maps of every registered controller but the MPCs (issue 27: <= 60 s
on 2 cores), beside its zero-overhead bound.

One fresh ``pathfollow stability --controllers ALL --out TMP --workers W`` (nothing to resume; the
compiled kernels from the on-disk cache, as a user's second run finds them; one warm-up run of the
quick grid first), timed from start to exit. The bound is the plant steps the cells took (each
cell's simulated time over the plant step, from stability.csv) times one dual-track RK4 step's cost
measured on the same machine (bench_plant.per_step_cost) over the workers: what the wall time would
be with no controller, no Python and no I/O. On a machine shared with other work the figures are
upper bounds; the load average is printed beside them.

Run: python benchmarks/bench_stability_maps.py [--workers 2] [--controllers a,b,...] [--plant-kernel scalar|lanes]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

MPC_FAMILY = ("mpc", "ltv-mpc", "mpc-ipopt", "mpc-sqp")


def controllers() -> list[str]:
    from pathfollow.controllers.registry import CONTROLLERS

    return [name for name in CONTROLLERS.names() if name not in MPC_FAMILY and "mpc" not in name]


def stability(names: list[str], workers: int, out: Path, quick: bool = False, plant_kernel: str = "scalar") -> float:
    cmd = [sys.executable, "-m", "pathfollow", "stability", "--controllers", ",".join(names), "--out", str(out), "--workers", str(workers),
           "--plant-kernel", plant_kernel]
    t0 = time.perf_counter()
    subprocess.run(cmd + (["--quick"] if quick else []), check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--controllers", help="comma-separated (default: every registered one but the MPCs)")
    ap.add_argument("--plant-kernel", default="scalar", choices=["scalar", "lanes"], help="the cells' sim.plant_kernel")
    args = ap.parse_args()
    names = args.controllers.split(",") if args.controllers else controllers()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_plant import lanes_step_cost, per_step_cost

    from pathfollow.sim.config import SimConfig

    plant_dt = SimConfig().plant_dt
    with tempfile.TemporaryDirectory() as tmp:
        stability(names, args.workers, Path(tmp) / "warm-up", quick=True, plant_kernel=args.plant_kernel)
        load = os.getloadavg()[0]
        wall = stability(names, args.workers, Path(tmp) / "maps", plant_kernel=args.plant_kernel)
        table = pd.read_csv(Path(tmp) / "maps" / "stability.csv")
    step_us = lanes_step_cost() if args.plant_kernel == "lanes" else per_step_cost("dual-track")
    plant_steps = float((table["sim_time_s"] / plant_dt).sum())
    bound = plant_steps * step_us * 1e-6 / args.workers
    print(f"controllers: {', '.join(names)} ({len(names)}); cells: {len(table)}; workers: {args.workers}, cpus: {os.cpu_count()}")
    print(f"full stability maps: wall {wall:.1f} s; plant steps {plant_steps:,.0f} x {step_us:.2f} us / {args.workers} cores = bound {bound:.1f} s;"
          f" wall / bound {wall / bound:.2f}; load {load:.1f} -> {os.getloadavg()[0]:.1f}; plant step {1e3 * plant_dt:g} ms;"
          f" plant_kernel {args.plant_kernel}")
    print("target (issue 27): <= 60 s on 2 cores")


if __name__ == "__main__":
    main()
