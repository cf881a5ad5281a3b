"""Plant cost: per-RK4-step cost of each model inside the compiled loop, and the
wall time of 141 s simulated on the dual-track plant at 1 ms with a controller
at 10 ms (target on a 2-core machine: <= 0.5 s, >= 280x real time).

Run: python benchmarks/bench_plant.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from pathfollow.controllers.registry import make_controller
from pathfollow.models.registry import get_model, model_names
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim.config import SimConfig
from pathfollow.sim.integrators import make_advance_model
from pathfollow.sim.simulator import PlantSetup, simulate


def time_per_step(advance, x0, p, n_steps: int) -> float:
    """Seconds per RK4 step of ``n_steps`` 1 ms steps from ``x0`` (steer 0.02 rad, 20 m/s target)."""
    x = x0.copy()
    t0 = time.perf_counter()
    advance(0.0, x, 0.0, 0.02, 20.0, n_steps, 1e-3, p, 0.35, 0.44, 0.0)
    return (time.perf_counter() - t0) / n_steps


def per_step_cost(name: str, n_steps: int = 20000, repeats: int = 7) -> float:
    model = get_model(name)
    plant = PlantSetup(model=name)
    p = plant.pack()
    advance = make_advance_model(model)
    x = model.initial_state(0.0, 0.0, 0.0, 20.0, p)
    time_per_step(advance, x, p, 10)  # compile
    return statistics.median(time_per_step(advance, x, p, n_steps) for _ in range(repeats)) * 1e6


def closed_loop_141s(controller: str = "pure-pursuit", plant: str = "dual-track", repeats: int = 5) -> tuple[float, int]:
    # a gently curving 141 s course at 16.1 m/s (2273.8 m, the handling course's length)
    length = 2273.848
    s = np.linspace(0.0, length, 12)
    kappa = 0.01 * np.sin(np.arange(12))
    path = ReferencePath.from_curvature(s, kappa, length / 141.0)
    cfg = SimConfig(plant_dt=0.001, control_dt=0.01)
    simulate(path, make_controller(controller), PlantSetup(model=plant), cfg)  # compile
    walls = []
    n = 0
    for _ in range(repeats):
        res = simulate(path, make_controller(controller), PlantSetup(model=plant), cfg)
        walls.append(res.wall_time_s)
        n = res.n_samples
    return statistics.median(walls), n


def main() -> None:
    print("per RK4 plant step inside the compiled loop (median of 7 x 20000 steps)")
    for name in model_names():
        try:
            print(f"  {name:<24} {per_step_cost(name):6.2f} us")
        except ImportError as exc:
            print(f"  {name:<24} not available ({exc})")
    for ctrl in ("pure-pursuit", "stanley", "lqr"):
        try:
            wall, n = closed_loop_141s(ctrl)
        except ImportError as exc:
            print(f"  {ctrl}: not available ({exc})")
            continue
        print(f"141 s on dual-track, plant 1 ms, {ctrl} at 10 ms ({n} samples): wall {wall:.3f} s "
              f"({141.0 / wall:.0f}x real time; target <= 0.5 s)")


if __name__ == "__main__":
    main()
