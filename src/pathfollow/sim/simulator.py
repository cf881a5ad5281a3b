"""Closed-loop simulator: plant at ``plant_dt`` (RK4), controller at ``control_dt`` (ZOH).

Per control sample: the observation (pose, velocities, path errors) is turned
into a :class:`Measurement`, the sideslip observer updates, faults may corrupt
the measurement, the controller computes a steer command (timed), and one
compiled call advances the plant through the steering actuator to the next
sample. A run ends with a status, never with a traceback for a physical
failure: ``completed``, ``off-path``, ``spun``, ``diverged``, ``timeout``, or
``plant-limit`` (an external plant left the range its equations hold in).

An external plant (:mod:`pathfollow.models.external`: CommonRoad's multi-body
model, an FMU) runs through the same loop with a Python kernel of the same
signature (:mod:`pathfollow.sim.external`); the compiled path is untouched.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, NamedTuple, Sequence

import numpy as np

from pathfollow import interrupts
from pathfollow.controllers.base import ControlContext, Controller, Measurement
from pathfollow.errors import ControllerError
from pathfollow.models.external import is_external
from pathfollow.models.registry import get_model
from pathfollow.params.vehicle import C_CLASS, VehicleParams
from pathfollow.sim import kernel as K
from pathfollow.sim.config import SimConfig
from pathfollow.sim.fault_base import Fault, distinct_faults
from pathfollow.sim.plant import PlantSetup  # noqa: F401 - part of this module's API
from pathfollow.sim.trace_buffer import TRACE_CHUNK, TRACE_COLUMNS, TraceBuffer as _TraceBuffer  # noqa: F401 - part of this module's API

SPEED_PREVIEW_M = 2.0
SPEED_PREVIEW_S = 0.5
STOP_SPEED = 0.05  # m/s: a car this slow within STOP_ZONE of the end of a profile ending at 0 has arrived
STOP_ZONE = 5.0  # m
STALL_DISTANCE = 1.0  # m of progress along the path that must be gained within SimConfig.stall_time

STATUSES = ("completed", "off-path", "spun", "diverged", "timeout", "plant-limit")



@dataclasses.dataclass
class SimResult:
    status: str
    columns: dict[str, np.ndarray]
    sim_time_s: float
    wall_time_s: float
    controller: str
    controller_stats: dict[str, Any]
    diagnostic_names: tuple[str, ...]
    message: str = ""
    fault_log: list[str] = dataclasses.field(default_factory=list)
    trace_file: str | None = None  # where the full trace was streamed (then ``columns`` holds only the kept ones)
    recorded_samples: int = 0
    call_wall_time_s: float = 0.0  # the whole simulate() call: set-up, loop (wall_time_s) and trace assembly

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def to_frame(self):
        import pandas as pd

        return pd.DataFrame(self.columns)

    def to_csv_text(self) -> str:
        """The trace as the CSV text ``pathfollow.io.write_frame_csv(to_frame())`` writes
        (``%.10g``, non-finite values as empty cells), without importing pandas."""
        from pathfollow.io import trace_csv_lines

        return "\n".join([",".join(self.columns), *trace_csv_lines(self.columns)]) + "\n"

    @property
    def n_samples(self) -> int:
        return int(self.columns["t"].shape[0]) if "t" in self.columns else self.recorded_samples


def default_max_time(path, speed: float) -> float:
    mean_speed = float(np.mean(path.speed)) if np.any(path.speed > 0) else max(speed, 1.0)
    return 2.5 * path.length / max(mean_speed, 1.0) + 20.0


class _Run:
    """What the loop works on: the compiled kernel, its arrays and the actuator limits."""

    __slots__ = ("observe", "step", "x", "p", "path2d", "cfg", "obs", "actuator", "speed0", "external")


class _Ends(NamedTuple):
    """The end conditions of a run, fixed before the loop."""

    max_e: float
    max_beta: float
    duration: float
    end_s: float
    length: float
    closed: bool
    stops_at_end: bool
    max_time: float
    n_max: int
    stall_time: float


def _set_up(path, controller, plant: PlantSetup, config: SimConfig, observer, nominal_vehicle: VehicleParams, faults: Sequence[Fault]) -> _Run:
    """Compile (or load) the kernel, pack the plant and reset controller, observer and faults."""
    run = _Run()
    model = get_model(plant.model)
    run.p = plant.pack()
    run.external = None
    if is_external(model):
        from pathfollow.sim.external import ExternalKernel

        run.external = ExternalKernel(model.build(plant))
        run.observe, run.step = run.external.observe, run.external.step
    else:
        run.observe, run.step = K.make_kernel(model)
    rng = np.random.default_rng(config.seed)
    context = ControlContext(path=path, vehicle=nominal_vehicle, control_dt=config.control_dt)
    controller.reset(context)
    if observer is not None:
        observer.reset(context)
    for f in faults:
        f.reset(rng, context, run.p, plant)
    vehicle = plant.vehicle
    run.actuator = [vehicle.max_steer_angle, vehicle.max_steer_rate, vehicle.steering_time_constant]
    # initial condition: on the first path point, aligned, at the profile's first speed
    run.speed0 = float(path.speed[0]) if config.initial_speed < 0 else config.initial_speed
    x0, y0 = path.position(0.0, config.initial_offset)
    yaw0 = path.heading_at(0.0) + config.initial_heading
    if run.external is not None:
        run.x = run.external.start(float(x0), float(y0), float(yaw0), run.speed0)
    else:
        run.x = model.initial_state(float(x0), float(y0), float(yaw0), run.speed0, run.p).astype(float)
    _initial_observation(run, path, config, float(x0), float(y0), yaw0, vehicle.cg_to_front_axle)
    return run


def _initial_observation(run: _Run, path, config: SimConfig, x0: float, y0: float, yaw0: float, lf: float) -> None:
    """The kernel's configuration vector and the observation of the initial state."""
    run.path2d = K.pack_path(path)
    # the window covers the travel of one sample plus a margin: O(1) per step
    travel = 1.5 * max(float(np.max(path.speed)), run.speed0, 1.0) * config.control_dt
    cfg = run.cfg = np.zeros(K.N_CFG)
    cfg[K.C_N_SUB] = config.substeps
    cfg[K.C_DT] = config.plant_dt
    cfg[K.C_DS] = path.ds
    cfg[K.C_LENGTH] = path.length
    cfg[K.C_CLOSED] = 1.0 if path.closed else 0.0
    cfg[K.C_TURN] = path.total_turn
    cfg[K.C_WINDOW] = path.window_segments(travel + 1.5)
    cfg[K.C_LF] = lf
    cfg[K.C_MAX_ANGLE], cfg[K.C_MAX_RATE], cfg[K.C_TAU] = run.actuator
    obs = run.obs = np.zeros(K.N_OBS)
    # the car starts at s = 0: search there, so a path that passes the start again later
    # (an overlapping loop) cannot claim the start
    pr = path.project(x0, y0, s_hint=0.0)
    pf = path.project(x0 + lf * math.cos(yaw0), y0 + lf * math.sin(yaw0), s_hint=0.0)
    obs[K.O_INDEX] = pr.index
    obs[K.O_INDEX_FRONT] = pf.index
    cfg[K.C_SPEED_PREVIEW_M] = SPEED_PREVIEW_M
    cfg[K.C_SPEED_PREVIEW_S] = SPEED_PREVIEW_S
    cfg[K.C_SPEED_TARGET] = path.speed_at(pr.s + SPEED_PREVIEW_M + SPEED_PREVIEW_S * run.speed0)
    run.observe(run.x, run.p, run.path2d, cfg, obs)
    # compile (or load) the step kernel now, taking no plant step, so wall time is the loop alone
    warm_cfg = cfg.copy()
    warm_cfg[K.C_N_SUB] = 0
    run.step(run.x.copy(), run.p.copy(), run.path2d, warm_cfg, obs.copy())


