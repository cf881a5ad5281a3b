"""The simulator's compiled loop: observer, controller and plant in one compiled call per chunk.

The Python loop (:func:`pathfollow.sim.simulator.simulate`'s) makes two compiled calls per
sample (the end conditions and the plant) and runs the observer and the controller in Python:
about 7 us of a 24 us sample of the dual-track plant (issue 12). Where the controller offers its
law as plain arithmetic on arrays (:class:`pathfollow.controllers.base.CompiledLaw`,
``Controller.compiled``), the observer likewise (or the run uses the true sideslip), there are
no faults and the plant is a native model, ``sim.loop = "compiled"`` runs the same per-sample
sequence compiled: observe -> observer -> law (timed) -> record -> end conditions -> plant step,
returning to Python only when a trace chunk is full or the run ends. The run is the one
:func:`pathfollow.sim.loop.start` made, and its end conditions are
:func:`pathfollow.sim.loop.end_code` on the run's ``ends`` and ``lane`` vectors: the function
the Python loop and the env call. The law's and the observer's own code is compiled, not a copy
of it, so states, commands and diagnostics are the Python loop's bit for bit (tests); only
``step_time_us`` differs: it is the compiled law's time (the CPU's cycle counter, calibrated
against ``perf_counter_ns`` once per process), not a Python call's.
"""

from __future__ import annotations

import functools
import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np
from llvmlite import ir
from numba.core import cgutils, types as nbtypes
from numba.extending import intrinsic

from pathfollow.errors import ValidationError
from pathfollow.jit import bind, compiled, label_of
from pathfollow.sim import kernel as K
from pathfollow.sim.loop import COMMAND, GOING, PLANT, end_code

# layout of the loop's flags: the cycle counter's ticks per microsecond, whether the law gets the true beta
F_TICKS_PER_US, F_TRUE_BETA = range(2)
N_FLAGS = 2


if TYPE_CHECKING:  # as compiled code calls it (numba passes typingctx; its stub types a Python call as Never)
    def _cycles() -> int: ...
else:
    @intrinsic
    def _cycles(typingctx: Any) -> Any:
        """The CPU's cycle counter (LLVM readcyclecounter: rdtsc on x86-64; 0 where there is none)."""

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), []), "llvm.readcyclecounter")
            return builder.call(fn, [])

        return nbtypes.int64(), codegen


def _cycles_now() -> int:
    return _cycles()


@functools.lru_cache(maxsize=None)
def ticks_per_us() -> float:
    """Cycle-counter ticks per microsecond (NaN where the counter does not advance)."""
    now = bind(_cycles_now, "cycles_now")
    now()
    c0, t0 = now(), time.perf_counter_ns()
    while time.perf_counter_ns() - t0 < 20_000_000:  # 20 ms
        pass
    c1, t1 = now(), time.perf_counter_ns()
    ticks = (c1 - c0) / ((t1 - t0) * 1e-3)
    return ticks if ticks > 0.0 else math.nan


def _true_beta(obs: np.ndarray, state: np.ndarray, params: np.ndarray) -> float:
    return obs[K.O_BETA]  # type: ignore[no-any-return]  # an ndarray element


def _run_chunk(x: np.ndarray, p: np.ndarray, path2d: np.ndarray, cfg: np.ndarray, obs: np.ndarray, ends: np.ndarray, lane: np.ndarray, flags: np.ndarray,
               law_state: np.ndarray, law_params: np.ndarray, tab_a: np.ndarray, tab_b: np.ndarray, obs_state: np.ndarray, obs_params: np.ndarray,
               rows: np.ndarray, extras: np.ndarray, diag: np.ndarray) -> tuple[int, int]:
    """Samples until the chunk (``rows``) is full or the run ends: (rows filled, end code).
    ``step``, ``law`` and ``update`` are bound per plant, controller and observer."""
    n_obs = rows.shape[1]
    n_diag = diag.shape[0]
    cap = rows.shape[0]
    ticks, true_beta = flags[F_TICKS_PER_US], flags[F_TRUE_BETA] > 0.5
    n = 0
    code = GOING
    while True:
        for j in range(n_obs):
            rows[n, j] = obs[j]
        beta_est = update(obs, obs_state, obs_params)  # type: ignore[name-defined]  # noqa: F821 - bound per observer
        beta = obs[K.O_BETA] if true_beta else beta_est
        c0 = _cycles()
        cmd = law(obs, beta, law_state, law_params, tab_a, tab_b, diag)  # type: ignore[name-defined]  # noqa: F821 - bound per controller
        c1 = _cycles()
        extras[n, 0] = beta_est
        extras[n, 1] = cmd
        extras[n, 2] = (c1 - c0) / ticks
        for j in range(n_diag):
            extras[n, 3 + j] = diag[j]
        n += 1
        # the end conditions on the sample just recorded (obs still holds it)
        code = COMMAND if not math.isfinite(cmd) else end_code(obs, ends, lane)
        if code == GOING:
            cfg[K.C_STEER_CMD] = cmd
            if not step(x, p, path2d, cfg, obs):  # type: ignore[name-defined]  # noqa: F821 - bound per plant
                code = PLANT
        if code != GOING or n == cap:
            break
    return n, code


_CHUNKS: dict[Any, Any] = {}


