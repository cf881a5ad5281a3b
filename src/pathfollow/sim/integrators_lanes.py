"""RK4 with the exact steering actuator over blocks of cars (``sim.plant_kernel = "lanes"``, issue 27).

:func:`advance_lanes` is :func:`pathfollow.sim.integrators._advance_exact_actuator` for several cars at
once, on the structure-of-arrays layout of :mod:`pathfollow.models.dual_track_lanes` (blocks of
``LANE_BLOCK`` cars, each quantity's values side by side): every plant step evaluates the four RK4
stages of every car with one vectorised right-hand side each, then combines them with the same
expressions as the single-car step (``x + 0.5*dt*k1`` ... ``x + dt/6*(k1 + 2 k2 + 2 k3 + k4)``, compiled
without fast-math as there).

Per car, as the single-car advance: its own plant step ``dt``, number of steps, actuator limits and
command; the actuator's angle at each stage time from :func:`~pathfollow.sim.integrators.actuator_exact`;
its time advanced by ``dt`` per step; it stops at the first step whose state is not finite, with that
state kept and ``ok`` cleared. A car that takes fewer steps, has stopped or pads a block keeps its state
(the stages are computed and not applied).

Each car's arithmetic is the same in every lane and block (no remainder loop: ``lanes`` is always
``LANE_BLOCK``), so a car's trajectory does not depend on which cars share its block. Against the scalar
kernel it agrees to rounding, not bit for bit: the scalar right-hand side contracts multiply-adds where
its compiler sees fit, and the vector one where its compiler does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pathfollow.models import dual_track as D
from pathfollow.models.dual_track_lanes import LANE_BLOCK, N_SCRATCH, derivative_lanes, flat_index
from pathfollow.sim.integrators import actuator_exact

# a car's row of the control table CTRL (one row per car, lanes order)
A_STEER = 0  # in: the applied angle at the period's start; out: at its end (or at the failing step)
A_CMD = 1  # the command, held over the period
A_SPEED = 2  # the speed controller's target
A_N_STEPS = 3
A_DT = 4
A_MAX_ANGLE = 5
A_MAX_RATE = 6
A_TAU = 7
A_T = 8  # in: the period's start time; out: the time reached
A_GO = 9  # in: 1 to advance this car; out: 1 where every state stayed finite
# out, written by kernel_lanes.gather_advance (not by advance_lanes): the right-hand side's dvx/dt and dvy/dt
# at the period's end, from which the observation's ax and ay come
A_DVX = 10
A_DVY = 11
N_CTRL = 12


class LaneWork:
    """The buffers of :func:`advance_lanes` for up to ``n_blocks`` blocks (allocated once per batch)."""

    def __init__(self, n_blocks: int) -> None:
        cars = n_blocks * LANE_BLOCK
        self.n_blocks = n_blocks
        self.X = np.zeros(cars * D.N_STATES)
        self.P = np.zeros(cars * D.N_PARAMS)
        self.K1, self.K2, self.K3, self.K4, self.TMP = (np.zeros(cars * D.N_STATES) for _ in range(5))
        self.WS = np.zeros(cars * N_SCRATCH)
        self.U0, self.U_MID, self.U1, self.SPEED, self.DT, self.ACTIVE = (np.zeros(cars) for _ in range(6))
        self.CTRL = np.zeros((cars, N_CTRL))
        self.LANES = np.full(1, LANE_BLOCK, dtype=np.int64)  # read from memory: opaque to the compiler


@njit
def _stage(n_blocks: int, lanes: int, X: np.ndarray, K: np.ndarray, DT: np.ndarray, scale: float, TMP: np.ndarray) -> None:
    # TMP = x + (scale*dt)*k, the single-car step's 'x[i] + 0.5 * dt * k1[i]' (scale 0.5) or 'x[i] + dt * k3[i]'
    for c in range(n_blocks):
        xo = flat_index(0, c * D.N_STATES, 0)
        for row in range(D.N_STATES):
            for j in range(np.uint64(lanes)):
                i = flat_index(xo, row, j)
                dt = DT[flat_index(0, c, j)]
                TMP[i] = X[i] + (scale * dt if scale != 1.0 else dt) * K[i]


@njit
def _combine(n_blocks: int, lanes: int, X: np.ndarray, K1: np.ndarray, K2: np.ndarray, K3: np.ndarray, K4: np.ndarray, DT: np.ndarray,
             ACTIVE: np.ndarray) -> None:
    for c in range(n_blocks):
        xo = flat_index(0, c * D.N_STATES, 0)
        for row in range(D.N_STATES):
            for j in range(np.uint64(lanes)):
                i = flat_index(xo, row, j)
                car = flat_index(0, c, j)
                new = X[i] + (DT[car] / 6.0) * (K1[i] + 2.0 * K2[i] + 2.0 * K3[i] + K4[i])
                X[i] = new if ACTIVE[car] > 0.5 else X[i]


@njit
def advance_lanes(n_blocks: int, LANES: np.ndarray, X: np.ndarray, P: np.ndarray, CTRL: np.ndarray, K1: np.ndarray, K2: np.ndarray, K3: np.ndarray,
                  K4: np.ndarray, TMP: np.ndarray, WS: np.ndarray, U0: np.ndarray, U_MID: np.ndarray, U1: np.ndarray, SPEED: np.ndarray, DT: np.ndarray,
                  ACTIVE: np.ndarray) -> None:
    """Every car of ``CTRL`` whose ``A_GO`` is set advanced over its control period (module docstring)."""
    lanes = LANES[0]
    cars = n_blocks * LANE_BLOCK
    max_steps = 0
    for car in range(cars):
        row = CTRL[car]
        SPEED[car] = row[A_SPEED]
        DT[car] = row[A_DT]
        U1[car] = min(max(row[A_STEER], -row[A_MAX_ANGLE]), row[A_MAX_ANGLE])
        if row[A_GO] > 0.5:
            max_steps = max(max_steps, int(row[A_N_STEPS]))
    for k in range(max_steps):
        for car in range(cars):
            row = CTRL[car]
            go = row[A_GO] > 0.5 and k < int(row[A_N_STEPS])
            ACTIVE[car] = 1.0 if go else 0.0
            U0[car] = U1[car]
            if go:
                max_angle = row[A_MAX_ANGLE]
                target = min(max(row[A_CMD], -max_angle), max_angle)
                dt = row[A_DT]
                U_MID[car] = actuator_exact(row[A_STEER], target, (k + 0.5) * dt, max_angle, row[A_MAX_RATE], row[A_TAU])
                U1[car] = actuator_exact(row[A_STEER], target, (k + 1.0) * dt, max_angle, row[A_MAX_RATE], row[A_TAU])
            else:
                U_MID[car] = U0[car]
        derivative_lanes(n_blocks, lanes, X, U0, SPEED, P, K1, WS)
        _stage(n_blocks, lanes, X, K1, DT, 0.5, TMP)
        derivative_lanes(n_blocks, lanes, TMP, U_MID, SPEED, P, K2, WS)
        _stage(n_blocks, lanes, X, K2, DT, 0.5, TMP)
        derivative_lanes(n_blocks, lanes, TMP, U_MID, SPEED, P, K3, WS)
        _stage(n_blocks, lanes, X, K3, DT, 1.0, TMP)
        derivative_lanes(n_blocks, lanes, TMP, U1, SPEED, P, K4, WS)
        _combine(n_blocks, lanes, X, K1, K2, K3, K4, DT, ACTIVE)
        for car in range(cars):
            if ACTIVE[car] < 0.5:
                continue
            row = CTRL[car]
            row[A_T] += row[A_DT]
            c, j = divmod(car, LANE_BLOCK)
            xo = (c * D.N_STATES) * LANE_BLOCK + j
            for s in range(D.N_STATES):
                if not math.isfinite(X[xo + s * LANE_BLOCK]):
                    row[A_GO] = 0.0  # stops here, this state kept, as the single-car advance returns
                    row[A_STEER] = U1[car]
                    break
    for car in range(cars):
        row = CTRL[car]
        if row[A_GO] > 0.5:
            row[A_STEER] = U1[car]
