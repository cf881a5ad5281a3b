"""A hand-written policy on the Gymnasium environment, then scored by `compare` like the built-in laws.

Run: python examples/gym_policy.py
"""

from __future__ import annotations

import gymnasium
import numpy as np

import pathfollow.envs  # noqa: F401 - registers pathfollow/PathFollow-v0
from pathfollow.controllers.policy import register_policy
from pathfollow.envs.path_follow import observation_index
from pathfollow.experiments.case import Case
from pathfollow.experiments.compare import compare

E_FRONT, PSI_FRONT = observation_index("lateral_error_front"), observation_index("heading_error_front")


def p_law(obs: np.ndarray) -> float:
    """Proportional steer on the front-axle lateral and heading errors (rad)."""
    return -0.5 * obs[E_FRONT] - 1.0 * obs[PSI_FRONT]


def main() -> None:
    env = gymnasium.make("pathfollow/PathFollow-v0", scenario="iso3888-1", plant="dual-track", reading="eq14")
    obs, info = env.reset(seed=0)
    episode_return, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(np.array([p_law(obs)]))
        episode_return += reward
        steps += 1
        if terminated or truncated:
            break
    print(f"episode: {steps} steps, status {info['status']}, return {episode_return:.4f} (= -IWPEI on the env's normalisers)")
    register_policy("p-law", p_law)
    comp = compare(Case(scenario="iso3888-1", controller="p-law"), ["stanley", "p-law"])
    for row in comp.rows:
        print(f"{row['controller']:8s} {row['status']:10s} IWPEI {row['iwpei']:.4f}  max |e| {row['max_abs_lateral_error_m']:.3f} m")


if __name__ == "__main__":
    main()
