"""The simulator's compiled loop: observer, controller and plant in one compiled call per chunk.

The Python loop (:func:`pathfollow.sim.simulator._loop`) makes one compiled call per sample
(the plant) and runs the observer and the controller in Python: about 7 us of a 24 us sample
of the dual-track plant (issue 12). Where the controller offers its law as plain arithmetic on
arrays (:class:`pathfollow.controllers.base.CompiledLaw`, ``Controller.compiled``), the
observer likewise (or the run uses the true sideslip), there are no faults and the plant is a
native model, ``sim.loop = "compiled"`` runs the same per-sample sequence compiled:
observe -> observer -> law (timed) -> record -> end conditions -> plant step, returning to
Python only when a trace chunk is full or the run ends. The law's and the observer's own code is
compiled, not a copy of it, so states, commands and diagnostics are the Python loop's bit for
bit (tests); only ``step_time_us`` differs: it is the compiled law's time (the CPU's cycle
counter, calibrated against ``perf_counter_ns`` once per process), not a Python call's.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np
from llvmlite import ir
from numba.core import cgutils, types as nbtypes
from numba.extending import intrinsic

from pathfollow.errors import ValidationError
from pathfollow.jit import bind, compiled, label_of
from pathfollow.sim import kernel as K

# end codes of the compiled loop (0: the chunk is full, call again)
END_NAMES = ("", "command", "off-path", "spun", "duration", "end", "stopped", "stalled", "timeout", "plant")
_COMMAND, _OFF_PATH, _SPUN, _DURATION, _END, _STOPPED, _STALLED, _TIMEOUT, _PLANT = range(1, 10)
# layout of the run-constant vector of end conditions and flags
E_MAX_E, E_MAX_BETA, E_DURATION, E_END_S, E_LENGTH, E_CLOSED, E_STOPS, E_MAX_TIME, E_N_MAX, E_STALL_TIME = range(10)
E_STOP_ZONE, E_STOP_SPEED, E_STALL_DISTANCE, E_TICKS_PER_US, E_TRUE_BETA = range(10, 15)
N_ENDS = 15
# layout of the loop's running state (kept between chunks)
L_PROGRESS, L_S_PREV, L_STALL_MARK, L_STALL_DEADLINE, L_K = range(5)


@intrinsic
def _cycles(typingctx):
    """The CPU's cycle counter (LLVM readcyclecounter: rdtsc on x86-64; 0 where there is none)."""

    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), []), "llvm.readcyclecounter")
        return builder.call(fn, [])

    return nbtypes.int64(), codegen


def _cycles_now():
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


def _true_beta(obs, state, params):
    return obs[K.O_BETA]


def _run_chunk(x, p, path2d, cfg, obs, ends, loop, law_state, law_params, tab_a, tab_b, obs_state, obs_params, rows, extras, diag):
    """Samples until the chunk (``rows``) is full or the run ends: (rows filled, end code).
    ``step``, ``law`` and ``update`` are bound per plant, controller and observer."""
    n_obs = rows.shape[1]
    n_diag = diag.shape[0]
    cap = rows.shape[0]
    max_e, max_beta, duration, end_s, length = ends[E_MAX_E], ends[E_MAX_BETA], ends[E_DURATION], ends[E_END_S], ends[E_LENGTH]
    closed, stops_at_end, max_time, n_max = ends[E_CLOSED] > 0.5, ends[E_STOPS] > 0.5, ends[E_MAX_TIME], ends[E_N_MAX]
    stall_time, stop_zone, stop_speed, stall_distance = ends[E_STALL_TIME], ends[E_STOP_ZONE], ends[E_STOP_SPEED], ends[E_STALL_DISTANCE]
    ticks, true_beta = ends[E_TICKS_PER_US], ends[E_TRUE_BETA] > 0.5
    progress, s_prev, stall_mark, stall_deadline, k = loop[L_PROGRESS], loop[L_S_PREV], loop[L_STALL_MARK], loop[L_STALL_DEADLINE], loop[L_K]
    n = 0
    code = 0
    while True:
        for j in range(n_obs):
            rows[n, j] = obs[j]
        beta_est = update(obs, obs_state, obs_params)  # noqa: F821 - bound per observer
        beta = obs[K.O_BETA] if true_beta else beta_est
        c0 = _cycles()
        cmd = law(obs, beta, law_state, law_params, tab_a, tab_b, diag)  # noqa: F821 - bound per controller
        c1 = _cycles()
        extras[n, 0] = beta_est
        extras[n, 1] = cmd
        extras[n, 2] = (c1 - c0) / ticks
        for j in range(n_diag):
            extras[n, 3 + j] = diag[j]
        n += 1
        k += 1.0
        t, s, e = rows[n - 1, K.O_T], rows[n - 1, K.O_S], rows[n - 1, K.O_E]
        ds_step = s - s_prev
        if closed:
            ds_step = (ds_step + 0.5 * length) % length - 0.5 * length
        progress += ds_step
        s_prev = s
        if not math.isfinite(cmd):
            code = _COMMAND
        elif abs(e) > max_e:
            code = _OFF_PATH
        elif abs(rows[n - 1, K.O_BETA]) > max_beta:
            code = _SPUN
        elif duration > 0:
            if t >= duration - 1e-9:
                code = _DURATION
        elif progress >= end_s or (not closed and s >= end_s):
            code = _END
        elif stops_at_end and s >= length - stop_zone and abs(rows[n - 1, K.O_VX]) < stop_speed:
            code = _STOPPED
        if code == 0:
            if progress >= stall_mark:
                stall_mark, stall_deadline = progress + stall_distance, t + stall_time
            elif t >= stall_deadline and duration <= 0:
                code = _STALLED
        if code == 0 and (t >= max_time - 1e-9 or k >= n_max):
            code = _TIMEOUT
        if code == 0:
            cfg[K.C_STEER_CMD] = cmd
            if not step(x, p, path2d, cfg, obs):  # noqa: F821 - bound per plant
                code = _PLANT
        if code != 0 or n == cap:
            break
    loop[L_PROGRESS], loop[L_S_PREV], loop[L_STALL_MARK], loop[L_STALL_DEADLINE], loop[L_K] = progress, s_prev, stall_mark, stall_deadline, k
    return n, code


