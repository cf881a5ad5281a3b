"""The step kernel of ``sim.plant_kernel = "lanes"`` for one car, and the parts a lockstep batch shares.

:func:`make_step_lanes` gives :func:`pathfollow.sim.kernel.make_kernel`'s ``step(x, p, path2d, cfg, obs)``
with the plant advanced by :func:`pathfollow.sim.integrators_lanes.advance_lanes`: the car in lane 0 of
one block, the other lanes padding (copies of it, not advanced). So a single run (the Python loop, the
compiled chunk runner) computes its car exactly as a lockstep batch computes it in any lane
(:mod:`pathfollow.sim.lockstep_lanes`), at the price of a whole block's arithmetic.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from pathfollow.jit import bind
from pathfollow.models import dual_track as D
from pathfollow.models.dual_track_lanes import LANE_BLOCK, N_SCRATCH, lanes_apply
from pathfollow.sim import integrators_lanes as IL
from pathfollow.sim import kernel as K
from pathfollow.sim.integrators import EXACT_ACTUATOR


@njit(cache=True)
def fill_control(row: np.ndarray, cfg: np.ndarray, obs: np.ndarray) -> None:
    """A car's row of the lanes control table from its kernel configuration and observation."""
    row[IL.A_STEER] = obs[K.O_STEER]
    row[IL.A_CMD] = cfg[K.C_STEER_CMD]
    row[IL.A_SPEED] = cfg[K.C_SPEED_TARGET]
    row[IL.A_N_STEPS] = cfg[K.C_N_SUB]
    row[IL.A_DT] = cfg[K.C_DT]
    row[IL.A_MAX_ANGLE] = cfg[K.C_MAX_ANGLE]
    row[IL.A_MAX_RATE] = cfg[K.C_MAX_RATE]
    row[IL.A_TAU] = cfg[K.C_TAU]
    row[IL.A_T] = obs[K.O_T]
    row[IL.A_GO] = 1.0


def resolve(model: Any, integrator: str, p: np.ndarray, requested: str) -> str:
    """``sim.plant_kernel`` for this run: 'scalar' or 'lanes' ('auto': 'lanes' where it applies); a clear
    error where 'lanes' is asked for and does not apply."""
    if requested == "scalar":
        return "scalar"
    reason = None
    if model is not D.MODEL:
        reason = f"applies to the dual-track plant with the default tyre model only, not {model.name!r}"
    elif integrator != EXACT_ACTUATOR:
        reason = f"needs sim.integrator = {EXACT_ACTUATOR!r}, not {integrator!r}"
    elif not lanes_apply(p):
        reason = "needs Magic-Formula shape factors in (0, 3] on both axles"
    if reason is None:
        return "lanes"
    if requested == "auto":
        return "scalar"
    from pathfollow.errors import ValidationError

    raise ValidationError("sim.plant_kernel", requested, reason)


def _step_lanes(x: np.ndarray, p: np.ndarray, path2d: np.ndarray, cfg: np.ndarray, obs: np.ndarray) -> bool:
    speed_target(path2d, cfg, obs)  # type: ignore[name-defined]  # noqa: F821 - bound
    n_x = D.N_STATES * LANE_BLOCK
    X = np.empty(n_x)
    P = np.empty(D.N_PARAMS * LANE_BLOCK)
    for j in range(LANE_BLOCK):
        for k in range(D.N_STATES):
            X[k * LANE_BLOCK + j] = x[k]
        for k in range(D.N_PARAMS):
            P[k * LANE_BLOCK + j] = p[k]
    CTRL = np.zeros((LANE_BLOCK, IL.N_CTRL))
    fill_row(CTRL[0], cfg, obs)  # type: ignore[name-defined]  # noqa: F821 - bound
    for j in range(1, LANE_BLOCK):
        CTRL[j] = CTRL[0]
        CTRL[j, IL.A_GO] = 0.0
    LANES = np.full(1, LANE_BLOCK, dtype=np.int64)
    cars = np.zeros(LANE_BLOCK)
    advance(1, LANES, X, P, CTRL, np.empty(n_x), np.empty(n_x), np.empty(n_x), np.empty(n_x), np.empty(n_x),  # type: ignore[name-defined]  # noqa: F821
            np.empty(N_SCRATCH * LANE_BLOCK), cars.copy(), cars.copy(), cars.copy(), cars.copy(), cars.copy(), cars.copy())
    for k in range(D.N_STATES):
        x[k] = X[k * LANE_BLOCK]
    obs[K.O_T] = CTRL[0, IL.A_T]
    obs[K.O_STEER] = CTRL[0, IL.A_STEER]
    ok = CTRL[0, IL.A_GO] > 0.5
    if ok:
        ok = observe_finite(x, p, path2d, cfg, obs)  # type: ignore[name-defined]  # noqa: F821 - bound per model
    return ok  # type: ignore[no-any-return]


def make_step_lanes(label: str, observe_finite: Any) -> Any:
    """The one-car step kernel of the lanes plant, observing through ``observe_finite``."""
    return bind(_step_lanes, f"{label}_lanes", speed_target=K.speed_target_into, observe_finite=observe_finite, advance=IL.advance_lanes,
                fill_row=fill_control)
