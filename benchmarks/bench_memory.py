"""Peak memory of one long `pathfollow run`: the trace streams to disk, memory stays bounded.

Issue 14 item 11: a 200 km path at 20 km/h (36,000 s simulated, 3.6 million controller
samples at 10 ms) must run with a peak RSS <= 400 MB. The path is a gently curving
waypoint CSV (a point every 50 m, curvature below 0.0001 1/m, arc length just under 200 km, the path limit); the run is the CLI's own
(`python -m pathfollow.cli run --path ... --speed-kmh 20 --controller stanley`) in a
child process, whose peak RSS is read from getrusage(RUSAGE_CHILDREN).

Run: python benchmarks/bench_memory.py [--length-km 200] [--speed-kmh 20] [--plant dual-track]
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LIMIT_MB = 400.0


def write_path(filename: Path, length_m: float, spacing_m: float = 50.0) -> None:
    n = int(length_m / spacing_m) + 1
    lines = ["x,y"]
    for i in range(n):
        x = i * spacing_m
        y = 10.0 * math.sin(2.0 * math.pi * x / 2000.0)  # peak curvature 10*(2pi/2000)^2 = 0.0001 1/m; arc 1.00025x
        lines.append(f"{x:.3f},{y:.6f}")
    filename.write_text("\n".join(lines) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--length-km", type=float, default=200.0)
    ap.add_argument("--speed-kmh", type=float, default=20.0)
    ap.add_argument("--plant", default="dual-track")
    ap.add_argument("--controller", default="stanley")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path_file = Path(tmp) / "long.csv"
        write_path(path_file, a.length_km * 1000.0 / 1.0003)  # arc length just under length_km (the path limit is 200 km)
        out = Path(tmp) / "run"
        cmd = [sys.executable, "-m", "pathfollow.cli", "run", "--path", str(path_file), "--speed-kmh", str(a.speed_kmh),
               "--controller", a.controller, "--plant", a.plant, "--out", str(out)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0  # kB on Linux
        if proc.returncode != 0:
            print(proc.stdout, proc.stderr, file=sys.stderr)
            raise SystemExit(f"run failed with exit status {proc.returncode}")
        trace = out / "trace.csv"
        rows = sum(1 for _ in trace.open()) - 1
        print(proc.stdout.strip().splitlines()[2] if len(proc.stdout.splitlines()) > 2 else proc.stdout.strip())
        print(f"path {a.length_km:g} km at {a.speed_kmh:g} km/h ({a.plant}, {a.controller}): {rows} trace rows, "
              f"trace.csv {os.path.getsize(trace) / 1e6:.0f} MB, wall {wall:.0f} s")
        print(f"peak RSS {peak_mb:.0f} MB (limit {LIMIT_MB:.0f} MB): {'ok' if peak_mb <= LIMIT_MB else 'OVER'}")


if __name__ == "__main__":
    main()
