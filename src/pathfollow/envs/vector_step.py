"""One compiled step of N cars: :meth:`PathFollowEnv.step`'s arithmetic per lane (issue 27, item 3).

Per lane ``b`` that ``active`` marks, in the single environment's order (:mod:`pathfollow.envs.path_follow`):

1. the action: times the bound where normalised; a steer rate integrated over the control period
   (``cmd = command + a*dt``) or the steer itself; clipped to +-max steer angle as
   :func:`~pathfollow.controllers.base.clip_steer` clips (NaN: 0);
2. a non-finite command ends the episode (``COMMAND``), then the initial sample's pending end code,
   else the plant steps (:func:`pathfollow.sim.kernel` step kernel, ``PLANT`` where it fails);
3. the IWPEI integrand of the new sample (eq. 50 with the integrands of eqs. 47-49),
   ``g = (w1 + w2 (t - t0)/T) c/(E T) + w3 |delta|/(D T)``, c = |e| + |r - vx kappa|, and the end code
   (:func:`pathfollow.sim.loop.end_code`) on it;
4. the reward: ``-(g_prev + g)/2 * (t - t_prev)`` (iwpei) or ``(ds/L) (1 - min(1, q))`` (progress,
   ``q = (w1 + w2) c/E + w3 |delta|/D``, 1 where not finite);
5. the observation: the Measurement fields with beta the observer's estimate (its compiled update,
   the Python observer's code) or the true one, clipped to +-``OBS_BOUND`` (NaN kept, as ``np.clip``).

The expressions are the single environment's, term for term, so every observation and reward is its
value bit for bit (tests/envs/test_vector_env.py). The failure penalty and the status words are
added in Python on the lanes that ended.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pathfollow.sim import kernel as K
from pathfollow.sim.loop import COMMAND, GOING, L_PROGRESS, PLANT, end_code

# layout of a lane's environment state (ENV rows)
V_COMMAND, V_G, V_T0, V_PROGRESS, V_PENDING = range(5)
N_ENV = 5
# layout of the constants (one vector for every lane)
(Q_W1, Q_W2, Q_W3, Q_BIG_T, Q_NORM_ERROR, Q_NORM_STEER, Q_LIMIT, Q_BOUND, Q_DT, Q_STEER_RATE, Q_PROGRESS_REWARD, Q_NORMALIZE, Q_LENGTH,
 Q_OBS_BOUND, Q_TRUE_BETA) = range(15)
N_CONST = 15


@njit  # not cached on its own: numba would check only this file; the bound kernels that call it are (jit.bind)
def _command(a: float, env: np.ndarray, obs: np.ndarray, cfg: np.ndarray, q: np.ndarray) -> int:
    """Steps 1-2 for one lane: the command into ``cfg`` and ``env``; GOING when the plant is to step, else the end code."""
    if q[Q_NORMALIZE] > 0.5:
        a *= q[Q_BOUND]
    cmd = env[V_COMMAND] + a * q[Q_DT] if q[Q_STEER_RATE] > 0.5 else a
    limit = q[Q_LIMIT]
    if cmd > limit:  # clip_steer
        cmd = limit
    elif cmd < -limit:
        cmd = -limit
    elif cmd != cmd:
        cmd = 0.0
    env[V_COMMAND] = cmd
    if not math.isfinite(cmd):
        return COMMAND
    if env[V_PENDING] != GOING:
        return int(env[V_PENDING])
    cfg[K.C_STEER_CMD] = cmd
    return GOING


@njit  # not cached on its own: numba would check only this file; the bound kernels that call it are (jit.bind)
def _score(obs: np.ndarray, env: np.ndarray, ends: np.ndarray, lane: np.ndarray, q: np.ndarray, t_prev: float) -> tuple[float, int]:
    """Steps 3-4 for one lane after its plant step: (reward, end code)."""
    w1 = q[Q_W1]
    w2 = q[Q_W2]
    w3 = q[Q_W3]
    big_t = q[Q_BIG_T]
    norm_error = q[Q_NORM_ERROR]
    norm_steer = q[Q_NORM_STEER]
    c = abs(obs[K.O_E]) + abs(obs[K.O_YAW_RATE] - obs[K.O_VX] * obs[K.O_KAPPA])
    g = (w1 + w2 * (obs[K.O_T] - env[V_T0]) / big_t) * c / (norm_error * big_t) + w3 * abs(obs[K.O_STEER]) / (norm_steer * big_t)
    progress = env[V_PROGRESS]
    code = end_code(obs, ends, lane)
    env[V_PROGRESS] = lane[L_PROGRESS]
    if q[Q_PROGRESS_REWARD] > 0.5:
        cost = (w1 + w2) * c / norm_error + w3 * abs(obs[K.O_STEER]) / norm_steer
        cost = min(1.0, cost) if math.isfinite(cost) else 1.0
        reward = (env[V_PROGRESS] - progress) / q[Q_LENGTH] * (1.0 - cost)
    else:
        reward = -0.5 * (env[V_G] + g) * (obs[K.O_T] - t_prev)
    env[V_G] = g
    return reward, code


@njit  # not cached on its own: numba would check only this file; the bound kernels that call it are (jit.bind)
def _observation(obs: np.ndarray, beta: float, bound: float, out: np.ndarray) -> None:
    """Step 5 for one lane: the Measurement fields, beta the given one, clipped to +-bound (NaN kept)."""
    for j in range(out.shape[0]):
        v = beta if j == K.O_BETA else obs[j]
        if v < -bound:
            v = -bound
        elif v > bound:
            v = bound
        out[j] = v


def _vector_step(actions, active, X, P, path2d, CFG, OBS, ENDS, LANE, OBS_STATE, OBS_PARAMS, ENV, q, out_obs, rewards, codes):
    """Every active lane one control period (module docstring); ``step`` and ``update`` bound per plant and observer."""
    for b in range(X.shape[0]):
        if not active[b]:
            continue
        obs = OBS[b]
        rewards[b] = 0.0
        code = _command(actions[b], ENV[b], obs, CFG[b], q)
        if code != GOING:
            codes[b] = code
            continue
        t_prev = obs[K.O_T]
        if not step(X[b], P[b], path2d, CFG[b], obs):  # noqa: F821 - bound per plant
            codes[b] = PLANT
            continue
        rewards[b], code = _score(obs, ENV[b], ENDS[b], LANE[b], q, t_prev)
        beta = obs[K.O_BETA] if q[Q_TRUE_BETA] > 0.5 else update(obs, OBS_STATE[b], OBS_PARAMS[b])  # noqa: F821 - bound per observer
        _observation(obs, beta, q[Q_OBS_BOUND], out_obs[b])
        codes[b] = code


def _vector_step_lanes(actions, active, X, P, path2d, CFG, OBS, ENDS, LANE, OBS_STATE, OBS_PARAMS, ENV, q, out_obs, rewards, codes, GO, T_PREV, WX, WP,
                       CTRL, K1, K2, K3, K4, TMP, WS, U0, U_MID, U1, SPEED, DT, ACT, LANES):
    """:func:`_vector_step` with the plant of every going lane advanced at once in vectorised blocks
    (``sim.plant_kernel = "lanes"``): the same three parts per lane as the one-car lanes step kernel, so
    each env's observations and rewards equal a single env's with that kernel bit for bit; ``speed_target``,
    ``observe_lanes``, ``gather_advance`` and ``update`` bound."""
    n_go = 0
    for b in range(X.shape[0]):
        if not active[b]:
            continue
        obs = OBS[b]
        rewards[b] = 0.0
        code = _command(actions[b], ENV[b], obs, CFG[b], q)
        if code != GOING:
            codes[b] = code
            continue
        T_PREV[b] = obs[K.O_T]
        speed_target(path2d, CFG[b], obs)  # noqa: F821 - bound
        GO[n_go] = b
        n_go += 1
    if n_go == 0:
        return
    gather_advance(n_go, GO, X, P, CFG, OBS, WX, WP, CTRL, K1, K2, K3, K4, TMP, WS, U0, U_MID, U1, SPEED, DT, ACT, LANES)  # noqa: F821 - bound
    for slot in range(n_go):
        b = GO[slot]
        obs = OBS[b]
        if not observe_lanes(X[b], path2d, CFG[b], obs, CTRL[slot]):  # noqa: F821 - bound
            codes[b] = PLANT
            continue
        rewards[b], code = _score(obs, ENV[b], ENDS[b], LANE[b], q, T_PREV[b])
        beta = obs[K.O_BETA] if q[Q_TRUE_BETA] > 0.5 else update(obs, OBS_STATE[b], OBS_PARAMS[b])  # noqa: F821 - bound per observer
        _observation(obs, beta, q[Q_OBS_BOUND], out_obs[b])
        codes[b] = code
