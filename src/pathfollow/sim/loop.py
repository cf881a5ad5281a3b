"""The closed loop, declared once: start a run, step it, and the end conditions (issue 28).

Every driver of a run uses these, so they cannot drift apart: the simulator's Python
loop (:func:`pathfollow.sim.simulator.simulate`), its compiled chunk runner
(:mod:`pathfollow.sim.compiled_loop`) and the Gymnasium environment
(:mod:`pathfollow.envs.path_follow`), whose agent is the controller. A driver

1. calls :func:`start` once: the kernel compiled (or loaded), controller, observer and faults
   reset, the initial state on the path's first point and its observation, and the run's
   end conditions packed into a vector ``ends`` and its running state into a vector ``lane``;
2. per control sample, records the observation ``run.obs``, computes a steer command on it,
   and calls :func:`end_code` (``COMMAND`` first where the command is not finite); while the
   code is ``GOING``, :func:`step` advances the plant one control period (``PLANT`` where it fails);
3. words the code with :func:`finish` and releases the plant with :func:`close`.

:func:`end_code` is a plain compiled function of three float vectors (the observation, the
run's ``ends`` and its ``lane``), so a lockstep batch (issue 27) runs it per lane on rows of
structure-of-arrays storage, as the compiled chunk runner does on one run.

End conditions, in order, on the sample just recorded (the first that holds ends the run):
off-path ``|e| > sim.max_lateral_error``; spun ``|beta| > sim.max_sideslip``; with
``sim.duration > 0`` completed at ``t >= duration``, else completed at the path's end
(progress, the arc length gained, >= length; an open path also at ``s >= length``) or
stopped (a profile ending at 0: within ``STOP_ZONE`` of the end slower than ``STOP_SPEED``);
stalled (less than ``STALL_DISTANCE`` of progress within ``sim.stall_time``, not with a
duration); timeout (``t >= max_time`` or ``n_max`` samples).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numba import njit

from pathfollow.controllers.base import ControlContext
from pathfollow.models.external import is_external
from pathfollow.models.registry import get_model
from pathfollow.params.vehicle import C_CLASS, VehicleParams
from pathfollow.sim import kernel as K
from pathfollow.sim.config import SimConfig
from pathfollow.sim.fault_base import Fault
from pathfollow.sim.plant import PlantSetup

if TYPE_CHECKING:
    from pathfollow.paths.reference_path import ReferencePath

SPEED_PREVIEW_M = 2.0
SPEED_PREVIEW_S = 0.5
STOP_SPEED = 0.05  # m/s: a car this slow within STOP_ZONE of the end of a profile ending at 0 has arrived
STOP_ZONE = 5.0  # m
STALL_DISTANCE = 1.0  # m of progress along the path that must be gained within SimConfig.stall_time

STATUSES = ("completed", "off-path", "spun", "diverged", "timeout", "plant-limit")

# end codes (GOING: the run goes on); COMMAND and PLANT are the drivers' own checks
END_NAMES = ("", "command", "off-path", "spun", "duration", "end", "stopped", "stalled", "timeout", "plant")
GOING, COMMAND, OFF_PATH, SPUN, DURATION, END, STOPPED, STALLED, TIMEOUT, PLANT = range(10)
TRUNCATING = (DURATION, STALLED, TIMEOUT)  # the codes that cut a run short rather than end it (the env's ``truncated``)

# layout of a run's end-condition vector (constant over the run)
E_MAX_E, E_MAX_BETA, E_DURATION, E_END_S, E_LENGTH, E_CLOSED, E_STOPS, E_MAX_TIME, E_N_MAX, E_STALL_TIME = range(10)
E_STOP_ZONE, E_STOP_SPEED, E_STALL_DISTANCE = range(10, 13)
N_ENDS = 13
# layout of a run's running state: progress along the path, the last s, the stall mark and deadline, samples
L_PROGRESS, L_S_PREV, L_STALL_MARK, L_STALL_DEADLINE, L_K = range(5)
N_LANE = 5


class Run:
    """One run between :func:`start` and :func:`close`: the kernel, its arrays, the faults and the end state."""

    __slots__ = ("observe", "kernel_step", "x", "p", "path2d", "cfg", "obs", "actuator", "speed0", "external", "faults", "ends", "lane", "prepared")
    observe: Any  # compiled observe(x, p, path2d, cfg, obs), or the external plant's
    kernel_step: Any  # compiled step(x, p, path2d, cfg, obs) -> ok, or the external plant's
    x: np.ndarray  # plant state
    p: np.ndarray  # packed plant parameters
    path2d: np.ndarray  # the path's columns, as the kernel reads them
    cfg: np.ndarray  # kernel configuration (K.C_* layout)
    obs: np.ndarray  # the observation (K.O_* layout)
    actuator: Any
    speed0: float
    external: Any  # ExternalKernel, or None for a native plant
    faults: tuple[Fault[Any], ...]
    ends: np.ndarray  # end conditions (E_* layout)
    lane: np.ndarray  # running state of the end conditions (progress, stall mark, sample count)
    prepared: Prepared  # what another start on the same path, plant and configuration can reuse


def default_max_time(path: ReferencePath, speed: float) -> float:
    mean_speed = float(np.mean(path.speed)) if np.any(path.speed > 0) else max(speed, 1.0)
    return 2.5 * path.length / max(mean_speed, 1.0) + 20.0


def end_conditions(path: ReferencePath, config: SimConfig, speed0: float) -> np.ndarray:
    """The run's end-condition vector (``E_*`` layout)."""
    max_time = config.max_time if config.max_time > 0 else default_max_time(path, speed0)
    if config.duration > 0:
        max_time = max(max_time, config.duration + config.control_dt)
    ends = np.zeros(N_ENDS)
    ends[E_MAX_E], ends[E_MAX_BETA], ends[E_DURATION] = config.max_lateral_error, config.max_sideslip, config.duration
    ends[E_END_S], ends[E_LENGTH], ends[E_CLOSED] = path.length - 1e-6, path.length, float(path.closed)
    ends[E_STOPS] = float((not path.closed) and float(path.speed[-1]) <= STOP_SPEED)
    ends[E_MAX_TIME], ends[E_N_MAX] = max_time, float(int(math.ceil(max_time / config.control_dt)) + 2)
    ends[E_STALL_TIME] = config.stall_time if config.stall_time > 0 else math.inf
    ends[E_STOP_ZONE], ends[E_STOP_SPEED], ends[E_STALL_DISTANCE] = STOP_ZONE, STOP_SPEED, STALL_DISTANCE
    return ends