_CHUNKS: dict = {}


def chunk_runner(step, law, update):
    """:func:`_run_chunk` bound to a plant's step kernel, a law and an observer update (plain functions)."""
    key = (step, law, update)
    if key not in _CHUNKS:
        # the step kernel's own name carries its model (every model's template is ``_step``)
        label = f"{step.py_func.__qualname__.split('__')[1]}__{label_of(law)}__{label_of(update)}"
        _CHUNKS[key] = bind(_run_chunk, label, step=step, law=compiled(law), update=compiled(update))
    return _CHUNKS[key]


def why_not(controller, observer, faults, external: bool) -> str | None:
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


def takes_compiled(loop: str, controller, observer, faults, external: bool) -> bool:
    """Whether a run with ``sim.loop = loop`` takes the compiled loop; 'compiled' where it cannot is a
    ValidationError naming the reason (the one check ``resolve``, the simulator and the warm-up share)."""
    if loop == "python":
        return False
    reason = why_not(controller, observer, faults, external)
    if reason is not None and loop == "compiled":
        raise ValidationError("sim.loop", loop, f"cannot run compiled: {reason}; use 'auto' or 'python'")
    return reason is None


def run_compiled(run, ends_tuple, stop, controller, observer, use_true_beta: bool, buffer):
    """The compiled counterpart of the simulator's Python loop: (end name, last row, progress, wall s).
    ``stop`` holds the module constants (STOP_ZONE, STOP_SPEED, STALL_DISTANCE)."""
    law = controller.compiled()
    if observer is not None:
        update, obs_params, obs_state, obs_sync = observer.compiled()
    else:
        update, obs_params, obs_state, obs_sync = _true_beta, np.zeros(1), np.zeros(1), None
    ends = np.zeros(N_ENDS)
    (ends[E_MAX_E], ends[E_MAX_BETA], ends[E_DURATION], ends[E_END_S], ends[E_LENGTH], closed, stops, ends[E_MAX_TIME], n_max,
     ends[E_STALL_TIME]) = ends_tuple
    ends[E_CLOSED], ends[E_STOPS], ends[E_N_MAX] = float(closed), float(stops), float(n_max)
    ends[E_STOP_ZONE], ends[E_STOP_SPEED], ends[E_STALL_DISTANCE] = stop
    ends[E_TICKS_PER_US] = ticks_per_us()
    ends[E_TRUE_BETA] = float(use_true_beta)
    loop = np.array([0.0, run.obs[K.O_S], stop[2], float(run.obs[K.O_T]) + ends_tuple.stall_time, 0.0])
    n_diag = len(controller.diagnostic_names)
    rows, extras, diag = np.empty((buffer.chunk, K.N_OBS)), np.empty((buffer.chunk, 3 + n_diag)), np.zeros(n_diag)
    runner = chunk_runner(run.step, law.compute, update)
    tab_a, tab_b = law.tables
    wall0 = time.perf_counter()
    while True:
        n, code = runner(run.x, run.p, run.path2d, run.cfg, run.obs, ends, loop, law.state, law.params, tab_a, tab_b, obs_state, obs_params,
                         rows, extras, diag)
        buffer.flush_arrays(rows[:n], extras[:n])
        if code != 0:
            break
    wall = time.perf_counter() - wall0
    law.sync(law.state, diag)
    if obs_sync is not None:
        obs_sync(obs_state)
    last = run.obs.tolist() if code == _PLANT else rows[n - 1].tolist()
    return END_NAMES[code], last, float(loop[L_PROGRESS]), wall
