"""``gymnasium.make_vec("pathfollow/PathFollow-v0", num_envs=N)``: N cars stepped in one compiled call.

:class:`PathFollowVectorEnv` holds N :class:`~pathfollow.envs.path_follow.PathFollowEnv` for their
resets (each env's own seeding, random start and :func:`pathfollow.sim.loop.start`, so an episode
starts exactly as a single env starts it) and keeps the running episodes in structure-of-arrays
rows (plant state, parameters, kernel configuration and observation, end conditions, observer
state, the env's own command, integrand, progress and pending end code). :meth:`step` advances every
car one control period in one call of :func:`pathfollow.envs.vector_step._vector_step`, the single
env's arithmetic per lane: the same observations, rewards, ``terminated``/``truncated`` and status
as N single envs, bit for bit (tests/envs/test_vector_env.py).

- Seeds: ``reset(seed=s)`` seeds env i with ``s + i`` (a list: one seed per env), as gymnasium's
  vector envs do; ``options={"reset_mask": mask}`` resets only the envs it marks.
- Autoreset (gymnasium 1.x, ``metadata["autoreset_mode"]``): ``NEXT_STEP`` (default) — the step after
  an episode ends resets that env, ignores its action and returns the first observation of the new
  episode with reward 0 and ``terminated = truncated = False``; ``SAME_STEP`` — the ending step resets
  at once, returns the new episode's first observation and puts the last one in ``info["final_obs"]``
  (and ``info["final_info"]``); ``DISABLED`` — the caller resets with a ``reset_mask``.
- Info: ``info["status"]`` (``running`` or the simulator's status) and ``info["message"]`` per env,
  object arrays, each with its ``_status``/``_message`` mask, as gymnasium's vector infos are.
- Where the compiled step cannot run (faults, an external plant, an observer without a compiled form)
  each env steps itself in Python, with the same autoreset and infos.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from pathfollow.errors import ValidationError
from pathfollow.sim import kernel as K
from pathfollow.sim import loop as L
from pathfollow.sim.kernel_lanes import LanesWork, gather_advance, observe_lanes
from pathfollow.sim.lockstep_lanes import is_lanes_step
from pathfollow.envs import vector_step as V
from pathfollow.envs.path_follow import FAILURES, MEASUREMENT_FIELDS, OBS_BOUND, PathFollowEnv


def _compiled_step(kernel_step, update):
    from pathfollow.jit import bind, compiled, label_of

    key = (kernel_step, update)
    if key not in _STEPS:
        label = f"{kernel_step.py_func.__qualname__.split('__')[1]}__{label_of(update)}"
        if is_lanes_step(kernel_step):  # sim.plant_kernel = "lanes": the going cars' plant in vectorised blocks
            _STEPS[key] = bind(V._vector_step_lanes, label, update=compiled(update), speed_target=K.speed_target_into, observe_lanes=observe_lanes,
                               gather_advance=gather_advance)
        else:
            _STEPS[key] = bind(V._vector_step, label, step=kernel_step, update=compiled(update))
    return _STEPS[key]


_STEPS: dict = {}


def _no_observer(obs, state, params):
    return obs[K.O_BETA]  # (not called: with no observer the step reads the true beta, Q_TRUE_BETA)


class PathFollowVectorEnv(gym.vector.VectorEnv):
    def __init__(self, num_envs: int = 1, *, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, render_mode: str | None = None,
                 max_episode_steps: int | None = None, **env_kwargs: Any) -> None:
        if not isinstance(num_envs, int) or isinstance(num_envs, bool) or num_envs < 1:
            raise ValidationError("num_envs", num_envs, "must be an integer >= 1")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValidationError("autoreset_mode", autoreset_mode, f"must be one of {', '.join(m.value for m in AutoresetMode)}") from None
        if render_mode is not None:
            raise ValidationError("render_mode", render_mode, "the vector env draws no frames: render a single PathFollowEnv")
        if max_episode_steps is not None:
            raise ValidationError("max_episode_steps", max_episode_steps, "set the episode's limit with sim={'max_time': ...}")
        self.envs = [PathFollowEnv(**env_kwargs) for _ in range(num_envs)]
        first = self.envs[0]
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = first.observation_space, first.action_space
        self.observation_space = batch_space(first.observation_space, num_envs)
        self.action_space = batch_space(first.action_space, num_envs)
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.render_mode = None
        self._mode = mode
        self._ended = np.zeros(num_envs, dtype=np.bool_)  # the episode ended: NEXT_STEP resets it on the next step
        self._all = np.ones(num_envs, dtype=np.bool_)  # (every env: the step's mask where none resets, the status mask)
        self._running, self._no_message = np.full(num_envs, "running", dtype=object), np.full(num_envs, "", dtype=object)  # templates, copied per step
        self._obs = np.zeros((num_envs, len(MEASUREMENT_FIELDS)))  # the observation box: one value per Measurement field
        self._compiled = not first._faults and not getattr(first._plant, "external", False) and _is_native(first._plant.model) and (
            first._observer is None or hasattr(first._observer, "compiled"))
        self._rows: Any = None  # the lanes' arrays, allocated on the first reset

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        seeds = self._seeds(seed)
        mask = np.ones(self.num_envs, dtype=np.bool_)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=np.bool_)
            if mask.shape != (self.num_envs,):
                raise ValidationError("options.reset_mask", options["reset_mask"], f"must be {self.num_envs} booleans")
        status = np.full(self.num_envs, "running", dtype=object)
        for i in np.flatnonzero(mask):
            self._reset_env(int(i), seeds[i])
        return self._obs.copy(), {"status": status, "_status": mask.copy()}

    def step(self, actions):
        n = self.num_envs
        actions = np.asarray(actions, dtype=np.float64).reshape(n, -1)[:, 0].copy()
        ended_before = self._ended
        if self._mode == AutoresetMode.DISABLED and ended_before.any():
            raise RuntimeError(f"PathFollowVectorEnv: envs {np.flatnonzero(ended_before).tolist()} ended; reset them (options={{'reset_mask': ...}})")
        resetting = ended_before.any() and self._mode == AutoresetMode.NEXT_STEP
        active = self._all
        if resetting:
            active = ~ended_before  # (before the resets clear self._ended)
            for i in np.flatnonzero(ended_before):
                self._reset_env(int(i), None)
        rewards, codes = np.zeros(n), np.zeros(n, dtype=np.int64)
        if self._compiled:
            self._step_compiled(actions, active, rewards, codes)
        else:
            self._step_python(actions, active, rewards, codes)
        terminated, truncated = np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_)
        status, message = self._running.copy(), self._no_message.copy()
        if codes.any():  # (GOING is 0)
            for i in np.flatnonzero(codes):
                status[i], message[i], penalty = self._finish(int(i), int(codes[i]))
                rewards[i] -= penalty
                truncated[i] = codes[i] in L.TRUNCATING
                terminated[i] = not truncated[i]
        ended = terminated | truncated
        info: dict[str, Any] = {"status": status, "_status": self._all.copy(), "message": message, "_message": ended.copy()}
        observations = self._obs.copy()
        if self._mode == AutoresetMode.SAME_STEP and ended.any():
            final_obs = np.full(n, None, dtype=object)
            for i in np.flatnonzero(ended):
                final_obs[i] = observations[i].copy()
                self._reset_env(int(i), None)
                observations[i] = self._obs[i]
            info["final_obs"], info["_final_obs"] = final_obs, ended.copy()
            info["final_info"] = {"status": status.copy(), "_status": ended.copy(), "message": message.copy(), "_message": ended.copy()}
            info["_final_info"] = ended.copy()
            ended = np.zeros(n, dtype=np.bool_)
        self._ended = ended
        return observations, rewards, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()

    # ------------------------------------------------------------------ lanes
    def _seeds(self, seed) -> list:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValidationError("seed", seed, f"must be an int, None or {self.num_envs} seeds")
        return seeds

    def _reset_env(self, i: int, seed) -> None:
        env = self.envs[i]
        obs, _ = env.reset(seed=seed)
        self._obs[i] = obs
        self._ended[i] = False
        if not self._compiled:
            return
        run = env._run
        assert run is not None  # reset has just started the env's episode
        if self._rows is None:
            self._allocate(env, run)
        r = self._rows
        r["X"][i], r["P"][i], r["CFG"][i], r["OBS"][i], r["ENDS"][i], r["LANE"][i] = run.x, run.p, run.cfg, run.obs, run.ends, run.lane
        if env._observer is not None:
            _, obs_params, obs_state, _ = env._observer.compiled()  # type: ignore[attr-defined]  # _compiled: it has one
            r["OBS_STATE"][i], r["OBS_PARAMS"][i] = obs_state, obs_params
        r["ENV"][i] = (0.0, env._g, env._t0, 0.0, float(env._pending))

    def _allocate(self, env: PathFollowEnv, run: L.Run) -> None:
        n = self.num_envs
        rows = lambda a: np.zeros((n, len(a)))  # noqa: E731 - one row per lane
        if env._observer is not None:
            update, obs_params, obs_state, _ = env._observer.compiled()  # type: ignore[attr-defined]  # _compiled: it has one
        else:
            update, obs_params, obs_state = _no_observer, np.zeros(1), np.zeros(1)
        r: dict[str, Any] = {name: rows(getattr(run, attr)) for name, attr in (("X", "x"), ("P", "p"), ("CFG", "cfg"), ("OBS", "obs"), ("ENDS", "ends"), ("LANE", "lane"))}
        r["OBS_STATE"], r["OBS_PARAMS"], r["ENV"] = rows(obs_state), rows(obs_params), np.zeros((n, V.N_ENV))
        r["path2d"] = run.path2d  # every env follows the same path
        q = np.zeros(V.N_CONST)
        q[V.Q_W1], q[V.Q_W2], q[V.Q_W3] = env._weights
        q[V.Q_BIG_T], q[V.Q_NORM_ERROR], q[V.Q_NORM_STEER] = env.reference_duration, env.norm_error, env.norm_steer
        q[V.Q_LIMIT], q[V.Q_BOUND], q[V.Q_DT] = env._limit, env._bound, env.config.control_dt
        q[V.Q_STEER_RATE], q[V.Q_PROGRESS_REWARD] = float(env.action_kind == "steer-rate"), float(env.reward_kind == "progress")
        q[V.Q_NORMALIZE], q[V.Q_LENGTH], q[V.Q_OBS_BOUND] = float(env.normalize_actions), env.path.length, OBS_BOUND
        q[V.Q_TRUE_BETA] = float(env._observer is None)
        r["q"] = q
        self._rows = r
        self._step_fn = _compiled_step(run.kernel_step, update)
        self._extra: tuple = ()
        if is_lanes_step(run.kernel_step):  # the lanes plant's buffers: GO, each lane's period start time, then gather_advance's
            go, *work = LanesWork(n).arrays
            self._extra = (go, np.zeros(n), *work)

    def _step_compiled(self, actions, active, rewards, codes) -> None:
        r = self._rows
        self._step_fn(actions, active, r["X"], r["P"], r["path2d"], r["CFG"], r["OBS"], r["ENDS"], r["LANE"], r["OBS_STATE"], r["OBS_PARAMS"], r["ENV"],
                      r["q"], self._obs, rewards, codes, *self._extra)

    def _step_python(self, actions, active, rewards, codes) -> None:
        self._python_ends = {}
        for i in np.flatnonzero(active):
            obs, reward, terminated, truncated, info = self.envs[i].step(actions[i : i + 1])
            self._obs[i], rewards[i] = obs, reward
            if terminated or truncated:
                codes[i] = L.TIMEOUT if truncated else L.END  # (the status is the env's own: _finish reads it)
                self._python_ends[int(i)] = (info["status"], info["message"], truncated)

    def _finish(self, i: int, code: int) -> tuple[str, str, float]:
        """(status, message, penalty) of env ``i``'s episode that ended with ``code``."""
        if not self._compiled:
            status, message, _ = self._python_ends[i]
            return status, message, 0.0  # the single env has charged its penalty
        r = self._rows
        last = r["OBS"][i].tolist()
        status, message = L.end_status(code, last, r["ENDS"][i], float(r["LANE"][i][L.L_PROGRESS]))
        env = self.envs[i]
        if env._run is not None:  # its Python run is left where reset put it: released now
            L.close(env._run)
            env._run = None
        return status, message, env.failure_penalty if status in FAILURES else 0.0


def _is_native(model_name: str) -> bool:
    from pathfollow.models.external import is_external
    from pathfollow.models.registry import get_model

    return not is_external(get_model(model_name))