class Prepared:
    """What :func:`start` computes that no run's start changes, for one path, plant and configuration (its
    start's offset, heading and seed aside): the kernel, the packed plant and path, the kernel configuration
    but the speed target, the end conditions. An env that resets the same car on the same path again and
    again starts each episode from it (``start(..., prepared=run.prepared)``)."""

    __slots__ = ("path", "plant", "key", "model", "external", "observe", "kernel_step", "p", "path2d", "cfg", "actuator", "speed0", "heading0", "ends")
    path: ReferencePath
    plant: PlantSetup
    key: tuple[Any, ...]  # the configuration's fields but the start's (_START_FIELDS)
    model: Any
    external: bool  # an external plant: its kernel is built per run
    observe: Any
    kernel_step: Any
    p: np.ndarray  # the packed plant (each run takes a copy)
    path2d: np.ndarray
    cfg: np.ndarray  # the kernel configuration but C_SPEED_TARGET (each run takes a copy)
    actuator: tuple[float, float, float]
    speed0: float
    heading0: float
    ends: np.ndarray

    def fits(self, path: ReferencePath, plant: PlantSetup, config: SimConfig) -> bool:
        return self.path is path and self.plant is plant and self.key == _start_key(config)


_START_FIELDS = ("initial_offset", "initial_heading", "seed")  # the fields a run's start reads; prepare reads none of them


