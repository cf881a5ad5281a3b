"""Per-step cost of the Gymnasium environment against the simulator's own loop.

The same policy (a proportional law on the front-axle errors) drives the ISO 3888-1
lane change three ways: ``env.step`` on the unwrapped environment, ``env.step`` through
``gymnasium.make``'s wrappers (order enforcing, passive checker), and ``simulate`` with
the policy registered as a controller. Each figure is the minimum over 5 episodes of
process CPU time per control sample; the plant step (10 RK4 substeps of the
dual-track model, compiled) is common to all three, so the differences are the
environment's per-step Python overhead.

Run: python benchmarks/bench_gym_env.py
"""

from __future__ import annotations

import time

import gymnasium
import numpy as np

import pathfollow.envs  # noqa: F401 - registers the environment
from pathfollow.controllers.policy import register_policy
from pathfollow.envs.path_follow import observation_index
from pathfollow.experiments.case import Case, resolve
from pathfollow.sim.simulator import simulate

E_FRONT, PSI_FRONT = observation_index("lateral_error_front"), observation_index("heading_error_front")


def policy(obs):
    return -0.5 * obs[E_FRONT] - 1.0 * obs[PSI_FRONT]


def episode_cpu(env) -> tuple[float, int]:
    obs, _ = env.reset(seed=0)
    action = np.zeros(1)
    n = 0
    c0 = time.process_time()
    while True:
        action[0] = policy(obs)
        obs, _, terminated, truncated, _ = env.step(action)
        n += 1
        if terminated or truncated:
            return time.process_time() - c0, n


def main() -> None:
    wrapped = gymnasium.make("pathfollow/PathFollow-v0", scenario="iso3888-1", plant="dual-track")
    for label, env in (("env.step (unwrapped)", wrapped.unwrapped), ("env.step (gymnasium.make)", wrapped)):
        episode_cpu(env)
        runs = [episode_cpu(env) for _ in range(5)]
        cpu, n = min(runs)
        print(f"{label:28s} {1e6 * cpu / n:6.1f} us CPU per step ({n} steps)")
    register_policy("bench-p-law", policy)
    r = resolve(Case(scenario="iso3888-1", controller="bench-p-law"))
    cpus = []
    for _ in range(6):
        c0 = time.process_time()
        res = simulate(r.path, r.controller, r.plant, r.case.sim, observer=r.observer, nominal_vehicle=r.case.nominal_vehicle)
        cpus.append(time.process_time() - c0)
    print(f"{'simulate (policy controller)':28s} {1e6 * min(cpus[1:]) / res.n_samples:6.1f} us CPU per sample ({res.n_samples} samples)")


if __name__ == "__main__":
    main()
