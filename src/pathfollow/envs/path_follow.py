"""``pathfollow/PathFollow-v0``: the closed-loop simulator as a Gymnasium environment.

Same plant, steering actuator and limits, measurement and sideslip observer as
:func:`pathfollow.sim.simulator.simulate`: the case is resolved by
:func:`pathfollow.experiments.case.resolve` (refused as ``pathfollow run`` refuses it) and the
run is started, stepped and ended by :mod:`pathfollow.sim.loop`, the simulator's own loop; only
the controller is replaced by the agent.

- Observation: the :class:`~pathfollow.controllers.base.Measurement` a controller
  gets, as a float64 vector in field order (``MEASUREMENT_FIELDS``, SI units,
  ISO 8855 signs), ``beta`` being the observer's estimate (the true sideslip with
  ``sim={"use_true_beta": True}`` or ``observer=None``).
- Observation bounds: +-``OBS_BOUND`` (1e6, SI units) on every field, finite so that checkers
  see limits; no run comes near them (a run ends off-path at ``sim.max_lateral_error``), and a
  diverged final sample is clipped to them.
- Action: the front road-wheel steer command (rad, ``action="steer"``) or its rate
  (rad/s, ``action="steer-rate"``, integrated over the control period), clipped to
  +-max_steer_angle of the nominal car, as :class:`PolicyController` does (a NaN action
  is 0, the wheels held straight, as every built-in law does with a NaN command).
  ``normalize_actions=True``: a float32 action in [-1, 1], times the bound (max steer angle,
  or max steer rate), what RL libraries expect (no checker warning then).
- Reward ``reward="iwpei"`` (default): minus the IWPEI integrand (paper eq. 50) by the
  trapezoidal rule, ``-(w1*c/(E*T) + w2*(t-t0)*c/(E*T^2) + w3*|delta|/(D*T)) dt`` with
  c = |e_trc| + |r - vx*kappa| and delta the applied steer: an episode's return is
  minus the run's IWPEI with T = ``reference_duration`` (``sim.duration`` if set,
  else path length / mean reference speed), E = ``norm_error`` (default
  ``sim.max_lateral_error``, the off-path bound) and D = ``norm_steer`` (default the
  max steer angle). A failure (off-path, spun, diverged) also costs ``failure_penalty``.
  Every step costs, so an agent learns that crashing early costs least: score policies with
  it, train with ``"progress"``.
- Reward ``reward="progress"``: ``(ds/L) * (1 - q)`` per step, ds the arc length gained, L the
  path length, q = min(1, (w1 + w2)*c/E + w3*|delta|/D) the step's tracking cost without the
  time weighting, clipped to [0, 1]: every step earns between 0 and its share of the path, a
  completed run between 0 and 1 in all (1: on the line with straight wheels), and a failure
  costs ``failure_penalty`` (10) more than any run can earn, so surviving pays and tracking
  well pays more.
- Rendering: ``render_mode="rgb_array"``: ``render()`` returns a 480 x 320 RGB uint8 frame of
  the car to scale on its path (:mod:`pathfollow.reports.env_frame`, matplotlib imported there,
  on the first frame); ``None`` (default): no frames.
- End: the simulator's end conditions (:func:`pathfollow.sim.loop.end_code`) on every sample,
  the initial one included (a start already off the path ends at the first step, on the
  initial sample, as ``simulate()`` ends it there), stall included (less than 1 m of progress
  in ``sim.stall_time``). ``terminated`` on the path's end (status completed), off-path, spun,
  diverged or plant-limit; ``truncated`` on the run's time limit or a stall (status timeout)
  or on ``sim.duration`` (status completed). ``info["status"]`` and ``info["message"]`` are the
  simulator's (``running`` before).
- Seeding: ``reset(seed=...)`` seeds the fault streams (the run's ``sim.seed``) and the
  random start (``initial_offset_range`` m, ``initial_heading_range`` rad, uniform
  +-range around the case's initial offset and heading): same seed, same episode.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from pathfollow.controllers.base import Measurement, clip_steer
from pathfollow.errors import ValidationError
from pathfollow.metrics.iwpei import DEFAULT_WEIGHTS, check_weights
from pathfollow.sim import kernel as K
from pathfollow.sim import loop as L

MEASUREMENT_FIELDS = Measurement._fields
ACTIONS = ("steer", "steer-rate")
REWARDS = ("iwpei", "progress")
OBS_BOUND = 1e6
FAILURES = ("off-path", "spun", "diverged", "plant-limit")  # the statuses that cost failure_penalty


def env_case(scenario: str | None, plant: str, reading: str, case_fields: dict[str, Any]):
    """The case the environment's arguments spell (spec names and units, as a TOML spec), under ``reading``."""
    from pathfollow.experiments.case import Case, case_from_user
    from pathfollow.experiments.readings import apply_reading

    case = case_fields.pop("case", None)
    if case is None:
        data = {"plant": plant, **case_fields}
        if scenario is not None:
            data["scenario"] = scenario
        case = case_from_user(data)
    elif not isinstance(case, Case) or case_fields:
        raise ValidationError("case", case, "give a Case alone, or scenario/plant/reading and case fields")
    return apply_reading(case, reading)


class PathFollowEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, scenario: str | None = "iso3888-1", plant: str = "dual-track", reading: str = "eq14", *, action: str = "steer",
                 reward: str = "iwpei", normalize_actions: bool = False, render_mode: str | None = None,
                 weights=DEFAULT_WEIGHTS, norm_error: float | None = None, norm_steer: float | None = None, failure_penalty: float = 10.0,
                 initial_offset_range: float = 0.0, initial_heading_range: float = 0.0, **case_fields: Any) -> None:
        from pathfollow.experiments.case import resolve

        if action not in ACTIONS:
            raise ValidationError("action", action, f"must be one of {', '.join(ACTIONS)}")
        if reward not in REWARDS:
            raise ValidationError("reward", reward, f"must be one of {', '.join(REWARDS)}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValidationError("render_mode", render_mode, "must be 'rgb_array' or None")
        if not isinstance(normalize_actions, bool):
            raise ValidationError("normalize_actions", normalize_actions, "must be True or False")
        self.case = env_case(scenario, plant, reading, dict(case_fields))
        c = self.case
        # the case's objects as every run builds them; its faults refused where `run` refuses them
        r = resolve(c, agent=True)
        self.path, self._cones, self._plant, self._faults, self._observer = r.path, r.cones, r.plant, r.faults, r.observer
        self.render_mode, self.reward_kind, self.normalize_actions = render_mode, reward, normalize_actions
        self.metadata = {**self.metadata, "render_fps": round(1.0 / c.sim.control_dt)}  # one frame per control step
        self._frame = None
        self.action_kind = action
        self._weights = check_weights(weights)
        nominal = c.nominal_vehicle
        self.norm_error = float(c.sim.max_lateral_error if norm_error is None else norm_error)
        self.norm_steer = float(nominal.max_steer_angle if norm_steer is None else norm_steer)
        self.failure_penalty = float(failure_penalty)
        self.initial_offset_range = float(initial_offset_range)
        self.initial_heading_range = float(initial_heading_range)
        for name in ("norm_error", "norm_steer"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValidationError(name, getattr(self, name), "must be a finite number > 0")
        for name in ("failure_penalty", "initial_offset_range", "initial_heading_range"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValidationError(name, getattr(self, name), "must be a finite number >= 0")
        mean_speed = float(np.mean(self.path.speed))
        self.reference_duration = c.sim.duration if c.sim.duration > 0 else self.path.length / max(mean_speed, 1e-3)
        self._limit = nominal.max_steer_angle
        bound = self._bound = nominal.max_steer_rate if action == "steer-rate" else nominal.max_steer_angle
        if normalize_actions:
            self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        else:
            self.action_space = gym.spaces.Box(-bound, bound, shape=(1,), dtype=np.float64)
        self.observation_space = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(len(MEASUREMENT_FIELDS),), dtype=np.float64)
        self._run: L.Run | None = None
        self._prepared: L.Prepared | None = None  # what every episode's start shares (sim.loop.prepare)
        self._o = None

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        c = self.case
        sim = c.sim
        offset = sim.initial_offset + (self.np_random.uniform(-1.0, 1.0) * self.initial_offset_range if self.initial_offset_range else 0.0)
        heading = sim.initial_heading + (self.np_random.uniform(-1.0, 1.0) * self.initial_heading_range if self.initial_heading_range else 0.0)
        run_seed = seed if seed is not None else int(self.np_random.integers(2**31))
        self.config = sim.replace(initial_offset=offset, initial_heading=heading, seed=run_seed)
        if self._run is not None:  # an episode left unfinished
            L.close(self._run)
        run = self._run = L.start(self.path, self._plant, self.config, observer=self._observer, nominal_vehicle=c.nominal_vehicle, faults=self._faults,
                                  prepared=self._prepared)  # (the kernel, the packed car and path: as the last episode's)
        self._prepared = run.prepared
        o = run.obs.tolist()
        self._t0 = o[K.O_T]
        self._progress = 0.0
        self._command = 0.0
        self._o = o
        self._g = self._integrand(o)
        self._trail = [(o[K.O_X], o[K.O_Y])]
        observation = self._measure(o)
        # the initial sample's end conditions, checked as the simulator checks them; where they end the run
        # (or the plant failed to start) the first step ends it on this sample
        self._pending = L.PLANT if L.start_failure(run) is not None else L.end_code(run.obs, run.ends, run.lane)
        return observation, {"status": "running"}

    def _measure(self, o: list) -> np.ndarray:
        m = Measurement._make(o[: K.N_MEASUREMENT])
        for f in self._faults:
            m = f.measurement(m)
        if self._observer is not None:  # (None where the run gives the true sideslip)
            m = m._replace(beta=self._observer.update(m))
        self._m = m
        return np.clip(np.array(m, dtype=np.float64), -OBS_BOUND, OBS_BOUND)

    def _integrand(self, o: list) -> float:
        """The IWPEI integrand at a sample (eq. 50 with the integrands of eqs. 47-49)."""
        w1, w2, w3 = self._weights
        big_t = self.reference_duration
        c = abs(o[K.O_E]) + abs(o[K.O_YAW_RATE] - o[K.O_VX] * o[K.O_KAPPA])
        return (w1 + w2 * (o[K.O_T] - self._t0) / big_t) * c / (self.norm_error * big_t) + w3 * abs(o[K.O_STEER]) / (self.norm_steer * big_t)

    def _cost(self, o: list) -> float:
        """The ``progress`` reward's tracking cost q of a sample, in [0, 1] (the integrand without its time weighting)."""
        w1, w2, w3 = self._weights
        c = abs(o[K.O_E]) + abs(o[K.O_YAW_RATE] - o[K.O_VX] * o[K.O_KAPPA])
        q = (w1 + w2) * c / self.norm_error + w3 * abs(o[K.O_STEER]) / self.norm_steer
        return min(1.0, q) if math.isfinite(q) else 1.0

    def step(self, action):
        if self._run is None:
            raise RuntimeError("PathFollowEnv: step() called before reset()")
        a = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        if self.normalize_actions:
            a *= self._bound
        run, o = self._run, self._o
        cmd = self._command + a * self.config.control_dt if self.action_kind == "steer-rate" else a
        cmd = self._command = clip_steer(cmd, self._limit)[0]  # as PolicyController: NaN holds the wheels straight
        for f in self._faults:
            cmd = float(f.command(o[K.O_T], cmd, o[K.O_STEER]))
        # the simulator's order on a sample: the command's check, then the sample's end conditions, then the plant step
        if not math.isfinite(cmd):
            return self._ended(L.COMMAND, o, 0.0)
        if self._pending != L.GOING:
            return self._ended(self._pending, o, 0.0)
        if not L.step(run, cmd):
            return self._ended(L.PLANT, run.obs.tolist(), 0.0)
        o = run.obs.tolist()
        g = self._integrand(o)
        progress = self._progress
        code = L.end_code(run.obs, run.ends, run.lane)  # checked here, not at the next step: the agent sees the end with the sample
        self._progress = float(run.lane[L.L_PROGRESS])
        if self.reward_kind == "progress":
            reward = (self._progress - progress) / self.path.length * (1.0 - self._cost(o))
        else:
            reward = -0.5 * (self._g + g) * (o[K.O_T] - self._o[K.O_T])
        self._g, self._o = g, o
        self._trail.append((o[K.O_X], o[K.O_Y]))
        obs = self._measure(o)
        if code == L.GOING:
            return obs, reward, False, False, {"status": "running"}
        return self._ended(code, o, reward, obs)

    def _ended(self, code: int, o: list, reward: float, obs: np.ndarray | None = None):
        """The step that ends the episode with end ``code`` on sample ``o`` (``obs`` None: the last observation again)."""
        run = self._run
        assert run is not None  # only a running episode ends
        status, message = L.finish(run, code, o)
        if status in FAILURES:
            reward -= self.failure_penalty
        truncated = code in L.TRUNCATING
        L.close(run)
        self._run = None
        if obs is None:
            obs = np.array(self._m, dtype=np.float64)
        return obs, reward, not truncated, truncated, {"status": status, "message": message}

    def render(self):
        """An RGB frame (height, width, 3) of the car on its path with ``render_mode="rgb_array"``; None otherwise or before reset."""
        if self.render_mode is None or self._o is None:
            return None
        if self._frame is None:
            from pathfollow.metrics.cones import cone_xy
            from pathfollow.reports.env_frame import EnvFrame  # matplotlib only here: the env imports without it

            self._frame = EnvFrame(self.path, self.case.vehicle, cone_xy(self._cones) if self._cones is not None else None)
        o = self._o
        text = f"t = {o[K.O_T]:5.2f} s  v = {3.6 * o[K.O_VX]:.0f} km/h  e = {o[K.O_E]:+.2f} m"
        return self._frame.draw(o[K.O_X], o[K.O_Y], o[K.O_YAW], o[K.O_STEER], self._trail, text)

    def close(self) -> None:
        if self._run is not None:
            L.close(self._run)
            self._run = None
        if self._frame is not None:
            self._frame.close()
            self._frame = None
        super().close()

    @property
    def measurement(self) -> Measurement:
        """The last observation as a :class:`Measurement` (named fields)."""
        return self._m


def observation_index(name: str) -> int:
    """Position of a Measurement field in the observation vector."""
    if name not in MEASUREMENT_FIELDS:
        raise ValidationError("observation field", name, f"known: {', '.join(MEASUREMENT_FIELDS)}")
    return MEASUREMENT_FIELDS.index(name)


__all__ = ["PathFollowEnv", "MEASUREMENT_FIELDS", "observation_index", "env_case"]
