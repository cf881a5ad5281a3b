"""Cases in lockstep: one compiled loop advancing a batch of runs together (issue 27, item 2).

Many short runs (a sweep, a stability map, a certify battery, a tuner's trials) spend their
time in the compiled chunk runner (:mod:`pathfollow.sim.compiled_loop`), one run per call.
:func:`simulate_batch` keeps up to ``lanes`` runs in flight in one process, their state in
structure-of-arrays storage (one row per lane: plant state ``X``, plant parameters ``P``, the
kernel's configuration ``CFG`` and observation ``OBS``, the end conditions ``ENDS`` and their
running state ``LANE``, the law's and the observer's state and parameters, the diagnostics,
the trace rows), and one compiled call advances every lane a sample at a time:

    for every active lane b:  record OBS[b] -> observer update -> law (timed) ->
                              end_code(OBS[b], ENDS[b], LANE[b]) -> plant step on X[b]

which is :func:`pathfollow.sim.compiled_loop._run_chunk`'s per-sample sequence, statement for
statement, on the lane's rows. The call returns to Python when a lane ends or fills its trace
chunk (``TRACE_CHUNK`` samples, the single-case loop's chunk, so a sink sees the same chunks);
an ended lane is scored out (its trace assembled, its controller and observer handed their
final state, its :class:`~pathfollow.sim.simulator.SimResult` yielded) and refilled with the
next run, started by :func:`pathfollow.sim.loop.start` as every run is.

Same results: each lane runs the same compiled functions (the plant's step kernel, the law's and
the observer's compiled code, :func:`~pathfollow.sim.loop.end_code`) on its own rows, with no
arithmetic shared between lanes and no fast-math, so a run's trace (every column but
``step_time_us``, which is timed), status and message are the single-case loop's bit for bit
whatever the batch, its order or its width (tests/sim/test_lockstep.py). Timings per run:
``wall_time_s`` is the cycle-counter time spent on that lane's samples, ``step_time_us`` the law's.

Runs grouped by what compiles together (plant kernel, law, observer update and the shapes of
their arrays) share a batch; a run the compiled loop cannot take (faults, an external plant, a
law without a compiled form such as the MPC's, ``sim.loop = "python"``) runs alone through
:func:`pathfollow.sim.simulator.simulate` in between, so every run given comes back.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import TYPE_CHECKING, Any, Iterable, Iterator, Sequence

import numpy as np
from numba.typed import List as TypedList

from pathfollow.params.vehicle import C_CLASS, VehicleParams
from pathfollow.sim import kernel as K
from pathfollow.sim import loop as L
from pathfollow.jit import bind, label_of
from pathfollow.sim.compiled_loop import _cycles, _true_beta, bind_lane_sample, takes_compiled, ticks_per_us
from pathfollow.sim.config import SimConfig
from pathfollow.sim.kernel_lanes import LanesWork
from pathfollow.sim.lockstep_lanes import is_lanes_step, lanes_runner
from pathfollow.sim.loop import GOING, PLANT
from pathfollow.sim.plant import PlantSetup
from pathfollow.sim.trace_buffer import TraceBuffer

if TYPE_CHECKING:
    from pathfollow.sim.simulator import SimResult

LANES = 8  # runs in flight per process: enough to amortise the returns to Python, few enough to stay in cache


@dataclasses.dataclass
class BatchRun:
    """One run for :func:`simulate_batch`: :func:`~pathfollow.sim.simulator.simulate`'s arguments (no
    faults here: a run with faults is given them and runs alone) and a ``tag`` handed back with its result."""

    path: Any
    controller: Any
    plant: PlantSetup = PlantSetup()
    config: SimConfig = SimConfig()
    observer: Any = None
    nominal_vehicle: VehicleParams = C_CLASS
    faults: Sequence[Any] = ()
    trace_sink: Any = None
    keep_columns: Sequence[str] | None = None
    tag: Any = None


def _run_lanes(X: np.ndarray, P: np.ndarray, PATHS: Any, CFG: np.ndarray, OBS: np.ndarray, ENDS: np.ndarray, LANE: np.ndarray, TRUE_BETA: np.ndarray, LAW_STATE: np.ndarray, LAW_PARAMS: np.ndarray,
               TAB_A: Any, TAB_B: Any, OBS_STATE: np.ndarray, OBS_PARAMS: np.ndarray, DIAG: np.ndarray, ROWS: np.ndarray, EXTRAS: np.ndarray, FILLED: np.ndarray, CODES: np.ndarray,
               ACTIVE: np.ndarray, CYCLES: np.ndarray, ticks: float) -> None:
    """Every active lane a sample at a time until one ends or fills its chunk (``_run_chunk`` per lane).
    ``step`` and ``lane_sample`` (compiled_loop._lane_sample with the law and the observer) are bound."""
    cap = ROWS.shape[1]
    while True:
        stop = False
        for b in range(X.shape[0]):
            if not ACTIVE[b]:
                continue
            c_lane = _cycles()
            code = lane_sample(b, OBS, ROWS, EXTRAS, DIAG, FILLED, OBS_STATE, OBS_PARAMS, TRUE_BETA, LAW_STATE, LAW_PARAMS, TAB_A, TAB_B, ENDS,  # type: ignore[name-defined]  # noqa: F821
                               LANE, CFG, ticks)
            if code == GOING and not step(X[b], P[b], PATHS[b], CFG[b], OBS[b]):  # type: ignore[name-defined]  # noqa: F821 - bound per plant
                code = PLANT
            CYCLES[b] += _cycles() - c_lane
            if code != GOING:
                CODES[b] = code
                ACTIVE[b] = False
                stop = True
            elif FILLED[b] == cap:
                stop = True
        if stop:
            return


_RUNNERS: dict[Any, Any] = {}


def lane_runner(step: Any, law: Any, update: Any) -> Any:
    """:func:`_run_lanes` bound to a plant's step kernel, a law and an observer update (plain functions)."""
    key = (step, law, update)
    if key not in _RUNNERS:
        # the step kernel's own name carries its model (every model's template is ``_step``)
        label = f"{step.py_func.__qualname__.split('__')[1]}__{label_of(law)}__{label_of(update)}"
        _RUNNERS[key] = bind(_run_lanes, label, step=step, lane_sample=bind_lane_sample(law, update))
    return _RUNNERS[key]


