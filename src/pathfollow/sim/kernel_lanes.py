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
from pathfollow.models.dual_track_lanes import LANE_BLOCK, N_SCRATCH, derivative_lanes, lanes_apply
from pathfollow.sim import integrators_lanes as IL
from pathfollow.sim import kernel as K
from pathfollow.sim.integrators import EXACT_ACTUATOR


@njit  # not cached on its own: numba would check only this file; the bound kernels that call it are (jit.bind)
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


@njit  # not cached on its own: numba would check only this file; the bound kernels that call it are (jit.bind)
def gather_advance(n_go: int, GO: np.ndarray, X: np.ndarray, P: np.ndarray, CFG: np.ndarray, OBS: np.ndarray, WX: np.ndarray, WP: np.ndarray,
                   CTRL: np.ndarray, K1: np.ndarray, K2: np.ndarray, K3: np.ndarray, K4: np.ndarray, TMP: np.ndarray, WS: np.ndarray, U0: np.ndarray,
                   U_MID: np.ndarray, U1: np.ndarray, SPEED: np.ndarray, DT: np.ndarray, ACT: np.ndarray, LANES: np.ndarray) -> None:
    """One control period of the cars ``GO[:n_go]`` (rows of X, P, CFG, OBS: a lockstep batch's or a vector
    env's) in vectorised blocks: gathered into the lanes layout (the last block padded with copies of the
    first car, not advanced), advanced, and their states, times and steer angles put back; ``CTRL[slot,
    A_GO]`` says whether car ``GO[slot]`` stayed finite."""
    n_x = D.N_STATES
    n_p = D.N_PARAMS
    n_blocks = (n_go + LANE_BLOCK - 1) // LANE_BLOCK
    for slot in range(n_blocks * LANE_BLOCK):
        b = GO[slot] if slot < n_go else GO[0]
        c, j = divmod(slot, LANE_BLOCK)
        xo = c * n_x * LANE_BLOCK + j
        po = c * n_p * LANE_BLOCK + j
        x = X[b]
        p = P[b]
        for k in range(n_x):
            WX[xo + k * LANE_BLOCK] = x[k]
        for k in range(n_p):
            WP[po + k * LANE_BLOCK] = p[k]
        fill_control(CTRL[slot], CFG[b], OBS[b])
        if slot >= n_go:
            CTRL[slot, IL.A_GO] = 0.0
    IL.advance_lanes(n_blocks, LANES, WX, WP, CTRL, K1, K2, K3, K4, TMP, WS, U0, U_MID, U1, SPEED, DT, ACT)
    # the outputs at the period's end from one more vectorised right-hand side (the scalar observation's
    # dual_track.outputs evaluates the scalar one per car), at the applied angle and the speed target held
    for slot in range(n_blocks * LANE_BLOCK):
        U0[slot] = CTRL[slot, IL.A_STEER]
    derivative_lanes(n_blocks, LANES[0], WX, U0, SPEED, WP, K1, WS)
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
        CTRL[slot, IL.A_DVX] = K1[xo + D.S_VX * LANE_BLOCK]
        CTRL[slot, IL.A_DVY] = K1[xo + D.S_VY * LANE_BLOCK]


@njit  # not cached on its own: numba would check only this file; the bound kernels that call it are (jit.bind)
def observe_lanes(x: np.ndarray, path2d: np.ndarray, cfg: np.ndarray, obs: np.ndarray, row: np.ndarray) -> bool:
    """The observation after :func:`gather_advance` of the car whose control row is ``row``, with
    ``dual_track.body_outputs`` on its end state and the rates gather_advance kept; False where the period
    failed or an observation is not finite (the run's ``PLANT`` end)."""
    if row[IL.A_GO] <= 0.5:
        return False
    vx = x[D.S_VX]
    vy = x[D.S_VY]
    r = x[D.S_R]
    beta, ay, ax = D.body_outputs(vx, vy, r, row[IL.A_DVX], row[IL.A_DVY])
    K.observe_outputs(x, path2d, cfg, obs, vx, vy, r, beta, ay, ax)
    return K.all_finite(obs)


class LanesWork:
    """The buffers :func:`gather_advance` takes after ``X, P, CFG, OBS``, for up to ``width`` cars, with the
    ``GO`` index list first: ``arrays`` = (GO, WX, WP, CTRL, K1, K2, K3, K4, TMP, WS, U0, U_MID, U1, SPEED, DT, ACT, LANES)."""

    def __init__(self, width: int) -> None:
        work = IL.LaneWork(-(-width // LANE_BLOCK))
        self.arrays: tuple[np.ndarray, ...] = (np.zeros(width, dtype=np.int64), work.X, work.P, work.CTRL, work.K1, work.K2, work.K3, work.K4, work.TMP, work.WS,
                       work.U0, work.U_MID, work.U1, work.SPEED, work.DT, work.ACTIVE, work.LANES)


def _step_lanes(x: np.ndarray, p: np.ndarray, path2d: np.ndarray, cfg: np.ndarray, obs: np.ndarray) -> bool:
    speed_target(path2d, cfg, obs)  # type: ignore[name-defined]  # noqa: F821 - bound
    n_x = D.N_STATES * LANE_BLOCK
    cars = np.zeros(LANE_BLOCK)
    CTRL = np.zeros((LANE_BLOCK, IL.N_CTRL))
    gather_advance(1, np.zeros(1, dtype=np.int64), x.reshape((1, x.size)), p.reshape((1, p.size)), cfg.reshape((1, cfg.size)), obs.reshape((1, obs.size)),
                   np.empty(n_x), np.empty(D.N_PARAMS * LANE_BLOCK), CTRL, np.empty(n_x), np.empty(n_x), np.empty(n_x), np.empty(n_x), np.empty(n_x),
                   np.empty(N_SCRATCH * LANE_BLOCK), cars.copy(), cars.copy(), cars.copy(), cars.copy(), cars.copy(), cars.copy(),
                   np.full(1, LANE_BLOCK, dtype=np.int64))
    return observe_lanes(x, path2d, cfg, obs, CTRL[0])


def make_step_lanes(label: str) -> Any:
    """The one-car step kernel of the lanes plant (it observes through :func:`observe_lanes`)."""
    return bind(_step_lanes, f"{label}_lanes", speed_target=K.speed_target_into)
