"""A 1,000-case sweep of dlc-120 with sta-rate on the dual-track plant: wall time and overhead.

Axes: mass (5) x tyre (2) x friction (10) x speed (10) = 1,000 cases, run through the
same code as `pathfollow sweep` (execute_sweep: a fresh output folder, every case
committed as it finishes, results.parquet at the end) on the local process pool, with
`sim.loop = "compiled"` (observer, controller and plant in one compiled loop, the Python
loop's results bit for bit; `--loop python` measures the Python loop).

Printed: the sweep's wall time from the call to the written tables; the cases' own
simulation time (the wall time of each case's simulator call, summed: the controller's and
observer's set-up, the loop and the trace's assembly; the loop alone is printed beside it); the time the workers spent
per case (building the case, simulating, scoring); and the overhead,
    overhead = (workers x wall time - simulation time) / simulation time,
i.e. everything that is not simulating, on every core, against the simulation itself.
Targets (issue 12): 1,000 cases in <= 15 s, overhead <= 10 %.

On a shared machine wall times stretch with the load (printed), so the same overhead is also
given in CPU time, which the load hardly changes: the CPU time of the whole sweep (this
process and its workers) against the simulator's CPU time per case, measured on every 13th
case run again alone in this process (workers = the case's building, simulating, scoring and
transfer; parent = dispatch, commits and the tables). Every 13th, not every 10th: the speed axis
has 10 values and is the innermost, so every 10th case was always the slowest speed.

Machines differ: what a case costs is almost all the plant (40 dual-track right-hand sides per
10 ms sample), so the script also times the dual-track RK4 step as `bench_plant.py` does and
prints the wall time scaled to REFERENCE_STEP_US, the step time of the machine on which the
sweep first met its 15 s target (issue 12, with the Python loop: 14.0-15.4 s), scaled to this kernel. The scaled
figure is an estimate, printed as one; the measured wall time is the result.

    PYTHONPATH=src nice python benchmarks/bench_sweep.py [--workers 2] [--cases 1000] [--loop compiled|python|auto]
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from pathfollow.experiments.case import Case, resolve
from pathfollow.experiments.executor import precompile
from pathfollow.experiments.sweep import sweep_points
from pathfollow.experiments.sweep_plan import validated_points
from pathfollow.experiments.sweep_run import execute_sweep
from pathfollow.sim.config import SimConfig

# dual-track RK4 step (us) of the 2-core machine of the 0.4.0 measurements (its kernel took 16.9 us per
# 10 ms sample of 10 plant steps): 1.69 us. The plant has since read its tyres in place instead of
# slicing them out of the parameter vector (a reference count per slice): 0.87 of the step in an A/B in
# one process on one machine (2.24 -> 1.96 us), so the reference machine would time this kernel at about
# 1.69 * 0.87 = 1.47 us (an estimate); this script prints its own machine's beside it
REFERENCE_STEP_US = 1.47


def sim_wall(output) -> dict[str, float]:
    return {"sim_wall_s": output.result.call_wall_time_s, "loop_wall_s": output.metrics["wall_time_s"]}


def _cpu() -> tuple[float, float]:
    """CPU seconds of (this process, its finished workers)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime, children.ru_utime + children.ru_stime


