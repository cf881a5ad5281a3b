"""Cases in lockstep (issue 27, item 2): 1,000 dlc-120 sta-rate cases on the local pool, one at a time
against in lockstep, at the 1 ms plant step and at 2 ms, each beside its zero-overhead bound.

Axes: mass (5) x tyre (2) x friction (10) x speed (10) = 1,000 cases (bench_sweep.py's), sim.loop =
"compiled", run by :func:`pathfollow.experiments.executor.run_cases` (what sweep, stability, certify and
tune call) with ``lanes=1`` (each case alone through the compiled chunk runner, the loop before issue 27)
and ``lanes=8`` (blocks of cases, 8 lanes per worker, refilled as cases end); each case's metrics come
back (no trace crosses processes), no files written.

Printed per configuration: the wall time; the plant steps taken (samples x substeps, summed over the
cases); the zero-overhead bound = plant steps x one dual-track RK4 step's cost (bench_plant.per_step_cost,
measured here, now) / workers — the time the plant alone would take on this machine, so a shared
machine's noise reads off as the ratio; and that ratio. At 2 ms: the largest change of a case's max |e|
against the same case at 1 ms (the accuracy study of issue 27 item 1 is another script's; this is a check
of the figure the 2 ms run buys). The load average before and after is printed: on a shared machine the
wall time stretches with it.

Plans: sta-rate plans its reference at reset, once per path and speed (0.3-0.6 s on dlc-120), and remembers
it in the process and on disk. ``cold`` runs with an empty cache (a fresh directory): the 10 speeds' plans
are inside the clock, as in a user's first sweep; ``warm`` runs again on the plans the cold run left.

    PYTHONPATH=src nice python benchmarks/bench_lockstep.py [--workers 2] [--cases 1000] [--lanes 8] [--plant-dt 0.001 0.002] [--plans cold warm]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from pathfollow import cache
from pathfollow.experiments.case import Case
from pathfollow.experiments.executor import precompile, run_cases
from pathfollow.experiments.sweep import sweep_points
from pathfollow.sim.config import SimConfig

KEEP = ("max_abs_lateral_error_m", "status", "step_count")


def axes(n_cases: int) -> dict:
    speeds = [float(v) for v in np.linspace(80.0, 125.0, 10)]
    return {
        "plant.mass": [1270.0, 1370.0, 1470.0, 1570.0, 1670.0],
        "plant.tire": ["A", "B"],
        "plant.friction": [float(v) for v in np.round(np.linspace(0.6, 1.0, 10), 4)],
        "scenario.speed_kmh": speeds[: max(1, n_cases // 100)],
    }


def figures(output) -> dict:
    """What comes back per case: a few metrics and the plant steps it took."""
    m = output.metrics
    return {**{k: m[k] for k in KEEP}, "samples": output.result.n_samples}


def run(cases, workers: int, lanes: int, cold_plans: bool = False) -> tuple[float, list]:
    precompile(cases[:1], lanes=lanes)  # compiled code loaded (or built) before the clock starts
    if cold_plans:  # what a reset computes and remembers (sta-rate's reference plans): none on disk or in memory
        os.environ["PATHFOLLOW_CACHE_DIR"] = tempfile.mkdtemp(prefix="bench-lockstep-cache-")
        cache._ARRAYS.clear()
    t0 = time.perf_counter()
    results = run_cases(cases, workers=workers, reduce=figures, lanes=lanes)
    wall = time.perf_counter() - t0
    errors = [r for r in results if isinstance(r, BaseException)]
    if errors:
        raise errors[0]
    return wall, results


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cases", type=int, default=1000)
    parser.add_argument("--lanes", type=int, default=8)
    parser.add_argument("--plant-dt", type=float, nargs="+", default=[0.001, 0.002])
    parser.add_argument("--plant-kernel", nargs="+", default=["scalar", "lanes"], choices=["scalar", "lanes"])
    parser.add_argument("--plans", nargs="+", default=["cold", "warm"], choices=["cold", "warm"],
                        help="cold: no reference plan remembered before the clock (a fresh sweep); warm: the previous run's plans on disk")
    args = parser.parse_args()
    from bench_plant import lanes_step_cost, per_step_cost  # benchmarks/ is this script's own folder

    print(f"cases: {args.cases} (dlc-120, sta-rate, dual-track; mass x tyre x friction x speed; sim.loop = compiled), workers: {args.workers},"
          f" cpus: {os.cpu_count()}")
    reference = None
    by_kernel: dict = {}
    for plant_dt in args.plant_dt:
        for kernel in args.plant_kernel:
            base = Case(scenario="dlc-120", controller="sta-rate", plant="dual-track",
                        sim=SimConfig(loop="compiled", plant_dt=plant_dt, plant_kernel=kernel))
            cases = [p.case for p in sweep_points(base, axes(args.cases))][: args.cases]
            substeps = base.sim.substeps
            # the lanes kernel runs cars in blocks: one car per batch would be a block of padding
            widths = (args.lanes,) if kernel == "lanes" else tuple(dict.fromkeys((1, args.lanes)))
            for lanes, plans in ((w, p) for w in widths for p in args.plans):
                load = os.getloadavg()[0]
                wall, results = run(cases, args.workers, lanes, cold_plans=plans == "cold")
                # one plant step's cost measured after the run, on the same machine's present load
                step_us = lanes_step_cost() if kernel == "lanes" else per_step_cost("dual-track")
                plant_steps = sum(r["samples"] for r in results) * substeps
                bound = plant_steps * step_us * 1e-6 / args.workers
                statuses = {s: sum(r["status"] == s for r in results) for s in sorted({r["status"] for r in results})}
                print(f"plant_dt {1e3 * plant_dt:g} ms, plant_kernel {kernel}, lanes {lanes}, plans {plans}: wall {wall:.2f} s ({len(cases) / wall:.0f} cases/s,"
                      f" {60 * len(cases) / wall:.0f}/min); plant steps {plant_steps:,} x {step_us:.2f} us / {args.workers} cores = bound {bound:.2f} s;"
                      f" wall / bound {wall / bound:.2f}; load {load:.1f} -> {os.getloadavg()[0]:.1f}; {statuses}")
                e = np.array([r["max_abs_lateral_error_m"] for r in results], dtype=float)
                if reference is None:
                    reference = (plant_dt, e)
                elif reference[0] != plant_dt:
                    d = np.abs(e - reference[1])
                    print(f"  max |e| against plant_dt {1e3 * reference[0]:g} ms: largest change {1e3 * np.nanmax(d):.2f} mm, median"
                          f" {1e3 * np.nanmedian(d):.3f} mm (case {int(np.nanargmax(d))}: {reference[1][int(np.nanargmax(d))]:.4f} -> "
                          f"{e[int(np.nanargmax(d))]:.4f} m)")
                other = by_kernel.get(plant_dt)
                if other is not None and other[0] != kernel:
                    d = np.abs(e - other[1])
                    same = sum(a == b for a, b in zip((r["status"] for r in results), other[2]))
                    print(f"  max |e| against plant_kernel {other[0]} at this step: largest change {np.nanmax(d):.2e} m; same status in {same} of"
                          f" {len(results)} cases")
                by_kernel.setdefault(plant_dt, (kernel, e, [r["status"] for r in results]))
    print("target (issue 27): 1,000 cases <= 6 s on 2 cores")


if __name__ == "__main__":
    main()
