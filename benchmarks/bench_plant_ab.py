"""A/B of a plant model's kernel against the same model of another checkout, in one process.

On a shared 2-core machine the speed of the same code drifts by a third within minutes
(the dual-track RK4 step measured 1.90-2.57 us in one afternoon), so two timings taken one
after the other, or in two processes, cannot show a 10 % change. This script loads the
model module of another checkout (``--other``, its ``src`` folder) under a second name,
registers it as ``<model>-other``, checks that both give the same closed-loop trace bit
for bit (or says they differ), and then runs the same case on both kernels alternately,
many times: each pair of runs sees the same machine, and the median of the pair ratios is
the figure.

Only the model's own module comes from the other checkout; what it imports (the tyre formulas,
the integrator, the loop) is this tree's, so the A/B isolates a change to that module.

Printed: whether the traces are identical, the min and median simulator time per case of
each, and the median of (this tree / other) over the pairs; then the same for the bare RK4
step (``make_advance_model``, as bench_plant.py times it).

    PYTHONPATH=src python benchmarks/bench_plant_ab.py --other /path/to/other/checkout/src \
        [--model dual-track] [--scenario dlc-120] [--controller sta-rate] [--pairs 40]

(A baseline checkout: ``git worktree add /tmp/base <commit>``, then ``--other /tmp/base/src``.)
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from bench_plant import time_per_step  # benchmarks/ is this script's own folder
from pathfollow.experiments.case import Case, resolve, run_case
from pathfollow.models.registry import MODELS, get_model
from pathfollow.sim.integrators import make_advance_model
from pathfollow.sim.plant import PlantSetup
from pathfollow.sim.simulator import simulate


def load_other(src: Path, model: str):
    """The other checkout's model module, importable by a name of its own (numba caches it)."""
    module_name = get_model(model).derivative.py_func.__module__
    path = Path(src) / Path(*module_name.split(".")).with_suffix(".py")
    if not path.is_file():
        raise SystemExit(f"--other: no {path}")
    name = f"{module_name.rsplit('.', 1)[-1]}_other"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # a module-level kernel: pathfollow.jit caches it on disk
    spec.loader.exec_module(module)
    return module


def simulate_once(case: Case) -> float:
    r = resolve(case)
    t0 = time.perf_counter()
    simulate(r.path, r.controller, r.plant, case.sim, observer=r.observer, nominal_vehicle=case.nominal_vehicle, faults=list(r.faults))
    return time.perf_counter() - t0


def report(label: str, unit: str, scale: float, this: list[float], other: list[float]) -> None:
    ratios = [a / b for a, b in zip(this, other)]
    for name, values in (("this tree", this), ("other", other)):
        print(f"  {label} {name:9s}: min {scale * min(values):.3f} {unit}, median {scale * statistics.median(values):.3f} {unit}")
    print(f"  {label} this / other, median over {len(ratios)} pairs: {statistics.median(ratios):.3f}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--other", required=True, type=Path, help="the src folder of the other checkout")
    parser.add_argument("--model", default="dual-track")
    parser.add_argument("--scenario", default="dlc-120")
    parser.add_argument("--controller", default="sta-rate")
    parser.add_argument("--pairs", type=int, default=40)
    args = parser.parse_args()
    other = load_other(args.other, args.model)
    other_name = f"{args.model}-other"
    MODELS.register(other_name, dataclasses.replace(other.MODEL, name=other_name), replace=True)

    cases = {name: Case(scenario=args.scenario, controller=args.controller, plant=name).with_value("sim.loop", "auto")
             for name in (args.model, other_name)}
    traces = {name: run_case(case).result.columns for name, case in cases.items()}  # compiles (or loads) both
    a, b = traces[args.model], traces[other_name]
    same = all(np.array_equal(np.asarray(a[k]), np.asarray(b[k]), equal_nan=True) for k in a if k != "step_time_us")
    print(f"{args.scenario} with {args.controller}: traces {'identical bit for bit' if same else 'DIFFER'} (step_time_us aside)")

    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(args.pairs):
        for name, case in cases.items():
            times[name].append(simulate_once(case))
    report("per case", "ms", 1e3, times[args.model], times[other_name])

    p = PlantSetup(model=args.model).pack()
    advances = {name: make_advance_model(get_model(name)) for name in cases}
    x0 = get_model(args.model).initial_state(0.0, 0.0, 0.0, 20.0, p)
    for advance in advances.values():
        time_per_step(advance, x0, p, 10)  # compile
    steps: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(args.pairs):
        for name, advance in advances.items():
            steps[name].append(time_per_step(advance, x0, p, 5000))
    report("RK4 step", "us", 1e6, steps[args.model], steps[other_name])


if __name__ == "__main__":
    main()
