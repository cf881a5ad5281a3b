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


def lanes_step_cost(cars: int = 64, n_steps: int = 10, repeats: int = 200) -> float:
    """Microseconds per car and plant step of the vectorised dual-track (sim.plant_kernel = "lanes"): ``cars``
    cars (blocks of LANE_BLOCK) advanced ``n_steps`` 1 ms steps per call, the same start and inputs as
    :func:`per_step_cost`, median of 7 timings of ``repeats`` calls."""
    from pathfollow.models import dual_track as D
    from pathfollow.models.dual_track_lanes import LANE_BLOCK, to_lanes
    from pathfollow.sim import integrators_lanes as IL

    p = PlantSetup(model="dual-track").pack()
    x = D.initial_state(0.0, 0.0, 0.0, 20.0, p)
    work = IL.LaneWork(-(-cars // LANE_BLOCK))
    cars = work.n_blocks * LANE_BLOCK
    work.X[:] = to_lanes(np.repeat(x[None], cars, 0))
    work.P[:] = to_lanes(np.repeat(p[None], cars, 0))
    ctrl = work.CTRL
    ctrl[:, IL.A_STEER], ctrl[:, IL.A_CMD], ctrl[:, IL.A_SPEED], ctrl[:, IL.A_N_STEPS], ctrl[:, IL.A_DT] = 0.02, 0.02, 20.0, n_steps, 1e-3
    ctrl[:, IL.A_MAX_ANGLE], ctrl[:, IL.A_MAX_RATE], ctrl[:, IL.A_TAU] = 0.35, 0.44, 0.0
    args = (work.n_blocks, work.LANES, work.X, work.P, ctrl, work.K1, work.K2, work.K3, work.K4, work.TMP, work.WS, work.U0, work.U_MID,
            work.U1, work.SPEED, work.DT, work.ACTIVE)

    def once() -> float:
        t0 = time.perf_counter()
        for _ in range(repeats):
            ctrl[:, IL.A_GO] = 1.0
            IL.advance_lanes(*args)
        return (time.perf_counter() - t0) / (repeats * cars * n_steps)

    once()  # compile
    return statistics.median(once() for _ in range(7)) * 1e6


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
    print(f"  dual-track, plant_kernel lanes   {lanes_step_cost():6.2f} us per car (64 cars in blocks of 8)")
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
