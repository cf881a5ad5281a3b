"""Scenario build times: how long a user waits for each scenario's path before the first sample.

Each scenario of the registry is built from its defaults, and ISO 3888-1 and -2 also with the
min-curvature reference line, whose offsets come from a small optimisation cached per process. Every
build is made cold, with that cache cleared. The figure is the median of ``--repeats`` builds. It was
a timed test (under 2 s; 0.17-0.18 s here for ISO 3888-1), and a performance claim lives
here, not in a test.

    PYTHONPATH=src python benchmarks/bench_scenarios.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from pathfollow.scenarios import iso3888
from pathfollow.scenarios.registry import SCENARIOS, get_scenario


def build_time(name: str, repeats: int, **params) -> float:
    """Median seconds of a cold build of scenario ``name`` with ``params`` (the builder itself, past
    ``get_scenario``'s cache; the min-curvature cache cleared first)."""
    builder = SCENARIOS[name]
    times = []
    for _ in range(repeats):
        iso3888.min_curvature_offsets.cache_clear()
        t0 = time.perf_counter()
        builder.build(**builder.resolve(params))
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    get_scenario("dlc-120")  # imports and first-use set-up out of the figures
    print(f"cold scenario builds, median of {args.repeats}; load {os.getloadavg()[0]:.1f}, cpus {os.cpu_count()}")
    for name in sorted(SCENARIOS):
        print(f"{name:24s} {1e3 * build_time(name, args.repeats):8.1f} ms")
    for name in ("iso3888-1", "iso3888-2"):
        ms = 1e3 * build_time(name, args.repeats, reference="min-curvature", margin_m=0.07)
        print(f"{name + ' min-curvature':24s} {ms:8.1f} ms")
    print("the former timed test allowed 2 s for the min-curvature ISO 3888-1 build")


if __name__ == "__main__":
    main()