def _end_conditions(path, config: SimConfig, speed0: float) -> _Ends:
    max_time = config.max_time if config.max_time > 0 else default_max_time(path, speed0)
    if config.duration > 0:
        max_time = max(max_time, config.duration + config.control_dt)
    n_max = int(math.ceil(max_time / config.control_dt)) + 2
    stops_at_end = (not path.closed) and float(path.speed[-1]) <= STOP_SPEED
    stall_time = config.stall_time if config.stall_time > 0 else math.inf
    return _Ends(config.max_lateral_error, config.max_sideslip, config.duration, path.length - 1e-6, path.length, path.closed, stops_at_end, max_time, n_max, stall_time)


def simulate(
    path,
    controller: Controller,
    plant: PlantSetup = PlantSetup(),
    config: SimConfig = SimConfig(),
    *,
    observer=None,
    nominal_vehicle: VehicleParams = C_CLASS,
    faults: Sequence[Fault] = (),
    trace_sink=None,
    keep_columns: Sequence[str] | None = None,
) -> SimResult:
    """Run one closed-loop simulation and return its trace and status.

    ``trace_sink`` (an object with ``write(columns)``, e.g. :class:`pathfollow.io.TraceWriter`)
    gets the trace in chunks of :data:`TRACE_CHUNK` samples as the run goes; with
    ``keep_columns`` the result then holds only those columns in memory (the metrics'
    inputs), so a long run's memory is a few columns, not the whole trace.
    """
    call0 = time.perf_counter()
    faults = _check_arguments(path, controller, plant, config, observer, nominal_vehicle, faults, trace_sink, keep_columns)
    run = _set_up(path, controller, plant, config, observer, nominal_vehicle, faults)
    ends = _end_conditions(path, config, run.speed0)
    use_true_beta = config.use_true_beta or observer is None
    buffer = _TraceBuffer(tuple(controller.diagnostic_names), trace_sink, keep_columns if trace_sink is not None else None)
    try:
        if run.external is not None and run.external.failure is not None:  # failed at the start: one sample, the initial one
            status, message = run.external.failure
            buffer.flush([run.obs.tolist()], [(math.nan, math.nan, 0.0) + (math.nan,) * len(controller.diagnostic_names)])
            wall = 0.0
        else:
            if config.loop != "python" and _takes_compiled(config, controller, observer, faults, run):
                from pathfollow.sim.compiled_loop import run_compiled

                end, last, progress, wall = run_compiled(run, ends, (STOP_ZONE, STOP_SPEED, STALL_DISTANCE), controller, observer, use_true_beta, buffer)
                status, message = _end_status(end, last, ends, progress)
            else:
                with interrupts.guard():  # Ctrl-C that a solver swallows (CasADi's IPOPT) still stops the run
                    status, message, wall = _loop(run, ends, controller, observer, tuple(faults), use_true_beta, buffer)
            if run.external is not None and status == "diverged" and run.external.failure is not None:
                status, message = run.external.failure
    finally:
        if run.external is not None:
            run.external.close()
    result = _result(status, message, buffer.columns(), wall, controller, faults)
    result.sim_time_s, result.recorded_samples = buffer.last_t, buffer.samples
    result.trace_file = str(getattr(trace_sink, "path", "")) or None if trace_sink is not None else None
    result.call_wall_time_s = time.perf_counter() - call0
    return result