_PREPARE_FIELDS = tuple(f.name for f in dataclasses.fields(SimConfig) if f.name not in _START_FIELDS)


def _start_key(config: SimConfig) -> tuple[Any, ...]:
    return tuple(getattr(config, name) for name in _PREPARE_FIELDS)


def prepare(path: ReferencePath, plant: PlantSetup, config: SimConfig) -> Prepared:
    """The kernel compiled (or loaded), the plant and path packed, and what else :class:`Prepared` holds."""
    prep = Prepared()
    prep.path, prep.plant, prep.key = path, plant, _start_key(config)
    model = prep.model = get_model(plant.model)
    prep.p = plant.pack()
    prep.external = is_external(model)
    if not prep.external:  # (an external plant's kernel is its run's own: built in start)
        from pathfollow.sim.kernel_lanes import make_step_lanes, resolve

        lanes = resolve(model, config.integrator, prep.p, config.plant_kernel) == "lanes"
        # (two arguments for the scalar kernel: the studies wrap make_kernel with that signature)
        prep.observe, prep.kernel_step = K.make_kernel(model, config.integrator, make_step_lanes) if lanes else K.make_kernel(model, config.integrator)
    vehicle = plant.vehicle
    prep.actuator = (vehicle.max_steer_angle, vehicle.max_steer_rate, vehicle.steering_time_constant)
    prep.speed0 = float(path.speed[0]) if config.initial_speed < 0 else config.initial_speed
    prep.heading0 = float(path.heading_at(0.0))  # (at a scalar s: a scalar)
    prep.path2d = K.pack_path(path)
    # the window covers the travel of one sample plus a margin: O(1) per step
    travel = 1.5 * max(float(np.max(path.speed)), prep.speed0, 1.0) * config.control_dt
    cfg = prep.cfg = np.zeros(K.N_CFG)
    cfg[K.C_N_SUB] = config.substeps
    cfg[K.C_DT] = config.plant_dt
    cfg[K.C_DS] = path.ds
    cfg[K.C_LENGTH] = path.length
    cfg[K.C_CLOSED] = 1.0 if path.closed else 0.0
    cfg[K.C_TURN] = path.total_turn
    cfg[K.C_WINDOW] = path.window_segments(travel + 1.5)
    cfg[K.C_LF] = vehicle.cg_to_front_axle
    cfg[K.C_MAX_ANGLE], cfg[K.C_MAX_RATE], cfg[K.C_TAU] = prep.actuator
    cfg[K.C_SPEED_PREVIEW_M] = SPEED_PREVIEW_M
    cfg[K.C_SPEED_PREVIEW_S] = SPEED_PREVIEW_S
    prep.ends = end_conditions(path, config, prep.speed0)
    return prep


def start(path: ReferencePath, plant: PlantSetup, config: SimConfig, *, controller: Any = None, observer: Any = None, nominal_vehicle: VehicleParams = C_CLASS,
          faults: Sequence[Fault[Any]] = (), prepared: Prepared | None = None) -> Run:
    """Compile (or load) the kernel, pack the plant, reset controller (None: an outside agent), observer and
    faults, and observe the initial state: on the first path point, aligned, at the profile's first speed.
    ``prepared``: an earlier run's ``run.prepared``, used where it fits this path, plant and configuration."""
    if prepared is None or not prepared.fits(path, plant, config):
        prepared = prepare(path, plant, config)
    run = Run()
    run.prepared = prepared
    run.p = prepared.p.copy()  # (a fault may write into its run's copy)
    run.external = None
    if prepared.external:
        from pathfollow.sim.external import ExternalKernel

        run.external = ExternalKernel(prepared.model.build(plant))
        run.observe, run.kernel_step = run.external.observe, run.external.step
    else:
        run.observe, run.kernel_step = prepared.observe, prepared.kernel_step
    context = ControlContext(path=path, vehicle=nominal_vehicle, control_dt=config.control_dt)
    if controller is not None:
        controller.reset(context)
    if observer is not None:
        observer.reset(context)
    run.faults = tuple(faults)
    if run.faults:
        rng = np.random.default_rng(config.seed)
        for f in run.faults:
            f.reset(rng, context, run.p, plant)
    run.actuator = list(prepared.actuator)
    run.speed0 = prepared.speed0
    x0, y0 = path.position(0.0, config.initial_offset)
    yaw0 = prepared.heading0 + config.initial_heading
    if run.external is not None:
        run.x = run.external.start(float(x0), float(y0), float(yaw0), run.speed0)
    else:
        run.x = prepared.model.initial_state(float(x0), float(y0), float(yaw0), run.speed0, run.p).astype(float)
    _initial_observation(run, path, prepared, float(x0), float(y0), yaw0)
    run.ends = prepared.ends.copy()
    # no progress yet; STALL_DISTANCE must be gained within stall_time, again and again
    run.lane = np.array([0.0, run.obs[K.O_S], STALL_DISTANCE, float(run.obs[K.O_T]) + run.ends[E_STALL_TIME], 0.0])
    return run


