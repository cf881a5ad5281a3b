"""``pathfollow/PathFollow-v0``: the closed-loop simulator as a Gymnasium environment.

Same plant, steering actuator and limits, measurement and sideslip observer as
:func:`pathfollow.sim.simulator.simulate` (the set-up and the end conditions are
the simulator's own functions); only the controller is replaced by the agent.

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
- End: ``terminated`` on the path's end (status completed), off-path, spun or diverged;
  ``truncated`` on the run's time limit (status timeout) or on ``sim.duration``
  (status completed). ``info["status"]`` is the simulator's status (``running`` before).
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
from pathfollow.sim import simulator as S

MEASUREMENT_FIELDS = Measurement._fields
ACTIONS = ("steer", "steer-rate")
REWARDS = ("iwpei", "progress")
OBS_BOUND = 1e6


class _NoController:
    """Stands in for the agent where the simulator's set-up resets a controller."""

    def reset(self, context) -> None:
        pass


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
        from pathfollow.experiments.case import build_path_and_cones, plant_tires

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
        tire, tire_rear = plant_tires(c)
        self.path, self._cones = build_path_and_cones(c)
        self.render_mode, self.reward_kind, self.normalize_actions = render_mode, reward, normalize_actions
        self.metadata = {**self.metadata, "render_fps": round(1.0 / c.sim.control_dt)}  # one frame per control step
        self._frame = None
        self._plant = S.PlantSetup(model=c.plant, vehicle=c.vehicle, tire=tire, tire_rear=tire_rear)
        self._faults = self._make_faults(c)
        self._observer = None
        if c.observer is not None:
            from pathfollow.observers.sideslip import make_observer

            self._observer = make_observer(c.observer)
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
        self._run = None
        self._o = None

    @staticmethod
    def _make_faults(c) -> tuple:
        if not c.faults:
            return ()
        from pathfollow.sim.fault_base import distinct_faults
        from pathfollow.sim.faults import parse_fault

        faults = distinct_faults([parse_fault(spec) for spec in c.faults])
        for fault in faults:
            fault.check_plant(c.vehicle)
        return faults

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        c = self.case
        sim = c.sim
        offset = sim.initial_offset + (self.np_random.uniform(-1.0, 1.0) * self.initial_offset_range if self.initial_offset_range else 0.0)
        heading = sim.initial_heading + (self.np_random.uniform(-1.0, 1.0) * self.initial_heading_range if self.initial_heading_range else 0.0)
        run_seed = seed if seed is not None else int(self.np_random.integers(2**31))
        self.config = sim.replace(initial_offset=offset, initial_heading=heading, seed=run_seed)
        self._run = S._set_up(self.path, _NoController(), self._plant, self.config, self._observer, c.nominal_vehicle, self._faults)
        self._ends = S._end_conditions(self.path, self.config, self._run.speed0)
        self._use_true_beta = self.config.use_true_beta or self._observer is None
        self._t0 = float(self._run.obs[K.O_T])
        self._progress = 0.0
        self._command = 0.0
        self._k = 0
        o = self._run.obs.tolist()
        self._s_prev = o[K.O_S]
        # no progress: STALL_DISTANCE along the path must be gained within stall_time, again and again (simulator._loop)
        self._stall_mark, self._stall_deadline = S.STALL_DISTANCE, o[K.O_T] + self._ends.stall_time
        self._o = o
        self._g = self._integrand(o)
        self._trail = [(o[K.O_X], o[K.O_Y])]
        return self._measure(o), {"status": "running"}

    def _measure(self, o: list) -> np.ndarray:
        m = Measurement._make(o[: K.N_MEASUREMENT])
        for f in self._faults:
            m = f.measurement(m)
        if self._observer is not None:
            beta_est = self._observer.update(m)
            if not self._use_true_beta:
                m = m._replace(beta=beta_est)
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
        if not math.isfinite(cmd):
            return self._finish("command", o, -self.failure_penalty)
        for f in self._faults:
            f.plant(o[K.O_T], o[K.O_S], run.p, run.actuator)
        cfg = run.cfg
        cfg[K.C_MAX_ANGLE], cfg[K.C_MAX_RATE], cfg[K.C_TAU] = run.actuator
        cfg[K.C_STEER_CMD] = cmd
        if not run.step(run.x, run.p, run.path2d, cfg, run.obs):
            return self._finish("plant", run.obs.tolist(), -self.failure_penalty)
        o = run.obs.tolist()
        self._k += 1
        g = self._integrand(o)
        progress = self._progress
        end = self._end(o)  # advances self._progress
        if self.reward_kind == "progress":
            reward = (self._progress - progress) / self.path.length * (1.0 - self._cost(o))
        else:
            reward = -0.5 * (self._g + g) * (o[K.O_T] - self._o[K.O_T])
        self._g, self._o = g, o
        self._trail.append((o[K.O_X], o[K.O_Y]))
        obs = self._measure(o)
        if end is None:
            return obs, reward, False, False, {"status": "running"}
        status, message = S._end_status(end, o, self._ends, self._progress)
        if status in ("off-path", "spun", "diverged"):
            reward -= self.failure_penalty
        truncated = end in ("duration", "timeout", "stalled")
        self._run = None
        return obs, reward, not truncated, truncated, {"status": status, "message": message}

    def _end(self, o: list) -> str | None:
        """The simulator's end conditions on the sample just observed (simulator._loop's order)."""
        e = self._ends
        ds_step = o[K.O_S] - self._s_prev
        if e.closed:
            ds_step = (ds_step + 0.5 * e.length) % e.length - 0.5 * e.length
        self._progress += ds_step
        self._s_prev = o[K.O_S]
        if abs(o[K.O_E]) > e.max_e:
            return "off-path"
        if abs(o[K.O_BETA]) > e.max_beta:
            return "spun"
        if e.duration > 0:
            if o[K.O_T] >= e.duration - 1e-9:
                return "duration"
        elif self._progress >= e.end_s or (not e.closed and o[K.O_S] >= e.end_s):
            return "end"
        elif e.stops_at_end and o[K.O_S] >= e.length - S.STOP_ZONE and abs(o[K.O_VX]) < S.STOP_SPEED:
            return "stopped"
        if self._progress >= self._stall_mark:
            self._stall_mark, self._stall_deadline = self._progress + S.STALL_DISTANCE, o[K.O_T] + e.stall_time
        elif o[K.O_T] >= self._stall_deadline and e.duration <= 0:
            return "stalled"
        if o[K.O_T] >= e.max_time - 1e-9 or self._k + 1 >= e.n_max:
            return "timeout"
        return None

    def _finish(self, end: str, o: list, reward: float):
        status, message = S._end_status(end, o, self._ends, self._progress)
        self._run = None
        return np.array(self._m, dtype=np.float64), reward, True, False, {"status": status, "message": message}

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