class _Lane:
    """The Python side of a lane's run: what :func:`simulate` holds between start and result."""

    __slots__ = ("item", "run", "law", "obs_sync", "buffer", "t0", "setup_s")
    item: Any  # the caller's item (index, resolved case)
    run: L.Run
    law: Any  # the controller's CompiledLaw
    obs_sync: Any  # the observer's state sync, or None
    buffer: Any  # the run's TraceBuffer
    t0: float
    setup_s: float


def _array_kind(a: np.ndarray) -> tuple[str, int, bool]:
    return (a.dtype.str, a.ndim, a.flags.c_contiguous)


class _Batch:
    """Structure-of-arrays storage for the lanes that compile together (one key)."""

    def __init__(self, width: int, run: L.Run, law: Any, obs_arrays: Any, n_diag: int, chunk: int) -> None:
        update, obs_params, obs_state = obs_arrays
        self.width, self.chunk = width, chunk
        self.extra: tuple[np.ndarray, ...]
        if is_lanes_step(run.kernel_step):  # sim.plant_kernel = "lanes": the going lanes' plant in vectorised blocks
            self.runner, self.extra = lanes_runner(run.kernel_step, law.compute, update), LanesWork(width).arrays
        else:
            self.runner, self.extra = lane_runner(run.kernel_step, law.compute, update), ()
        rows = lambda a: np.zeros((width, len(a)))  # noqa: E731 - one row per lane
        self.X, self.P, self.CFG, self.OBS, self.ENDS, self.LANE = (rows(a) for a in (run.x, run.p, run.cfg, run.obs, run.ends, run.lane))
        self.LAW_STATE, self.LAW_PARAMS = rows(law.state), rows(law.params)
        self.OBS_STATE, self.OBS_PARAMS = rows(obs_state), rows(obs_params)
        self.DIAG = np.zeros((width, n_diag))
        self.TRUE_BETA = np.zeros(width, dtype=np.bool_)
        self.ROWS, self.EXTRAS = np.zeros((width, chunk, K.N_OBS)), np.zeros((width, chunk, 3 + n_diag))
        self.FILLED, self.CODES, self.CYCLES = np.zeros(width, np.int64), np.zeros(width, np.int64), np.zeros(width, np.int64)
        self.ACTIVE = np.zeros(width, dtype=np.bool_)
        # per-lane arrays whose sizes differ between runs (the path, the law's tables): typed lists of arrays
        self.PATHS, self.TAB_A, self.TAB_B = TypedList(), TypedList(), TypedList()
        for _ in range(width):
            self.PATHS.append(run.path2d)
            self.TAB_A.append(law.tables[0])
            self.TAB_B.append(law.tables[1])
        self.lanes: list[_Lane | None] = [None] * width

    def free(self) -> int | None:
        return next((b for b, lane in enumerate(self.lanes) if lane is None), None)

    def fill(self, b: int, lane: _Lane, law: Any, obs_state: np.ndarray, obs_params: np.ndarray, true_beta: bool) -> None:
        run = lane.run
        self.X[b], self.P[b], self.CFG[b], self.OBS[b], self.ENDS[b], self.LANE[b] = run.x, run.p, run.cfg, run.obs, run.ends, run.lane
        self.PATHS[b], self.TAB_A[b], self.TAB_B[b] = run.path2d, law.tables[0], law.tables[1]
        self.LAW_STATE[b], self.LAW_PARAMS[b] = law.state, law.params
        self.OBS_STATE[b], self.OBS_PARAMS[b] = obs_state, obs_params
        self.DIAG[b] = 0.0  # as a fresh run's diagnostics array
        self.TRUE_BETA[b] = true_beta
        self.FILLED[b], self.CODES[b], self.CYCLES[b], self.ACTIVE[b] = 0, GOING, 0, True
        self.lanes[b] = lane

    def advance(self, ticks: float) -> None:
        self.runner(self.X, self.P, self.PATHS, self.CFG, self.OBS, self.ENDS, self.LANE, self.TRUE_BETA, self.LAW_STATE, self.LAW_PARAMS,
                    self.TAB_A, self.TAB_B, self.OBS_STATE, self.OBS_PARAMS, self.DIAG, self.ROWS, self.EXTRAS, self.FILLED, self.CODES,
                    self.ACTIVE, self.CYCLES, ticks, *self.extra)

    @property
    def busy(self) -> bool:
        return bool(self.ACTIVE.any())


