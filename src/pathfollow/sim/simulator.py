"""Closed-loop simulator: plant at ``plant_dt`` (RK4), controller at ``control_dt`` (ZOH).

Per control sample: the observation (pose, velocities, path errors) is turned
into a :class:`Measurement`, the sideslip observer updates, faults may corrupt
the measurement, the controller computes a steer command (timed), and one
compiled call advances the plant through the steering actuator to the next
sample. A run ends with a status, never with a traceback for a physical
failure: ``completed``, ``off-path``, ``spun``, ``diverged``, ``timeout``, or
``plant-limit`` (an external plant left the range its equations hold in).

The run's set-up, plant step and end conditions are :mod:`pathfollow.sim.loop`'s, shared with
the compiled loop and the Gymnasium environment; this module drives them and records the trace.
An external plant (:mod:`pathfollow.models.external`: CommonRoad's multi-body
model, an FMU) runs through the same loop with a Python kernel of the same
signature (:mod:`pathfollow.sim.external`); the compiled path is untouched.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from pathfollow import interrupts
from pathfollow.controllers.base import Controller, Measurement
from pathfollow.errors import ControllerError, steer_command
from pathfollow.params.vehicle import C_CLASS, VehicleParams
from pathfollow.sim import kernel as K
from pathfollow.sim import loop as L
from pathfollow.sim.config import SimConfig
from pathfollow.sim.fault_base import Fault, distinct_faults
from pathfollow.sim.loop import STALL_DISTANCE, STATUSES, STOP_SPEED, STOP_ZONE, default_max_time  # noqa: F401 - part of this module's API
from pathfollow.sim.plant import PlantSetup  # noqa: F401 - part of this module's API
from pathfollow.sim.trace_buffer import TRACE_CHUNK, TRACE_COLUMNS, TraceBuffer as _TraceBuffer  # noqa: F401 - part of this module's API

if TYPE_CHECKING:
    from pathfollow.paths.reference_path import ReferencePath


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

    def to_frame(self) -> Any:  # a pandas DataFrame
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


def simulate(
    path: ReferencePath,
    controller: Controller[Any],
    plant: PlantSetup = PlantSetup(),
    config: SimConfig = SimConfig(),
    *,
    observer: Any = None,
    nominal_vehicle: VehicleParams = C_CLASS,
    faults: Sequence[Fault[Any]] = (),
    trace_sink: Any = None,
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
    run = L.start(path, plant, config, controller=controller, observer=observer, nominal_vehicle=nominal_vehicle, faults=faults)
    use_true_beta = config.use_true_beta or observer is None
    buffer = _TraceBuffer(tuple(controller.diagnostic_names), trace_sink, keep_columns if trace_sink is not None else None)
    try:
        failure = L.start_failure(run)
        if failure is not None:  # failed at the start: one sample, the initial one
            status, message = failure
            buffer.flush([run.obs.tolist()], [(math.nan, math.nan, 0.0) + (math.nan,) * len(controller.diagnostic_names)])
            wall = 0.0
        else:
            if config.loop != "python" and _takes_compiled(config, controller, observer, faults, run):
                from pathfollow.sim.compiled_loop import run_compiled

                code, last, wall = run_compiled(run, controller, observer, use_true_beta, buffer)
            else:
                with interrupts.guard():  # Ctrl-C that a solver swallows (CasADi's IPOPT) still stops the run
                    code, last, wall = _loop(run, controller, observer, use_true_beta, buffer)
            status, message = L.finish(run, code, last)
    finally:
        L.close(run)
    result = _result(status, message, buffer.columns(), wall, controller, faults)
    result.sim_time_s, result.recorded_samples = buffer.last_t, buffer.samples
    result.trace_file = str(getattr(trace_sink, "path", "")) or None if trace_sink is not None else None
    result.call_wall_time_s = time.perf_counter() - call0
    return result


def _takes_compiled(config: SimConfig, controller: Controller[Any], observer: Any, faults: Any, run: L.Run) -> bool:
    from pathfollow.sim.compiled_loop import takes_compiled

    return takes_compiled(config.loop, controller, observer, faults, run.external is not None)


def _check_arguments(path: Any, controller: Any, plant: Any, config: Any, observer: Any, nominal_vehicle: Any, faults: Any, trace_sink: Any,
                     keep_columns: Any) -> tuple[Fault[Any], ...]:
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


def _loop(run: L.Run, controller: Controller[Any], observer: Any, use_true_beta: bool, buffer: _TraceBuffer) -> tuple[int, list[float], float]:
    """The per-sample Python loop (hot: locals only; per sample the controller, the compiled end
    conditions and one compiled plant call): (end code, last sample, loop wall time s)."""
    obs, ends, lane, faults = run.obs, run.ends, run.lane, run.faults
    i_t, i_beta, i_steer = K.O_T, K.O_BETA, K.O_STEER
    # per sample: the observation vector and (beta_est, steer_cmd, step_time_us, diagnostics...)
    obs_rows: list[list[float]] = []
    extra_rows: list[tuple[float, ...]] = []
    append_obs, append_extra = obs_rows.append, extra_rows.append
    flush, chunk = buffer.flush, buffer.chunk
    new_tuple, n_measurement, perf, isfinite = tuple.__new__, K.N_MEASUREMENT, time.perf_counter_ns, math.isfinite
    compute, diagnostics, has_diag = controller.compute, controller.diagnostics, len(controller.diagnostic_names) > 0
    end_code, step, command_code, plant_code = L.end_code, L.step, L.COMMAND, L.PLANT
    pending = interrupts.PENDING
    name = getattr(controller, "name", type(controller).__name__)
    plugin = not type(controller).__module__.startswith("pathfollow.")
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
        except KeyboardInterrupt:
            raise
        except Exception as exc:
            if not plugin:  # ours: a bug, shown with its traceback
                raise
            raise ControllerError.raised(name, exc) from exc  # a plugin's own error: the run's named error, one line
        except BaseException as exc:  # a plugin's SystemExit: the run's named error, never a silent exit 0
            raise ControllerError.raised(name, exc) from exc
        step_us = (perf() - t0) * 1e-3
        if not isinstance(cmd, float):  # (numpy's float64 is a float: the fast path)
            cmd = steer_command(cmd, name)
        if pending:  # SIGINT arrived and a C extension swallowed the KeyboardInterrupt
            interrupts.check()
        if faults:
            for f in faults:
                cmd = f.command(o[i_t], cmd, o[i_steer])
        cmd = float(cmd)
        append_obs(o)
        append_extra((beta_est, cmd, step_us) + diagnostics() if has_diag else (beta_est, cmd, step_us))
        if len(obs_rows) >= chunk:
            flush(obs_rows, extra_rows)
        # the end conditions on the sample just recorded (obs still holds o)
        code = command_code if not isfinite(cmd) else end_code(obs, ends, lane)
        if code:
            break
        if not step(run, cmd):
            code = plant_code
            break
    wall = time.perf_counter() - wall0
    flush(obs_rows, extra_rows)
    return code, (o if code != plant_code else obs.tolist()), wall


def _result(status: str, message: str, columns: dict[str, np.ndarray], wall: float, controller: Controller[Any], faults: Sequence[Fault[Any]]) -> SimResult:
    diag_names = tuple(controller.diagnostic_names)
    sim_time = float(columns["t"][-1]) if "t" in columns and columns["t"].size else 0.0
    fault_log: list[str] = []
    for f in faults:
        fault_log.extend(f.log)
    return SimResult(status, columns, sim_time, wall, controller.name, dict(controller.stats()), diag_names, message, fault_log)