def _lane_sample(b: int, OBS: np.ndarray, ROWS: np.ndarray, EXTRAS: np.ndarray, DIAG: np.ndarray, FILLED: np.ndarray, OBS_STATE: np.ndarray,
                 OBS_PARAMS: np.ndarray, TRUE_BETA: np.ndarray, LAW_STATE: np.ndarray, LAW_PARAMS: np.ndarray, TAB_A: Any, TAB_B: Any, ENDS: np.ndarray,
                 LANE: np.ndarray, CFG: np.ndarray, ticks: float) -> int:
    """Lane ``b``'s sample up to its plant step, :func:`_run_chunk`'s sequence on the lane's rows (the lockstep
    runners share it): record OBS[b], the observer's update, the law (timed) and its row of extras, then the
    end code on the sample just recorded; while GOING, the command goes into CFG[b]. ``law`` and ``update`` bound."""
    obs = OBS[b]
    rows = ROWS[b]
    extras = EXTRAS[b]
    diag = DIAG[b]
    n = FILLED[b]
    for j in range(ROWS.shape[2]):
        rows[n, j] = obs[j]
    beta_est = update(obs, OBS_STATE[b], OBS_PARAMS[b])  # type: ignore[name-defined]  # noqa: F821 - bound per observer
    beta = obs[K.O_BETA] if TRUE_BETA[b] else beta_est
    c0 = _cycles()
    cmd = law(obs, beta, LAW_STATE[b], LAW_PARAMS[b], TAB_A[b], TAB_B[b], diag)  # type: ignore[name-defined]  # noqa: F821 - bound per controller
    c1 = _cycles()
    extras[n, 0] = beta_est
    extras[n, 1] = cmd
    extras[n, 2] = (c1 - c0) / ticks
    for j in range(DIAG.shape[1]):
        extras[n, 3 + j] = diag[j]
    FILLED[b] = n + 1
    code = COMMAND if not math.isfinite(cmd) else end_code(obs, ENDS[b], LANE[b])
    if code == GOING:
        CFG[b][K.C_STEER_CMD] = cmd
    return code


_SAMPLES: dict[Any, Any] = {}


def bind_lane_sample(law: Any, update: Any) -> Any:
    """:func:`_lane_sample` bound to a law and an observer update (plain functions), once per process and pair."""
    key = (law, update)
    if key not in _SAMPLES:
        _SAMPLES[key] = bind(_lane_sample, f"{label_of(law)}__{label_of(update)}", law=compiled(law), update=compiled(update))
    return _SAMPLES[key]


def bind_loop(template: Any, cache: dict[Any, Any], step: Any, law: Any, update: Any) -> Any:
    """``template`` (a loop over samples) bound to a plant's step kernel, a law and an observer update (plain
    functions), once per process and combination (``cache``): the single-case chunk."""
    key = (step, law, update)
    if key not in cache:
        # the step kernel's own name carries its model (every model's template is ``_step``)
        label = f"{step.py_func.__qualname__.split('__')[1]}__{label_of(law)}__{label_of(update)}"
        cache[key] = bind(template, label, step=step, law=compiled(law), update=compiled(update))
    return cache[key]


def chunk_runner(step: Any, law: Any, update: Any) -> Any:
    """:func:`_run_chunk` bound to a plant's step kernel, a law and an observer update (plain functions)."""
    return bind_loop(_run_chunk, _CHUNKS, step, law, update)


def why_not(controller: Any, observer: Any, faults: Any, external: bool) -> str | None:
    """Why a run cannot take the compiled loop (None: it can); needs no ``reset``."""
    if external:
        return "the plant is external (a Python kernel)"
    if faults:
        return "faults run in Python"
    if observer is not None and not hasattr(observer, "compiled"):
        return f"observer {observer.name!r} has no compiled form"
    reason = controller.compiled_unavailable()
    if reason is not None:
        return f"controller {controller.name!r}: {reason}"
    return None


def takes_compiled(loop: str, controller: Any, observer: Any, faults: Any, external: bool) -> bool:
    """Whether a run with ``sim.loop = loop`` takes the compiled loop; 'compiled' where it cannot is a
    ValidationError naming the reason (the one check ``resolve``, the simulator and the warm-up share)."""
    if loop == "python":
        return False
    reason = why_not(controller, observer, faults, external)
    if reason is not None and loop == "compiled":
        raise ValidationError("sim.loop", loop, f"cannot run compiled: {reason}; use 'auto' or 'python'")
    return reason is None


def run_compiled(run: Any, controller: Any, observer: Any, use_true_beta: bool, buffer: Any) -> tuple[int, list[float], float]:
    """The compiled counterpart of the simulator's Python loop on a started run
    (:func:`pathfollow.sim.loop.start`): (end code, last sample, loop wall time s)."""
    law = controller.compiled()
    if observer is not None:
        update, obs_params, obs_state, obs_sync = observer.compiled()
    else:
        update, obs_params, obs_state, obs_sync = _true_beta, np.zeros(1), np.zeros(1), None
    flags = np.zeros(N_FLAGS)
    flags[F_TICKS_PER_US] = ticks_per_us()
    flags[F_TRUE_BETA] = float(use_true_beta)
    n_diag = len(controller.diagnostic_names)
    rows, extras, diag = np.empty((buffer.chunk, K.N_OBS)), np.empty((buffer.chunk, 3 + n_diag)), np.zeros(n_diag)
    runner = chunk_runner(run.kernel_step, law.compute, update)
    tab_a, tab_b = law.tables
    wall0 = time.perf_counter()
    while True:
        n, code = runner(run.x, run.p, run.path2d, run.cfg, run.obs, run.ends, run.lane, flags, law.state, law.params, tab_a, tab_b,
                         obs_state, obs_params, rows, extras, diag)
        buffer.flush_arrays(rows[:n], extras[:n])
        if code != GOING:
            break
    wall = time.perf_counter() - wall0
    law.sync(law.state, diag)
    if obs_sync is not None:
        obs_sync(obs_state)
    last = run.obs.tolist() if code == PLANT else rows[n - 1].tolist()
    return code, last, wall