def _initial_observation(run: Run, path: ReferencePath, prepared: Prepared, x0: float, y0: float, yaw0: float) -> None:
    """The kernel's configuration vector and the observation of the initial state."""
    run.path2d = prepared.path2d
    cfg = run.cfg = prepared.cfg.copy()
    lf = cfg[K.C_LF]
    obs = run.obs = np.zeros(K.N_OBS)
    # the car starts at s = 0: search there, so a path that passes the start again later
    # (an overlapping loop) cannot claim the start
    pr = path.project(x0, y0, s_hint=0.0)
    pf = path.project(x0 + lf * math.cos(yaw0), y0 + lf * math.sin(yaw0), s_hint=0.0)
    obs[K.O_INDEX] = pr.index
    obs[K.O_INDEX_FRONT] = pf.index
    cfg[K.C_SPEED_TARGET] = path.speed_at(pr.s + SPEED_PREVIEW_M + SPEED_PREVIEW_S * run.speed0)
    run.observe(run.x, run.p, run.path2d, cfg, obs)
    # compile (or load) the step kernel now, taking no plant step, so wall time is the loop alone (once a
    # process: after that the call only costs an episode's reset its time)
    if run.external is not None or run.kernel_step not in _WARM:
        warm_cfg = cfg.copy()
        warm_cfg[K.C_N_SUB] = 0
        run.kernel_step(run.x.copy(), run.p.copy(), run.path2d, warm_cfg, obs.copy())
        if run.external is None:  # (an external plant's step is its run's own)
            _WARM.add(run.kernel_step)


_WARM: set[Any] = set()  # the compiled step kernels this process has called once


def start_failure(run: Run) -> tuple[str, str] | None:
    """(status, message) where the plant failed before the first sample (an external plant's start), else None."""
    return run.external.failure if run.external is not None else None


@njit(cache=True)
def end_code(obs: np.ndarray, ends: np.ndarray, lane: np.ndarray) -> int:
    """The end code of the sample ``obs`` just recorded (``GOING``: none), advancing ``lane``
    (progress, stall mark, sample count). Plain arithmetic on float vectors: one lane of a batch."""
    t = obs[K.O_T]
    s = obs[K.O_S]
    length = ends[E_LENGTH]
    closed = ends[E_CLOSED] > 0.5
    ds_step = s - lane[L_S_PREV]
    if closed:  # across the seam of a closed path: the short way round
        ds_step = (ds_step + 0.5 * length) % length - 0.5 * length
    progress = lane[L_PROGRESS] + ds_step
    lane[L_PROGRESS] = progress
    lane[L_S_PREV] = s
    lane[L_K] += 1.0
    duration = ends[E_DURATION]
    if abs(obs[K.O_E]) > ends[E_MAX_E]:
        return OFF_PATH
    if abs(obs[K.O_BETA]) > ends[E_MAX_BETA]:
        return SPUN
    if duration > 0:
        if t >= duration - 1e-9:
            return DURATION
    elif progress >= ends[E_END_S] or (not closed and s >= ends[E_END_S]):
        return END
    elif ends[E_STOPS] > 0.5 and s >= length - ends[E_STOP_ZONE] and abs(obs[K.O_VX]) < ends[E_STOP_SPEED]:
        return STOPPED
    if progress >= lane[L_STALL_MARK]:
        lane[L_STALL_MARK] = progress + ends[E_STALL_DISTANCE]
        lane[L_STALL_DEADLINE] = t + ends[E_STALL_TIME]
    elif t >= lane[L_STALL_DEADLINE] and duration <= 0:
        return STALLED
    if t >= ends[E_MAX_TIME] - 1e-9 or lane[L_K] >= ends[E_N_MAX]:
        return TIMEOUT
    return GOING