def _key(run: L.Run, law: Any, obs_arrays: Any, n_diag: int) -> tuple[Any, ...]:
    """What must match for two runs to share a batch: the compiled code and the shapes of its arrays."""
    update, obs_params, obs_state = obs_arrays
    shapes = tuple(a.shape for a in (run.x, run.p, run.cfg, run.obs, law.state, law.params, obs_state, obs_params))
    kinds = tuple(_array_kind(a) for a in (run.path2d, law.tables[0], law.tables[1], law.state, law.params))
    return (run.kernel_step, law.compute, update, shapes, kinds, n_diag)


def simulate_batch(runs: Iterable[BatchRun], *, lanes: int = LANES) -> Iterator[tuple[BatchRun, Any]]:
    """Every run of ``runs`` (taken lazily, as lanes free up) in lockstep: yields ``(run, result)`` as each
    ends, ``result`` its :class:`~pathfollow.sim.simulator.SimResult` (the one ``simulate`` gives, bit for
    bit but the timings) or the exception the run raised (the batch goes on)."""
    if not isinstance(lanes, int) or isinstance(lanes, bool) or lanes < 1:
        from pathfollow.errors import ValidationError

        raise ValidationError("lanes", lanes, "must be an integer >= 1")
    ticks = ticks_per_us()
    batches: dict[tuple[Any, ...], _Batch] = {}
    pending = iter(runs)
    in_flight = 0
    exhausted = False
    while True:
        while not exhausted and in_flight < lanes:  # refill: start runs until every lane is taken
            item = next(pending, None)
            if item is None:
                exhausted = True
                break
            try:
                lane: _Lane | tuple[BatchRun, Any] | None = _start(item, batches, lanes, ticks)
            except Exception as exc:  # noqa: BLE001 - the run's own error is its result
                yield item, exc
                continue
            if isinstance(lane, tuple):  # ran alone (not compiled)
                yield lane
                continue
            in_flight += 1
        if in_flight == 0:
            return
        for batch in batches.values():
            if not batch.busy:
                continue
            batch.advance(ticks)
            for b, lane in enumerate(batch.lanes):
                if lane is None:
                    continue
                n = int(batch.FILLED[b])
                if batch.ACTIVE[b] and n < batch.chunk:
                    continue
                lane.buffer.flush_arrays(batch.ROWS[b, :n], batch.EXTRAS[b, :n])
                if batch.ACTIVE[b]:  # a full chunk: on it goes
                    batch.FILLED[b] = 0
                    continue
                batch.lanes[b] = None
                in_flight -= 1
                try:
                    result: SimResult | Exception = _finish(batch, b, lane, n, ticks)
                except Exception as exc:  # noqa: BLE001 - the run's own error is its result
                    result = exc
                yield lane.item, result