def simulation_cpu(cases) -> float:
    """Mean CPU seconds of the simulator alone per case (no building, no scoring)."""
    from pathfollow.sim.simulator import simulate

    spent = []
    for case in cases:
        r = resolve(case)
        t0 = time.process_time()
        simulate(r.path, r.controller, r.plant, case.sim, observer=r.observer, nominal_vehicle=case.nominal_vehicle, faults=list(r.faults))
        spent.append(time.process_time() - t0)
    return float(np.mean(spent))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cases", type=int, default=1000, help="1000, or fewer for a quick look (the speed axis is cut)")
    parser.add_argument("--loop", choices=("compiled", "python", "auto"), default="compiled", help="sim.loop of every case")
    args = parser.parse_args()
    axes = {
        "plant.mass": [1270.0, 1370.0, 1470.0, 1570.0, 1670.0],
        "plant.tire": ["A", "B"],
        "plant.friction": [float(v) for v in np.round(np.linspace(0.6, 1.0, 10), 4)],
        "scenario.speed_kmh": [float(v) for v in np.linspace(80.0, 125.0, 10)],
    }
    per_speed = 100
    axes["scenario.speed_kmh"] = axes["scenario.speed_kmh"][: max(1, args.cases // per_speed)]
    # the compiled loop (sim.loop, bit-identical to the Python one; --loop python for the Python loop)
    base = Case(scenario="dlc-120", controller="sta-rate", plant="dual-track", sim=SimConfig(loop=args.loop))
    load = os.getloadavg()
    t0 = time.perf_counter()
    points = validated_points(sweep_points(base, axes))
    t_plan = time.perf_counter() - t0
    precompile([base])  # from numba's disk cache: a first run on a new install compiles once (~3 s) here
    with tempfile.TemporaryDirectory() as tmp:
        c0, t1 = _cpu(), time.perf_counter()
        report = execute_sweep(Path(tmp), [p.case for p in points], values=[p.values for p in points], workers=args.workers,
                               metrics_of=sim_wall, extra_metrics=("sim_wall_s", "loop_wall_s"), validated=True)  # validated in the plan, as the CLI does
        wall, c1 = time.perf_counter() - t1, _cpu()
        table = report.table
    parent_cpu, worker_cpu = c1[0] - c0[0], c1[1] - c0[1]
    cpu = parent_cpu + worker_cpu
    sim_cpu = simulation_cpu([p.case for p in points[::13]]) * len(points)
    per_case = table.drop_duplicates("case_id")
    sim = float(table[table["metric"] == "sim_wall_s"]["value"].sum())
    loop = float(table[table["metric"] == "loop_wall_s"]["value"].sum())
    worker = float(per_case["wall_s"].sum())
    n = len(points)
    overhead = (args.workers * wall - sim) / sim
    print(f"cases: {n} (dlc-120, sta-rate, dual-track; mass x tyre x friction x speed; sim.loop = {args.loop}), workers: {args.workers}, cpus: {os.cpu_count()}")
    print(f"load average before: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"statuses: {report.status_counts()}")
    print(f"plan and validation of every case: {t_plan:.2f} s")
    print(f"sweep wall time: {wall:.2f} s ({n / wall:.1f} cases/s; target 1,000 cases <= 15 s)")
    print(f"simulation time (sum over cases of the simulator's call: set-up, loop, trace): {sim:.2f} s = {1e3 * sim / n:.1f} ms per case"
          f" (the loop alone {1e3 * loop / n:.1f} ms)")
    print(f"worker time per case (build + simulate + score): {1e3 * worker / n:.1f} ms; outside the simulator {1e3 * (worker - sim) / n:.1f} ms")
    print(f"dispatch and commit (workers x wall - worker time): {1e3 * (args.workers * wall - worker) / n:.1f} ms per case")
    print(f"overhead: (workers x wall - simulation) / simulation = {100 * overhead:.1f} % (target <= 10 %);"
          f" against the loop alone {100 * (args.workers * wall - loop) / loop:.1f} %")
    print(f"best possible wall time at zero overhead: {sim / args.workers:.2f} s")
    print(f"CPU time of the sweep: {cpu:.2f} s (workers {worker_cpu:.2f} s, parent: dispatch, commits, tables {parent_cpu:.2f} s)")
    print(f"simulator CPU time (every 13th case again alone, x {len(points)}): {sim_cpu:.2f} s = {1e3 * sim_cpu / len(points):.1f} ms per case")
    print(f"per case: workers outside the simulator (build, score, transfer) {1e3 * (worker_cpu - sim_cpu) / n:.1f} ms CPU, parent {1e3 * parent_cpu / n:.1f} ms CPU")
    print(f"overhead in CPU time: (sweep CPU - simulator CPU) / simulator CPU = {100 * (cpu - sim_cpu) / sim_cpu:.1f} %;"
          f" the sweep machinery alone (parent) {100 * parent_cpu / sim_cpu:.1f} %")
    from bench_plant import per_step_cost  # benchmarks/ is this script's own folder

    step = per_step_cost("dual-track")
    print(f"this machine's dual-track RK4 step: {step:.2f} us (reference machine {REFERENCE_STEP_US} us); the wall time scaled to"
          f" the reference machine's plant speed (an estimate): {wall * REFERENCE_STEP_US / step:.1f} s")


if __name__ == "__main__":
    main()