def _takes_compiled(config: SimConfig, controller: Controller, observer, faults, run: _Run) -> bool:
    from pathfollow.sim.compiled_loop import takes_compiled

    return takes_compiled(config.loop, controller, observer, faults, run.external is not None)


def _check_arguments(path, controller, plant, config, observer, nominal_vehicle, faults, trace_sink, keep_columns) -> tuple:
    """simulate()'s arguments by type, as ValidationErrors (an API caller gets the CLI's named errors)."""
    from pathfollow.errors import ValidationError
    from pathfollow.paths.reference_path import ReferencePath
    from pathfollow.params.base import instance_of

    instance_of("path", path, ReferencePath, "a ReferencePath")
    instance_of("controller", controller, Controller, "a Controller (see pathfollow.controllers.registry.make_controller)")
    instance_of("plant", plant, PlantSetup, "a PlantSetup")
    instance_of("config", config, SimConfig, "a SimConfig")
    instance_of("nominal_vehicle", nominal_vehicle, VehicleParams, "a VehicleParams")
    if observer is not None and not (callable(getattr(observer, "update", None)) and callable(getattr(observer, "reset", None))):
        raise ValidationError("observer", type(observer).__name__, "must be a sideslip observer (reset, update) or None")
    if isinstance(faults, (str, bytes)) or not isinstance(faults, (list, tuple)) or not all(isinstance(f, Fault) for f in faults):
        raise ValidationError("faults", faults, "must be a list of Fault objects (see pathfollow.sim.faults.parse_fault)")
    if trace_sink is not None and not callable(getattr(trace_sink, "write", None)):
        raise ValidationError("trace_sink", type(trace_sink).__name__, "must have write(columns)")
    if keep_columns is not None and (isinstance(keep_columns, str) or not all(isinstance(c, str) for c in keep_columns)):
        raise ValidationError("keep_columns", keep_columns, "must be a list of column names")
    if not isinstance(plant.vehicle, VehicleParams) or not isinstance(plant.model, str):
        raise ValidationError("plant", plant, "needs a model name and a VehicleParams")
    return distinct_faults(faults)