def _start(item: BatchRun, batches: dict[tuple[Any, ...], _Batch], width: int, ticks: float) -> _Lane | tuple[BatchRun, Any]:
    """Start ``item`` in a free lane of its batch (made on first use); where the compiled loop cannot take
    it, run it alone now and return ``(item, result)``."""
    from pathfollow.sim.simulator import _check_arguments, simulate

    t0 = time.perf_counter()
    faults = _check_arguments(item.path, item.controller, item.plant, item.config, item.observer, item.nominal_vehicle, item.faults,
                              item.trace_sink, item.keep_columns)
    external = bool(getattr(_model(item.plant), "external", False))
    if item.config.loop == "python" or not takes_compiled(item.config.loop, item.controller, item.observer, faults, external):
        return item, simulate(item.path, item.controller, item.plant, item.config, observer=item.observer, nominal_vehicle=item.nominal_vehicle,
                              faults=list(faults), trace_sink=item.trace_sink, keep_columns=item.keep_columns)
    run = L.start(item.path, item.plant, item.config, controller=item.controller, observer=item.observer, nominal_vehicle=item.nominal_vehicle)
    law = item.controller.compiled()
    if item.observer is not None:
        update, obs_params, obs_state, obs_sync = item.observer.compiled()
    else:
        update, obs_params, obs_state, obs_sync = _true_beta, np.zeros(1), np.zeros(1), None
    n_diag = len(item.controller.diagnostic_names)
    key = _key(run, law, (update, obs_params, obs_state), n_diag)
    lane = _Lane()
    lane.item, lane.run, lane.law, lane.obs_sync = item, run, law, obs_sync
    keep = item.keep_columns if item.trace_sink is not None else None
    lane.buffer = TraceBuffer(tuple(item.controller.diagnostic_names), item.trace_sink, keep)
    batch = batches.get(key)
    if batch is None:
        batch = batches[key] = _Batch(width, run, law, (update, obs_params, obs_state), n_diag, lane.buffer.chunk)
    b = batch.free()
    if b is None:  # every lane of this key taken (the caller counts lanes over all keys, so only a wider batch)
        raise RuntimeError("lockstep: no free lane")  # pragma: no cover - in_flight < width guarantees one
    batch.fill(b, lane, law, obs_state, obs_params, item.config.use_true_beta or item.observer is None)
    lane.t0, lane.setup_s = t0, time.perf_counter() - t0
    return lane


def _model(plant: PlantSetup) -> Any:
    from pathfollow.models.registry import get_model

    return get_model(plant.model)


def _finish(batch: _Batch, b: int, lane: _Lane, n: int, ticks: float) -> SimResult:
    """The ended lane ``b``'s result, as :func:`simulate` words it; its objects get their final state."""
    from pathfollow.sim.simulator import _result

    run, code = lane.run, int(batch.CODES[b])
    run.lane[:] = batch.LANE[b]  # the progress the status message quotes
    lane.law.sync(batch.LAW_STATE[b].copy(), batch.DIAG[b].copy())
    if lane.obs_sync is not None:
        lane.obs_sync(batch.OBS_STATE[b].copy())
    last = batch.OBS[b].tolist() if code == PLANT else batch.ROWS[b, n - 1].tolist()
    try:
        status, message = L.finish(run, code, last)
    finally:
        L.close(run)
    wall = float(batch.CYCLES[b]) / ticks * 1e-6 if math.isfinite(ticks) else math.nan
    item = lane.item
    result = _result(status, message, lane.buffer.columns(), wall, item.controller, ())
    result.sim_time_s, result.recorded_samples = lane.buffer.last_t, lane.buffer.samples
    result.trace_file = str(getattr(item.trace_sink, "path", "")) or None if item.trace_sink is not None else None
    result.call_wall_time_s = lane.setup_s + wall
    return result
