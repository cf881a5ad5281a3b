"""The vector env (gymnasium.make_vec, envs/vector.py) against N single PathFollowEnv: the same
observations, rewards, terminated/truncated and status bit for bit, with gymnasium 1.x's autoreset,
per-env seeds and resets; and Stable-Baselines3 through envs/sb3.py."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import pathfollow.envs  # noqa: F401 - registers the environment
from pathfollow.envs.path_follow import PathFollowEnv, observation_index
from pathfollow.envs.vector import PathFollowVectorEnv
from pathfollow.errors import ValidationError

E_FRONT, PSI_FRONT = observation_index("lateral_error_front"), observation_index("heading_error_front")
# random starts: episodes of different lengths, many of them ending off the path or spun (and autoreset)
KW = dict(scenario="dlc-120", initial_offset_range=1.0, initial_heading_range=0.05)


def _policy(obs, rng, n):
    """A weak proportional law with noise: some episodes complete, most leave the path at different times."""
    return (-0.3 * obs[:, E_FRONT] - 0.8 * obs[:, PSI_FRONT] + 0.02 * rng.standard_normal(n)).reshape(n, 1)


def _lockstep_against_singles(n, steps, kw, seed=7, mode=AutoresetMode.NEXT_STEP):
    """Step the vector env and n single envs with the same actions; assert every figure equal; return (episodes ended, statuses)."""
    venv = gymnasium.make_vec("pathfollow/PathFollow-v0", num_envs=n, autoreset_mode=mode, **kw)
    singles = [PathFollowEnv(**kw) for _ in range(n)]
    obs, info = venv.reset(seed=seed)
    single_obs = np.array([env.reset(seed=seed + i)[0] for i, env in enumerate(singles)])
    assert np.array_equal(obs, single_obs) and list(info["status"]) == ["running"] * n
    rng = np.random.default_rng(0)
    ended, statuses = [False] * n, []
    for _ in range(steps):
        action = _policy(obs, rng, n)
        obs, reward, terminated, truncated, info = venv.step(action)
        for i, env in enumerate(singles):
            if ended[i] and mode == AutoresetMode.NEXT_STEP:  # gymnasium's next-step autoreset, by hand
                o, _ = env.reset()
                r, te, tr, status = 0.0, False, False, "running"
            else:
                o, r, te, tr, inf = env.step(action[i])
                status = inf["status"]
                if (te or tr) and mode == AutoresetMode.SAME_STEP:
                    assert np.array_equal(info["final_obs"][i], o) and info["_final_obs"][i] and info["final_info"]["status"][i] == status
                    o, _ = env.reset()
            ended[i] = te or tr
            assert np.array_equal(o, obs[i], equal_nan=True), i
            assert r == reward[i] and te == terminated[i] and tr == truncated[i], (i, r, reward[i])
            assert info["status"][i] == status
            if te or tr:
                statuses.append(status)
    venv.close()
    return statuses


def test_make_vec_builds_the_compiled_vector_env_with_batched_spaces():
    venv = gymnasium.make_vec("pathfollow/PathFollow-v0", num_envs=3, scenario="dlc-120")
    assert isinstance(venv, PathFollowVectorEnv) and venv._compiled
    assert venv.observation_space.shape == (3, venv.single_observation_space.shape[0]) and venv.action_space.shape == (3, 1)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)


def test_the_vector_env_is_n_single_envs_with_next_step_autoreset():
    statuses = _lockstep_against_singles(4, 1500, KW)
    assert len(statuses) >= 10 and {"off-path", "spun"} <= set(statuses)  # episodes ended at different times, reset, went on


@pytest.mark.parametrize("kw, status", [
    ({"reward": "progress", "normalize_actions": True}, "off-path"),
    ({"action": "steer-rate", "reward": "progress", "sim": {"use_true_beta": True}}, "off-path"),  # no observer: the true beta
    ({"sim": {"duration": 1.5}}, "completed"),  # truncated on sim.duration
    ({"sim": {"stall_time": 0.3, "initial_speed": 0.5}}, "timeout"),  # truncated on a stall
], ids=["progress-normalised", "steer-rate-true-beta", "duration", "stall"])
def test_every_reward_action_and_end_matches_the_single_envs(kw, status):
    assert status in _lockstep_against_singles(3, 400, {**KW, **kw})


def test_same_step_autoreset_hands_the_final_observation_in_info():
    assert _lockstep_against_singles(3, 600, KW, mode=AutoresetMode.SAME_STEP)


def test_python_steps_where_the_compiled_step_cannot_run():
    kw = {**KW, "faults": ["sensor-noise"]}
    assert not PathFollowVectorEnv(2, **kw)._compiled
    assert _lockstep_against_singles(2, 300, kw)


def test_seeds_per_env_and_a_reset_mask():
    venv = PathFollowVectorEnv(3, **KW)
    a, _ = venv.reset(seed=[5, 6, 7])
    b, _ = venv.reset(seed=5)  # an int: env i gets seed + i
    assert np.array_equal(a, b) and not np.array_equal(a[0], a[1])
    single = PathFollowEnv(**KW)
    assert np.array_equal(single.reset(seed=6)[0], a[1])
    c, info = venv.reset(seed=[9, 9, 9], options={"reset_mask": [False, True, False]})
    assert np.array_equal(c[0], a[0]) and np.array_equal(c[2], a[2]) and np.array_equal(c[1], single.reset(seed=9)[0])
    assert list(info["_status"]) == [False, True, False]
    with pytest.raises(ValidationError, match="seed"):
        venv.reset(seed=[1, 2])


def test_disabled_autoreset_asks_for_a_reset():
    venv = PathFollowVectorEnv(2, autoreset_mode="Disabled", scenario="dlc-120", sim={"initial_offset": 2.5})  # ends at once
    venv.reset(seed=0)
    _, _, terminated, _, info = venv.step(np.zeros((2, 1)))
    assert terminated.all() and list(info["status"]) == ["off-path", "off-path"]
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 1)))
    venv.reset(options={"reset_mask": [True, True]})
    venv.step(np.zeros((2, 1)))


@pytest.mark.parametrize("kw, field", [({"num_envs": 0}, "num_envs"), ({"autoreset_mode": "sometimes"}, "autoreset_mode"),
                                       ({"render_mode": "rgb_array"}, "render_mode")])
def test_bad_arguments_name_the_field(kw, field):
    with pytest.raises(ValidationError, match=field):
        PathFollowVectorEnv(**{"num_envs": 2, **kw})


def test_stable_baselines3_learns_through_the_adapter():
    from stable_baselines3 import PPO

    from pathfollow.envs.sb3 import PathFollowSB3VecEnv

    venv = PathFollowSB3VecEnv(4, scenario="dlc-120", reward="progress", normalize_actions=True, initial_offset_range=1.0)
    venv.seed(3)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    assert model.num_timesteps == 512
    obs = venv.reset()
    obs, rewards, dones, infos = venv.step(np.zeros((4, 1), dtype=np.float32))
    assert obs.shape == (4, venv.observation_space.shape[0]) and rewards.shape == (4,) and len(infos) == 4
    assert all("status" in i and "TimeLimit.truncated" in i for i in infos)


def test_the_vector_env_on_the_vectorised_plant_is_n_single_envs():
    """sim.plant_kernel = "lanes": the vector env advances its going cars in vectorised blocks (11 envs: a full
    block and a padded one); every figure equals 11 single envs on the same kernel, bit for bit."""
    kw = {**KW, "sim": {"plant_kernel": "lanes"}}
    venv = gymnasium.make_vec("pathfollow/PathFollow-v0", num_envs=2, **kw)
    venv.reset(seed=0)
    assert venv._extra  # the lanes buffers: the block step is the one running
    venv.close()
    statuses = _lockstep_against_singles(11, 500, kw)
    assert len(statuses) >= 5 and {"off-path", "spun"} & set(statuses)
