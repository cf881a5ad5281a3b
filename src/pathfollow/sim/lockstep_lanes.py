"""Cases in lockstep on the vectorised plant (``sim.plant_kernel = "lanes"``, issue 27).

:func:`lanes_runner` is :func:`pathfollow.sim.lockstep._run_lanes` with the plant advanced for every
going lane at once: per sample,

    for every active lane b:  record OBS[b] -> observer update -> law (timed) -> end_code -> speed target
    the going lanes, gathered into blocks (sim/integrators_lanes.advance_lanes): one control period each
    for every going lane b:   its state back, its time and steer, observe (and fail where not finite), with
                              the outputs (ax, ay) from one more vectorised right-hand side

which is the single-case sequence per lane (the one-car lanes step kernel, :mod:`pathfollow.sim.kernel_lanes`,
runs the same three parts), so a run's trace equals that of the same run alone with ``plant_kernel =
"lanes"`` bit for bit, whichever runs share its batch (tests/sim/test_lockstep_lanes.py). A lane's
``wall_time_s`` is its own samples' cycles plus an equal share of each block advance it took part in.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pathfollow.jit import bind, label_of
from pathfollow.sim import kernel as K
from pathfollow.sim.compiled_loop import _cycles, bind_lane_sample
from pathfollow.sim.kernel_lanes import gather_advance, observe_lanes
from pathfollow.sim.loop import GOING, PLANT


def _run_lanes_vector(X: np.ndarray, P: np.ndarray, PATHS: Any, CFG: np.ndarray, OBS: np.ndarray, ENDS: np.ndarray, LANE: np.ndarray, TRUE_BETA: np.ndarray,
                      LAW_STATE: np.ndarray, LAW_PARAMS: np.ndarray, TAB_A: Any, TAB_B: Any, OBS_STATE: np.ndarray, OBS_PARAMS: np.ndarray, DIAG: np.ndarray,
                      ROWS: np.ndarray, EXTRAS: np.ndarray, FILLED: np.ndarray, CODES: np.ndarray, ACTIVE: np.ndarray, CYCLES: np.ndarray, ticks: float,
                      GO: np.ndarray, WX: np.ndarray, WP: np.ndarray, CTRL: np.ndarray, K1: np.ndarray, K2: np.ndarray, K3: np.ndarray, K4: np.ndarray,
                      TMP: np.ndarray, WS: np.ndarray, U0: np.ndarray, U_MID: np.ndarray, U1: np.ndarray, SPEED: np.ndarray, DT: np.ndarray,
                      ACT: np.ndarray, LANES: np.ndarray) -> None:
    """Every active lane a sample at a time until one ends or fills its chunk (module docstring);
    ``lane_sample`` (compiled_loop._lane_sample with the law and the observer) and ``speed_target`` are
    bound; the observation is :func:`~pathfollow.sim.kernel_lanes.observe_lanes`."""
    cap = ROWS.shape[1]
    while True:
        stop = False
        n_go = 0
        for b in range(X.shape[0]):
            if not ACTIVE[b]:
                continue
            c_lane = _cycles()
            code = lane_sample(b, OBS, ROWS, EXTRAS, DIAG, FILLED, OBS_STATE, OBS_PARAMS, TRUE_BETA, LAW_STATE, LAW_PARAMS, TAB_A, TAB_B, ENDS,  # type: ignore[name-defined]  # noqa: F821
                               LANE, CFG, ticks)
            if code == GOING:
                speed_target(PATHS[b], CFG[b], OBS[b])  # type: ignore[name-defined]  # noqa: F821 - bound
                GO[n_go] = b
                n_go += 1
            else:
                CODES[b] = code
                ACTIVE[b] = False
                stop = True
            CYCLES[b] += _cycles() - c_lane
        if n_go > 0:
            c_plant = _cycles()
            gather_advance(n_go, GO, X, P, CFG, OBS, WX, WP, CTRL, K1, K2, K3, K4, TMP, WS, U0, U_MID, U1, SPEED, DT, ACT, LANES)
            for slot in range(n_go):
                b = GO[slot]
                if not observe_lanes(X[b], PATHS[b], CFG[b], OBS[b], CTRL[slot]):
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
        label = f"{step.py_func.__qualname__.split('__')[1]}__{label_of(law)}__{label_of(update)}"
        _RUNNERS[key] = bind(_run_lanes_vector, label, lane_sample=bind_lane_sample(law, update), speed_target=K.speed_target_into)
    return _RUNNERS[key]


def is_lanes_step(step: Any) -> bool:
    """Whether ``step`` is the lanes plant's step kernel (its batch then runs :func:`lanes_runner`)."""
    return getattr(getattr(step, "py_func", None), "__name__", "") == "_step_lanes"
