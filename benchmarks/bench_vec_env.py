"""The vector env's throughput (issue 27, item 3): env steps per second at N = 64 cars, beside its
zero-overhead bound, against the single env.

Three figures, each on dlc-120 with the dual-track plant (10 RK4 steps of 1 ms per 10 ms env step, or
``--plant-dt``), random starts, a proportional policy on the front-axle errors computed for all envs at
once, next-step autoreset:

- one ``PathFollowEnv`` stepped alone (``env.step``), one process;
- ``gymnasium.make_vec(..., num_envs=N)`` in one process (one core);
- the same N cars split over ``--workers`` processes (N / workers each), all stepping at once: the
  steps/s of the whole machine.

``--plant-kernel lanes`` (the default here) sets ``sim.plant_kernel = "lanes"`` on every env: the vector env
then advances its going cars' plants in vectorised blocks of 8 (the single env pays for a whole block).

Bound = cores / (plant steps per env step x one dual-track RK4 step's cost, bench_plant.per_step_cost
measured here): what the plant alone allows; the ratio of the figure to it is the overhead, so a shared
machine's noise reads off. Target (issue 27): >= 300k env steps/s at N = 64 on 2 cores.

    PYTHONPATH=src nice python benchmarks/bench_vec_env.py [--envs 64] [--steps 2000] [--workers 2] [--plant-dt 0.001] [--plant-kernel lanes]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time

import gymnasium
import numpy as np

import pathfollow.envs  # noqa: F401 - registers the environment
from pathfollow.envs.path_follow import PathFollowEnv, observation_index

E_FRONT, PSI_FRONT = observation_index("lateral_error_front"), observation_index("heading_error_front")


PLANT_KERNEL = {"kernel": "scalar"}  # --plant-kernel, read by the forked workers too


def kwargs(plant_dt: float) -> dict:
    return dict(scenario="dlc-120", initial_offset_range=0.5, initial_heading_range=0.02,
                sim={"plant_dt": plant_dt, "plant_kernel": PLANT_KERNEL["kernel"]})


def single_rate(plant_dt: float, steps: int) -> float:
    env = PathFollowEnv(**kwargs(plant_dt))
    obs, _ = env.reset(seed=0)
    action = np.zeros(1)
    t0 = time.perf_counter()
    for _ in range(steps):
        action[0] = -0.5 * obs[E_FRONT] - 1.0 * obs[PSI_FRONT]
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
    return steps / (time.perf_counter() - t0)


def vector_rate(n_envs: int, plant_dt: float, steps: int, seed: int = 0) -> float:
    venv = gymnasium.make_vec("pathfollow/PathFollow-v0", num_envs=n_envs, **kwargs(plant_dt))
    obs, _ = venv.reset(seed=seed)
    venv.step(np.zeros((n_envs, 1)))  # compiled (or loaded) before the clock starts
    t0 = time.perf_counter()
    for _ in range(steps):
        obs, *_ = venv.step((-0.5 * obs[:, E_FRONT] - 1.0 * obs[:, PSI_FRONT]).reshape(n_envs, 1))
    return n_envs * steps / (time.perf_counter() - t0)


def _worker(args) -> float:
    return vector_rate(*args)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=2000, help="vector steps per figure")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--plant-dt", type=float, default=0.001)
    parser.add_argument("--plant-kernel", default="lanes", choices=["scalar", "lanes"],
                        help="sim.plant_kernel of every env: 'lanes' steps the cars' plants in vectorised blocks of 8")
    args = parser.parse_args()
    PLANT_KERNEL["kernel"] = args.plant_kernel
    from bench_plant import lanes_step_cost, per_step_cost  # benchmarks/ is this script's own folder

    substeps = round(0.01 / args.plant_dt)
    load = os.getloadavg()[0]
    single = single_rate(args.plant_dt, 20 * args.steps)
    one = vector_rate(args.envs, args.plant_dt, args.steps)
    vector_rate(2, args.plant_dt, 2)  # compiled into the disk cache before the workers start
    with mp.get_context("fork").Pool(args.workers) as pool:
        t0 = time.perf_counter()
        rates = pool.map(_worker, [(args.envs // args.workers, args.plant_dt, args.steps, 100 * k) for k in range(args.workers)])
        spread = time.perf_counter() - t0
    machine = sum(rates)
    step_us = lanes_step_cost() if args.plant_kernel == "lanes" else per_step_cost("dual-track")
    per_core = 1e6 / (substeps * step_us)
    print(f"dlc-120, dual-track, plant_kernel {args.plant_kernel}, plant_dt {1e3 * args.plant_dt:g} ms ({substeps} RK4 steps per env step);"
          f" RK4 step {step_us:.2f} us per car here;"
          f" load {load:.1f} -> {os.getloadavg()[0]:.1f}, cpus {os.cpu_count()}")
    print(f"single env (env.step): {single / 1e3:.1f}k steps/s; bound 1 core {per_core / 1e3:.1f}k ({single / per_core:.2f} of it)")
    print(f"vector env, N = {args.envs}, 1 process: {one / 1e3:.1f}k steps/s; bound 1 core {per_core / 1e3:.1f}k ({one / per_core:.2f} of it)")
    print(f"vector env, N = {args.envs} over {args.workers} processes ({args.envs // args.workers} each, {spread:.1f} s): {machine / 1e3:.1f}k steps/s;"
          f" bound {args.workers} cores {args.workers * per_core / 1e3:.1f}k ({machine / (args.workers * per_core):.2f} of it)")
    print("target (issue 27): >= 300k env steps/s at N = 64 on 2 cores")


if __name__ == "__main__":
    main()
