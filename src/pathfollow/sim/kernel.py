"""Compiled per-sample kernel: advance the plant over one control period, then observe.

One compiled call per controller sample does everything between two samples:
the steering actuator and RK4 over every plant step, the model's outputs, and
the projection of the CG and of the front axle onto the path. This keeps the
Python-level work per sample to the controller itself.

``_observe`` and ``_step`` are templates whose model functions (``outputs``,
``advance``) are free globals; :func:`make_kernel` binds them per model with
:func:`pathfollow.jit.bind`, so that numba caches them on disk.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from pathfollow.controllers.base import Measurement
from pathfollow.models.base import OUT_AX, OUT_AY, OUT_BETA, OUT_VX, OUT_VY, OUT_YAW_RATE, STATE_X, STATE_Y, STATE_YAW
from pathfollow.paths.reference_path import interp_heading, interp_uniform, project_point  # noqa: F401
from pathfollow.sim.config import DEFAULT_INTEGRATOR
from pathfollow.sim.integrators import make_advance_model
from pathfollow.jit import bind

# layout of the observation vector the kernel fills: the Measurement a controller
# sees, field for field, then the slots only the simulator reads
OBS_FIELDS = Measurement._fields + ("ax", "index", "index_front")
N_MEASUREMENT = len(Measurement._fields)
N_OBS = len(OBS_FIELDS)
_SLOT = {name: i for i, name in enumerate(OBS_FIELDS)}
O_T = _SLOT["t"]
O_X = _SLOT["x"]
O_Y = _SLOT["y"]
O_YAW = _SLOT["yaw"]
O_VX = _SLOT["vx"]
O_VY = _SLOT["vy"]
O_YAW_RATE = _SLOT["yaw_rate"]
O_AY = _SLOT["ay"]
O_BETA = _SLOT["beta"]
O_STEER = _SLOT["steer"]
O_S = _SLOT["s"]
O_E = _SLOT["lateral_error"]
O_HEADING_ERROR = _SLOT["heading_error"]
O_E_RATE = _SLOT["lateral_error_rate"]
O_KAPPA = _SLOT["curvature"]
O_SPEED_REF = _SLOT["speed_ref"]
O_E_FRONT = _SLOT["lateral_error_front"]
O_HEADING_ERROR_FRONT = _SLOT["heading_error_front"]
O_S_FRONT = _SLOT["s_front"]
O_AX = _SLOT["ax"]
O_INDEX = _SLOT["index"]
O_INDEX_FRONT = _SLOT["index_front"]
assert len(_SLOT) == N_OBS, "observation slot names must be unique"

_KERNELS: dict[tuple[str, str, str], tuple[Any, Any]] = {}
_PARTS: dict[Any, tuple[Any, Any]] = {}


@njit(cache=True)
def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# layout of the run-constant configuration vector
C_N_SUB = 0
C_DT = 1
C_MAX_ANGLE = 2
C_MAX_RATE = 3
C_TAU = 4
C_DS = 5
C_LENGTH = 6
C_CLOSED = 7
C_TURN = 8
C_WINDOW = 9
C_LF = 10
C_STEER_CMD = 11
C_SPEED_TARGET = 12
C_SPEED_PREVIEW_M = 13
C_SPEED_PREVIEW_S = 14
N_CFG = 15


def pack_path(path: Any) -> np.ndarray:
    """Path samples as one C-contiguous (5, N) array: x, y, heading, curvature, speed."""
    return np.ascontiguousarray(np.vstack([path.x, path.y, path.heading, path.curvature, path.speed]))


def _observe(x: np.ndarray, p: np.ndarray, path2d: np.ndarray, cfg: np.ndarray, obs: np.ndarray) -> None:
    u = np.empty(2)
    u[0] = obs[O_STEER]
    u[1] = cfg[C_SPEED_TARGET]
    out = outputs(obs[O_T], x, u, p)  # type: ignore[name-defined]  # noqa: F821 - bound per model
    observe_outputs(x, path2d, cfg, obs, out[OUT_VX], out[OUT_VY], out[OUT_YAW_RATE], out[OUT_BETA], out[OUT_AY], out[OUT_AX])


@njit  # not cached on its own: numba would check only this file; the bound kernels that call it are (jit.bind)
def observe_outputs(x: np.ndarray, path2d: np.ndarray, cfg: np.ndarray, obs: np.ndarray, vx: float, vy: float, yaw_rate: float, beta: float,
                    ay: float, ax: float) -> None:
    """The observation of the state ``x`` on the path, given the model's outputs at it (the lanes plant
    computes those for a block of cars at once)."""
    px = path2d[0]
    py = path2d[1]
    ph = path2d[2]
    pk = path2d[3]
    pv = path2d[4]
    ds = cfg[C_DS]
    length = cfg[C_LENGTH]
    closed = cfg[C_CLOSED] > 0.5
    turn = cfg[C_TURN]
    window = int(cfg[C_WINDOW])
    lf = cfg[C_LF]
    idx = int(obs[O_INDEX])
    idx_f = int(obs[O_INDEX_FRONT])
    xx = x[STATE_X]
    yy = x[STATE_Y]
    yaw = x[STATE_YAW]
    s, e, i, _ = project_point(px, py, ds, length, closed, xx, yy, idx, window)
    path_heading = interp_heading(ph, ds, closed, turn, s)
    he = wrap(yaw - path_heading)
    fx = xx + lf * math.cos(yaw)
    fy = yy + lf * math.sin(yaw)
    s_f, e_f, i_f, _ = project_point(px, py, ds, length, closed, fx, fy, idx_f, window)
    he_f = wrap(yaw - interp_heading(ph, ds, closed, turn, s_f))
    obs[O_X] = xx
    obs[O_Y] = yy
    obs[O_YAW] = yaw
    obs[O_VX] = vx
    obs[O_VY] = vy
    obs[O_YAW_RATE] = yaw_rate
    obs[O_AY] = ay
    obs[O_BETA] = beta
    obs[O_S] = s
    obs[O_E] = e
    obs[O_HEADING_ERROR] = he
    # Frenet: de/dt = vx*sin(e_psi) + vy*cos(e_psi)
    obs[O_E_RATE] = vx * math.sin(he) + vy * math.cos(he)
    obs[O_KAPPA] = interp_uniform(pk, ds, closed, s)
    obs[O_SPEED_REF] = interp_uniform(pv, ds, closed, s)
    obs[O_E_FRONT] = e_f
    obs[O_HEADING_ERROR_FRONT] = he_f
    obs[O_S_FRONT] = s_f
    obs[O_AX] = ax
    obs[O_INDEX] = i
    obs[O_INDEX_FRONT] = i_f


@njit  # not cached on its own: numba would check only this file; the bound kernels that call it are (jit.bind)
def all_finite(obs: np.ndarray) -> bool:
    """Whether every observation is finite (a period that ends otherwise is the plant's failure)."""
    for k in range(N_OBS):
        if not math.isfinite(obs[k]):
            return False
    return True


@njit  # not cached on its own: numba would check only this file; the bound kernels that call it are (jit.bind)
def speed_target_into(path2d: np.ndarray, cfg: np.ndarray, obs: np.ndarray) -> None:
    """The speed controller's target for the next period into ``cfg``: it previews the profile, as a driver reads the road ahead."""
    s_preview = obs[O_S] + cfg[C_SPEED_PREVIEW_M] + cfg[C_SPEED_PREVIEW_S] * max(obs[O_VX], 0.0)
    cfg[C_SPEED_TARGET] = interp_uniform(path2d[4], cfg[C_DS], cfg[C_CLOSED] > 0.5, s_preview)


def _observe_finite(x: np.ndarray, p: np.ndarray, path2d: np.ndarray, cfg: np.ndarray, obs: np.ndarray) -> bool:
    # after a period that stayed finite: observe, and fail where an observation is not finite
    observe(x, p, path2d, cfg, obs)  # type: ignore[name-defined]  # noqa: F821 - bound per model
    return all_finite(obs)


def _step(x: np.ndarray, p: np.ndarray, path2d: np.ndarray, cfg: np.ndarray, obs: np.ndarray) -> bool:
    speed_target(path2d, cfg, obs)  # type: ignore[name-defined]  # noqa: F821 - bound (compiled speed_target_into)
    t, steer, ok = advance(obs[O_T], x, obs[O_STEER], cfg[C_STEER_CMD], cfg[C_SPEED_TARGET], int(cfg[C_N_SUB]), cfg[C_DT], p, cfg[C_MAX_ANGLE], cfg[C_MAX_RATE], cfg[C_TAU])  # type: ignore[name-defined]  # noqa: F821 - bound per model
    obs[O_T] = t
    obs[O_STEER] = steer
    if ok:
        ok = observe_finite(x, p, path2d, cfg, obs)  # type: ignore[name-defined]  # noqa: F821 - bound per model
    return ok  # type: ignore[no-any-return]  # from the bound advance, untyped


def make_kernel(model: Any, integrator: str = DEFAULT_INTEGRATOR, step_factory: Any = None) -> tuple[Any, Any]:
    """(observe, step) compiled for ``model``; cached per process.

    ``observe(x, p, path2d, cfg, obs)`` fills ``obs`` from the state;
    ``step(x, p, path2d, cfg, obs) -> ok`` advances one control period with the
    command and speed target in ``cfg`` and then observes. Few, array-only
    arguments keep numba's per-call dispatch cost near one microsecond.
    ``step_factory(label)``, where given, makes the step in place of the scalar one:
    ``sim.plant_kernel = "lanes"``'s :func:`pathfollow.sim.kernel_lanes.make_step_lanes` (the car in a block
    of the vectorised plant; :func:`kernel_parts` gives a lockstep batch the parts around its own advance).
    """
    kind = "scalar" if step_factory is None else step_factory.__name__
    key = (model.name, integrator, kind)
    if key in _KERNELS:
        return _KERNELS[key]
    label = f"{model.name}_{integrator}"
    observe = bind(_observe, label, outputs=model.outputs)
    observe_finite = bind(_observe_finite, label, observe=observe)
    if step_factory is not None:
        step = step_factory(label)
    else:
        advance = make_advance_model(model, integrator)
        step = bind(_step, label, advance=advance, observe_finite=observe_finite, speed_target=speed_target_into)
    _KERNELS[key] = (observe, step)
    _PARTS[step] = (observe_finite, speed_target_into)
    return observe, step


def kernel_parts(step: Any) -> tuple[Any, Any]:
    """(observe_finite, speed_target) of a step kernel :func:`make_kernel` made. The lanes step's observation
    is :func:`pathfollow.sim.kernel_lanes.observe_lanes`, and its speed target is always :func:`speed_target_into`,
    which the lanes batch and vector env bind directly."""
    return _PARTS[step]


def compiled_kernels() -> list[tuple[str, str]]:
    """(model name, integrator) of every kernel this process has built, sorted."""
    return sorted({key[:2] for key in _KERNELS})


def precompile(model: Any, integrator: str = DEFAULT_INTEGRATOR, step_factory: Any = None) -> None:
    """Compile (or load from the disk cache) ``model``'s kernel for the simulator's array types,
    taking no step: a process that forks workers afterwards hands them ready code."""
    from numba import types

    if getattr(model, "external", False):  # stepped in Python (sim/external.py): nothing to compile
        return
    vector, matrix = types.float64[::1], types.float64[:, ::1]
    observe, step = make_kernel(model, integrator, step_factory)
    observe.compile((vector, vector, matrix, vector, vector))
    step.compile((vector, vector, matrix, vector, vector))