def _loop(run: _Run, ends: _Ends, controller: Controller, observer, faults: tuple, use_true_beta: bool, buffer: _TraceBuffer):
    """The per-sample loop (hot: locals only, one compiled call per sample)."""
    obs, cfg, x, p, path2d, step, actuator = run.obs, run.cfg, run.x, run.p, run.path2d, run.step, run.actuator
    max_e, max_beta, duration, end_s, length, closed, stops_at_end, max_time, n_max, stall_time = ends
    i_t, i_beta, i_steer, i_s, i_e, i_vx = K.O_T, K.O_BETA, K.O_STEER, K.O_S, K.O_E, K.O_VX
    c_max_angle, c_max_rate, c_tau, c_steer_cmd = K.C_MAX_ANGLE, K.C_MAX_RATE, K.C_TAU, K.C_STEER_CMD
    # per sample: the observation vector and (beta_est, steer_cmd, step_time_us, diagnostics...)
    obs_rows: list[list[float]] = []
    extra_rows: list[tuple] = []
    append_obs, append_extra = obs_rows.append, extra_rows.append
    flush, chunk = buffer.flush, buffer.chunk
    new_tuple, n_measurement, perf, isfinite = tuple.__new__, K.N_MEASUREMENT, time.perf_counter_ns, math.isfinite
    compute, diagnostics, has_diag = controller.compute, controller.diagnostics, len(controller.diagnostic_names) > 0
    pending = interrupts.PENDING
    progress = 0.0
    # no progress: STALL_DISTANCE along the path must be gained within stall_time, again and again
    stall_mark, stall_deadline = STALL_DISTANCE, float(obs[i_t]) + stall_time
    s_prev = obs[i_s]
    k = 0
    wall0 = time.perf_counter()
    while True:
        o = obs.tolist()
        m = new_tuple(Measurement, o[:n_measurement])
        if faults:
            for f in faults:
                m = f.measurement(m)
        beta_est = observer.update(m) if observer is not None else o[i_beta]
        if not use_true_beta:  # (a list round trip: a third of namedtuple._replace's cost)
            fields = list(m)
            fields[i_beta] = beta_est
            m = new_tuple(Measurement, fields)
        t0 = perf()
        try:
            cmd = compute(m)
        except (Exception, KeyboardInterrupt):
            raise
        except BaseException as exc:  # a plugin's SystemExit: the run's named error, never a silent exit 0
            raise ControllerError.raised(getattr(controller, "name", type(controller).__name__), exc) from exc
        step_us = (perf() - t0) * 1e-3
        if pending:  # SIGINT arrived and a C extension swallowed the KeyboardInterrupt
            interrupts.check()
        if faults:
            for f in faults:
                cmd = f.command(o[i_t], cmd, o[i_steer])
        cmd = float(cmd)
        append_obs(o)
        append_extra((beta_est, cmd, step_us) + diagnostics() if has_diag else (beta_est, cmd, step_us))
        k += 1
        if len(obs_rows) >= chunk:
            flush(obs_rows, extra_rows)
        # end conditions, checked on the state just recorded (_end_status words them)
        ds_step = o[i_s] - s_prev
        if closed:
            ds_step = (ds_step + 0.5 * length) % length - 0.5 * length
        progress += ds_step
        s_prev = o[i_s]
        end = "command" if not isfinite(cmd) else "off-path" if abs(o[i_e]) > max_e else "spun" if abs(o[i_beta]) > max_beta else None
        if end is not None:
            break
        if duration > 0:
            if o[i_t] >= duration - 1e-9:
                end = "duration"
                break
        elif progress >= end_s or (not closed and o[i_s] >= end_s):
            end = "end"
            break
        elif stops_at_end and o[i_s] >= length - STOP_ZONE and abs(o[i_vx]) < STOP_SPEED:
            end = "stopped"
            break
        if progress >= stall_mark:
            stall_mark, stall_deadline = progress + STALL_DISTANCE, o[i_t] + stall_time
        elif o[i_t] >= stall_deadline and duration <= 0:
            end = "stalled"
            break
        if o[i_t] >= max_time - 1e-9 or k >= n_max:
            end = "timeout"
            break
        if faults:
            for f in faults:
                f.plant(o[i_t], o[i_s], p, actuator)
            cfg[c_max_angle], cfg[c_max_rate], cfg[c_tau] = actuator
        cfg[c_steer_cmd] = cmd
        if not step(x, p, path2d, cfg, obs):
            end = "plant"
            break
    wall = time.perf_counter() - wall0
    flush(obs_rows, extra_rows)
    status, message = _end_status(end, o if end != "plant" else obs.tolist(), ends, progress)
    return status, message, wall


