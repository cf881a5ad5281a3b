"""Wall time of `pathfollow certify` per controller: the full battery and --quick, each alone, in a new process.

Each run is a fresh `pathfollow certify --controller NAME --out TMP --workers W [--quick]` (nothing to
resume, compiled kernels and the MPC's solver from the on-disk cache, as a user's second run
finds them), timed from start to exit; the cell count is read from its scorecard.json. The
issue's budget: --quick about 2 minutes and the full battery <= 15 minutes per controller on 2
cores. On a machine shared with other work the figures are upper bounds.

Run: python benchmarks/bench_certify.py [--controllers stanley,lqr,mpc,sta-rate] [--workers 2] [--only quick|full]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one(controller: str, quick: bool, workers: int) -> tuple[float, int, int]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cert"
        cmd = [sys.executable, "-m", "pathfollow.cli", "certify", "--controller", controller, "--out", str(out), "--workers", str(workers)]
        t0 = time.perf_counter()
        subprocess.run(cmd + (["--quick"] if quick else []), check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        card = json.loads((out / "scorecard.json").read_text())["controllers"][controller]
        return wall, card["n_cells"], card["n_pass"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default="stanley,lqr,mpc,sta-rate")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", choices=("quick", "full"))
    args = ap.parse_args()
    print(f"{'controller':12s} {'battery':8s} {'cells':>6s} {'passed':>7s} {'wall s':>8s}")
    for name in args.controllers.split(","):
        for quick in (True, False):
            if args.only and args.only != ("quick" if quick else "full"):
                continue
            wall, n, k = one(name, quick, args.workers)
            print(f"{name:12s} {'quick' if quick else 'full':8s} {n:6d} {k:7d} {wall:8.1f}", flush=True)


if __name__ == "__main__":
    main()