def step(run: Run, command: float) -> bool:
    """Advance the plant one control period under the steer ``command`` (the faults' plant hooks
    first, at the sample's t and s); False where it failed (``PLANT``)."""
    cfg, obs = run.cfg, run.obs
    if run.faults:
        t, s, p, actuator = float(obs[K.O_T]), float(obs[K.O_S]), run.p, run.actuator
        for f in run.faults:
            f.plant(t, s, p, actuator)
        cfg[K.C_MAX_ANGLE], cfg[K.C_MAX_RATE], cfg[K.C_TAU] = actuator
    cfg[K.C_STEER_CMD] = command
    return run.kernel_step(run.x, run.p, run.path2d, cfg, obs)  # type: ignore[no-any-return]  # a compiled kernel's (or the external plant's) ok


def past(value: float, limit: float) -> str:
    """``value`` with enough digits to read as over ``limit`` (20.04 > 20, not 20.0 > 20.0)."""
    for digits in range(2, 10):
        text = f"{value:.{digits}f}"
        if float(text) > limit:
            return text
    return repr(value)


def end_status(code: int, o: Sequence[float], ends: np.ndarray, progress: float) -> tuple[str, str]:
    """(status, message) of the end ``code`` on the last sample ``o`` (an observation)."""
    t = o[K.O_T]
    max_e, max_beta, length = float(ends[E_MAX_E]), float(ends[E_MAX_BETA]), float(ends[E_LENGTH])
    if code == COMMAND:
        return "diverged", f"controller returned a non-finite steer command at t={t:.3f} s"
    if code == OFF_PATH:
        return "off-path", f"|lateral error| {past(abs(o[K.O_E]), max_e)} m > {max_e:g} m at t={t:.2f} s"
    if code == SPUN:
        return "spun", f"|beta| {past(math.degrees(abs(o[K.O_BETA])), math.degrees(max_beta))} deg > {math.degrees(max_beta):.6g} deg at t={t:.2f} s"
    if code in (DURATION, END):
        return "completed", ""
    if code == STOPPED:
        return "completed", "stopped at the end of the path"
    if code == PLANT:
        return "diverged", f"non-finite plant state at t={t:.3f} s"
    if code == STALLED:
        return "timeout", (f"no progress along the path: less than {STALL_DISTANCE:g} m in {float(ends[E_STALL_TIME]):g} s, at t={t:.1f} s "
                           f"(progress {progress:.1f} of {length:.1f} m)")
    return "timeout", f"path not finished after {t:.1f} s (progress {progress:.1f} of {length:.1f} m)"


def finish(run: Run, code: int, last: Sequence[float]) -> tuple[str, str]:
    """(status, message) of a run that ended with ``code`` on the sample ``last``; an external
    plant's own failure (``plant-limit``) names a divergence it caused."""
    status, message = end_status(code, last, run.ends, float(run.lane[L_PROGRESS]))
    if status == "diverged" and run.external is not None and run.external.failure is not None:
        status, message = run.external.failure
    return status, message


def close(run: Run) -> None:
    """Release the plant (an external plant's process or FMU instance; nothing for a native one)."""
    if run.external is not None:
        run.external.close()