def _past(value: float, limit: float) -> str:
    """``value`` with enough digits to read as over ``limit`` (20.04 > 20, not 20.0 > 20.0)."""
    for digits in range(2, 10):
        text = f"{value:.{digits}f}"
        if float(text) > limit:
            return text
    return repr(value)


def _end_status(end: str, o: list[float], ends: _Ends, progress: float) -> tuple[str, str]:
    """(status, message) of the end condition that stopped the loop."""
    t = o[K.O_T]
    if end == "command":
        return "diverged", f"controller returned a non-finite steer command at t={t:.3f} s"
    if end == "off-path":
        return "off-path", f"|lateral error| {_past(abs(o[K.O_E]), ends.max_e)} m > {ends.max_e:g} m at t={t:.2f} s"
    if end == "spun":
        return "spun", f"|beta| {_past(math.degrees(abs(o[K.O_BETA])), math.degrees(ends.max_beta))} deg > {math.degrees(ends.max_beta):.6g} deg at t={t:.2f} s"
    if end in ("duration", "end"):
        return "completed", ""
    if end == "stopped":
        return "completed", "stopped at the end of the path"
    if end == "plant":
        return "diverged", f"non-finite plant state at t={t:.3f} s"
    if end == "stalled":
        return "timeout", f"no progress along the path: less than {STALL_DISTANCE:g} m in {ends.stall_time:g} s, at t={t:.1f} s (progress {progress:.1f} of {ends.length:.1f} m)"
    return "timeout", f"path not finished after {t:.1f} s (progress {progress:.1f} of {ends.length:.1f} m)"


def _result(status: str, message: str, columns: dict[str, np.ndarray], wall: float, controller: Controller, faults: Sequence[Fault]) -> SimResult:
    diag_names = tuple(controller.diagnostic_names)
    sim_time = float(columns["t"][-1]) if "t" in columns and columns["t"].size else 0.0
    fault_log: list[str] = []
    for f in faults:
        fault_log.extend(f.log)
    return SimResult(status, columns, sim_time, wall, controller.name, dict(controller.stats()), diag_names, message, fault_log)
