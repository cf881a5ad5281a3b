"""Cases in lockstep on the vectorised plant (``sim.plant_kernel = "lanes"``, issue 27).

:func:`lanes_runner` is :func:`pathfollow.sim.lockstep._run_lanes` with the plant advanced for every
going lane at once: per sample,

    for every active lane b:  record OBS[b] -> observer update -> law (timed) -> end_code -> speed target
    the going lanes, gathered into blocks (sim/integrators_lanes.advance_lanes): one control period each
    for every going lane b:   its state back, its time and steer, observe (and fail where not finite)

which is the single-case sequence per lane (the one-car lanes step kernel, :mod:`pathfollow.sim.kernel_lanes`,
runs the same three parts), so a run's trace equals that of the same run alone with ``plant_kernel =
"lanes"`` bit for bit, whichever runs share its batch (tests/sim/test_lockstep_lanes.py). A lane's
``wall_time_s`` is its own samples' cycles plus an equal share of each block advance it took part in.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pathfollow.jit import bind, compiled, label_of
from pathfollow.models import dual_track as D
from pathfollow.models.dual_track_lanes import LANE_BLOCK
from pathfollow.sim import integrators_lanes as IL
from pathfollow.sim import kernel as K
from pathfollow.sim.compiled_loop import _cycles
from pathfollow.sim.kernel_lanes import fill_control
from pathfollow.sim.loop import COMMAND, GOING, PLANT, end_code


def _run_lanes_vector(X: np.ndarray, P: np.ndarray, PATHS: Any, CFG: np.ndarray, OBS: np.ndarray, ENDS: np.ndarray, LANE: np.ndarray, TRUE_BETA: np.ndarray,
                      LAW_STATE: np.ndarray, LAW_PARAMS: np.ndarray, TAB_A: Any, TAB_B: Any, OBS_STATE: np.ndarray, OBS_PARAMS: np.ndarray, DIAG: np.ndarray,
                      ROWS: np.ndarray, EXTRAS: np.ndarray, FILLED: np.ndarray, CODES: np.ndarray, ACTIVE: np.ndarray, CYCLES: np.ndarray, ticks: float,
                      GO: np.ndarray, WX: np.ndarray, WP: np.ndarray, CTRL: np.ndarray, K1: np.ndarray, K2: np.ndarray, K3: np.ndarray, K4: np.ndarray,
                      TMP: np.ndarray, WS: np.ndarray, U0: np.ndarray, U_MID: np.ndarray, U1: np.ndarray, SPEED: np.ndarray, DT: np.ndarray,
                      ACT: np.ndarray, LANES: np.ndarray) -> None:
    """Every active lane a sample at a time until one ends or fills its chunk (module docstring); ``law``,
    ``update``, ``speed_target``, ``observe_finite``, ``advance`` and ``fill_row`` are bound."""
    n_lanes = X.shape[0]
    cap = ROWS.shape[1]
    n_obs = ROWS.shape[2]
    n_diag = DIAG.shape[1]
    n_x = D.N_STATES
    n_p = D.N_PARAMS
    while True:
        stop = False
        n_go = 0
        for b in range(n_lanes):
            if not ACTIVE[b]:
                continue
            c_lane = _cycles()
            obs = OBS[b]
            rows = ROWS[b]
            extras = EXTRAS[b]
            diag = DIAG[b]
            n = FILLED[b]
            for j in range(n_obs):
                rows[n, j] = obs[j]
            beta_est = update(obs, OBS_STATE[b], OBS_PARAMS[b])  # type: ignore[name-defined]  # noqa: F821 - bound per observer
            beta = obs[K.O_BETA] if TRUE_BETA[b] else beta_est
            c0 = _cycles()
            cmd = law(obs, beta, LAW_STATE[b], LAW_PARAMS[b], TAB_A[b], TAB_B[b], diag)  # type: ignore[name-defined]  # noqa: F821 - bound per controller
            c1 = _cycles()
            extras[n, 0] = beta_est
            extras[n, 1] = cmd
            extras[n, 2] = (c1 - c0) / ticks
            for j in range(n_diag):
                extras[n, 3 + j] = diag[j]
            n += 1
            FILLED[b] = n
            code = COMMAND if not math.isfinite(cmd) else end_code(obs, ENDS[b], LANE[b])
            if code == GOING:
                cfg = CFG[b]
                cfg[K.C_STEER_CMD] = cmd
                speed_target(PATHS[b], cfg, obs)  # type: ignore[name-defined]  # noqa: F821 - bound
                GO[n_go] = b
                n_go += 1
            else:
                CODES[b] = code
                ACTIVE[b] = False
                stop = True
            CYCLES[b] += _cycles() - c_lane
        if n_go > 0:
            c_plant = _cycles()
            n_blocks = (n_go + LANE_BLOCK - 1) // LANE_BLOCK
            for slot in range(n_blocks * LANE_BLOCK):
                b = GO[slot] if slot < n_go else GO[0]  # a padding lane: a copy of the first, not advanced
                c, j = divmod(slot, LANE_BLOCK)
                xo = c * n_x * LANE_BLOCK + j
                po = c * n_p * LANE_BLOCK + j
                x = X[b]
                p = P[b]
                for k in range(n_x):
                    WX[xo + k * LANE_BLOCK] = x[k]
                for k in range(n_p):
                    WP[po + k * LANE_BLOCK] = p[k]
                fill_row(CTRL[slot], CFG[b], OBS[b])  # type: ignore[name-defined]  # noqa: F821 - bound
                if slot >= n_go:
                    CTRL[slot, IL.A_GO] = 0.0
            advance(n_blocks, LANES, WX, WP, CTRL, K1, K2, K3, K4, TMP, WS, U0, U_MID, U1, SPEED, DT, ACT)  # type: ignore[name-defined]  # noqa: F821
            for slot in range(n_go):
                b = GO[slot]
                c, j = divmod(slot, LANE_BLOCK)
                xo = c * n_x * LANE_BLOCK + j
                x = X[b]
                for k in range(n_x):
                    x[k] = WX[xo + k * LANE_BLOCK]
                obs = OBS[b]
                obs[K.O_T] = CTRL[slot, IL.A_T]
                obs[K.O_STEER] = CTRL[slot, IL.A_STEER]
                ok = CTRL[slot, IL.A_GO] > 0.5
                if ok:
                    ok = observe_finite(x, P[b], PATHS[b], CFG[b], obs)  # type: ignore[name-defined]  # noqa: F821 - bound per model
                if not ok:
                    CODES[b] = PLANT
                    ACTIVE[b] = False
                    stop = True
                elif FILLED[b] == cap:
                    stop = True
            share = (_cycles() - c_plant) // n_go
            for slot in range(n_go):
                CYCLES[GO[slot]] += share
        if stop:
            return


_RUNNERS: dict[Any, Any] = {}


def lanes_runner(step: Any, law: Any, update: Any) -> Any:
    """:func:`_run_lanes_vector` bound to a lanes step kernel's parts, a law and an observer update."""
    key = (step, law, update)
    if key not in _RUNNERS:
        observe_finite, speed_target = K.kernel_parts(step)
        label = f"{step.py_func.__qualname__.split('__')[1]}__{label_of(law)}__{label_of(update)}"
        _RUNNERS[key] = bind(_run_lanes_vector, label, law=compiled(law), update=compiled(update), speed_target=speed_target,
                             observe_finite=observe_finite, advance=IL.advance_lanes, fill_row=fill_control)
    return _RUNNERS[key]


class LanesWork:
    """The buffers a lanes batch of ``width`` lanes hands :func:`_run_lanes_vector` after the lockstep ones."""

    def __init__(self, width: int) -> None:
        work = IL.LaneWork(-(-width // LANE_BLOCK))
        self.arrays = (np.zeros(width, dtype=np.int64), work.X, work.P, work.CTRL, work.K1, work.K2, work.K3, work.K4, work.TMP, work.WS,
                       work.U0, work.U_MID, work.U1, work.SPEED, work.DT, work.ACTIVE, work.LANES)


def is_lanes_step(step: Any) -> bool:
    """Whether ``step`` is the lanes plant's step kernel (its batch then runs :func:`lanes_runner`)."""
    return getattr(getattr(step, "py_func", None), "__name__", "") == "_step_lanes"
