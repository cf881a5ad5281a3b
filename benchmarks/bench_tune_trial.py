"""Cost of one tuning trial (curvy + slalom, eq14) per controller, and what `reproduce --tuned` costs.

Usage: python benchmarks/bench_tune_trial.py [BUDGET] [CORES]

Each controller is run once on each training scenario to warm up (compilation, MPC
library load), then timed over ``REPEATS`` runs. The estimate of `reproduce --tuned` is
3 readings x sum over controllers of (BUDGET trials + the final scoring of defaults and
tuned gains on the four scenarios), divided by CORES (perfect parallel speed-up: an
optimistic bound, batches of 4 trials x 2 scenarios keep at most 8 workers busy). The runs use
the default gains: a controller whose defaults leave the road early (SMC, STA under eq14)
shows a cheaper trial than its completing trials cost.
"""

from __future__ import annotations

import os
import sys
import time

from pathfollow.experiments.case import Case, run_case
from pathfollow.experiments.readings import READINGS, apply_reading
from pathfollow.experiments.reproduce import REPRODUCE_CONTROLLERS
from pathfollow.experiments.tuned_table import DEFAULT_BUDGET, TUNE_TEST, TUNE_TRAIN

REPEATS = 2


def seconds(controller: str, scenario: str) -> float:
    case = apply_reading(Case(scenario=scenario, controller=controller), "eq14")
    run_case(case)  # warm-up
    t0 = time.process_time()
    for _ in range(REPEATS):
        run_case(case)
    return (time.process_time() - t0) / REPEATS


def main() -> None:
    budget = int(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_BUDGET
    cores = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; CPU seconds per run (process time, after a warm-up)")
    total = 0.0
    for name in REPRODUCE_CONTROLLERS:
        cost = {s: seconds(name, s) for s in (*TUNE_TRAIN, *TUNE_TEST)}
        trial = sum(cost[s] for s in TUNE_TRAIN)
        final = 2 * sum(cost.values())
        total += len(READINGS) * (budget * trial + final)
        print(f"{name:<9} trial {trial:6.2f} s  (" + ", ".join(f"{s} {v:.2f} s" for s, v in cost.items()) + f"); budget {budget}: {budget * trial + final:6.0f} s per reading")
    print(f"reproduce --tuned, budget {budget}, {len(READINGS)} readings: {total:.0f} CPU s, >= {total / cores / 60:.1f} min on {cores} idle cores")


if __name__ == "__main__":
    main()
