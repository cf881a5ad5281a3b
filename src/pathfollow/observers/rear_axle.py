"""Sideslip from the kinematics and the rear axle (observer ``rear-axle``; issue 24, docs/paper-notes.md 5.15; our design).

Why. The super-twisting observer (``sto``, sideslip.py) runs eq. 1 whole, front axle included, and the front axle
is where the design model and the car disagree most (Table I's front against Table II's tyres: the car's steer
gain is 2-2.7 times the model's, paper-notes 5.9): on ISO 3888-1 at 80 km/h it overestimates the peak sideslip by
about 30 %. With the lateral acceleration measured, the sideslip does not need the front axle at all: the rear
axle carries it (body_sideslip.py derives the same relation for a prescribed a_y).

What. Two estimates, each good where the other is not, blended (a complementary filter):

- the kinematics, exact on any car: beta_dot = a_y/V - r (measured a_y, yaw rate r, speed V), which drifts with
  any bias of a_y or r;
- the rear axle, algebraic and drift-free: m*a_y = Fyf + Fyr and Iz*r_dot = lf*Fyf - lr*Fyr give
  Fyr = (lf*m*a_y - Iz*r_dot)/L, and Fyr = Cr*(lr*r/V - beta) (eq. 1's rear axle) gives
  beta_axle = lr*r/V - (lf*m*a_y - Iz*r_dot)/(L*Cr), off where the rear tyre leaves its linear range.

    beta_hat_dot = a_y/V - r + (beta_axle - beta_hat)/T

The r_dot inside beta_axle is not differentiated: with w = beta_hat - (Iz/(L*Cr*T))*r the filter reads
w_dot = a_y/V - r + (lr*r/V - lf*m*a_y/(L*Cr) - beta_hat)/T, a first-order filter of measured signals only; it is
stepped once per control sample with w taken implicitly (stable for any T/dt) and starts on beta_axle without
r_dot. Design data only: m, Iz, lf, lr and mu*Cr of Table I (design_model.coefficients). T: longer than the yaw
mode's time constant (0.1-0.15 s at 60-120 km/h for Table I) so the kinematics carry the transients, short against
a manoeuvre so a sensor bias cannot drift it (an a_y bias b moves beta_hat by b*T/V: 0.002 rad for 0.2 m/s^2 at
80 km/h with T = 0.2 s).

Measured (dual-track, tyre A, eq. 14, sta-rate, rms / peak error of the estimate in rad): ISO 3888-1 80 km/h
0.0021 / 0.0063 against ``sto``'s 0.0095 / 0.0209; dlc-120 0.0019 / 0.0051 against 0.0088 / 0.0203; handling
0.0040 / 0.0133 against 0.0138 / 0.0252.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pathfollow.controllers.base import Measurement
from pathfollow.models import design_model
from pathfollow.observers.base import SideslipObserver
from pathfollow.params.base import Params, param, positive


@dataclasses.dataclass(frozen=True)
class RearAxleObserverParams(Params):
    kind = "rear-axle"

    time_constant: float = param(0.2, "s", "T of the blend: the rear axle's estimate corrects the kinematic integration with this time constant; rule: longer than the yaw mode's time constant (0.1-0.15 s), short against a manoeuvre (2-3 s)", positive)
    min_speed: float = param(1.0, "m/s", "floor on |vx| in the 1/V terms", positive)


class RearAxleSideslipObserver(SideslipObserver[RearAxleObserverParams]):
    name = "rear-axle"
    params_type = RearAxleObserverParams

    def reset(self, context) -> None:
        super().reset(context)
        c = design_model.coefficients(context.vehicle)
        wheelbase = c.cg_to_front_axle + c.cg_to_rear_axle
        p = self.params
        # (lr, lf*m/(L*Cr), Iz/(L*Cr), T, min_speed, dt)
        self._params = (c.cg_to_rear_axle, c.cg_to_front_axle * c.mass / (wheelbase * c.axle_stiffness_rear),
                        c.yaw_inertia / (wheelbase * c.axle_stiffness_rear), p.time_constant, p.min_speed, float(context.control_dt))
        self._state = (0.0, 0.0, 0.0, -math.inf)  # w, beta_hat, started, t of the last sample

    def update(self, m) -> float:
        self._state = rear_axle_step(self._params, self._state, m.vx, m.t, m.yaw_rate, m.ay)
        return self._state[1]

    def compiled(self):
        """The update for the simulator's compiled loop: (function, params, state, sync)."""
        return compiled_update, np.array(self._params, dtype=float), np.array(self._state, dtype=float), self._sync_compiled

    def _sync_compiled(self, state) -> None:
        self._state = (float(state[0]), float(state[1]), float(state[2]), float(state[3]))


def rear_axle_step(params, state, vx, t, r, ay):
    """One update (module docstring) on plain floats; the compiled loop compiles the same code. ``state`` =
    (w, beta_hat, started, t_last); returns the new state."""
    lr, ay_coef, rdot_coef, tau, min_speed, dt = params
    w, beta, started, t_last = state
    v = abs(vx)
    if v < min_speed:
        v = min_speed
    if not (v < 1e9) or not (r == r) or not (ay == ay):  # non-finite input: hold the estimate
        return state
    if not t > t_last:  # a held (lost) sample carries no new information
        return state
    static = lr * r / v - ay_coef * ay  # beta_axle without its r_dot term
    gain = rdot_coef / tau
    if started < 0.5:
        beta = static
        w = beta - gain * r
        return w, beta, 1.0, t
    w = (w + dt * (ay / v - r + (static - gain * r) / tau)) / (1.0 + dt / tau)
    return w, w + gain * r, 1.0, t


_VX, _T, _YAW_RATE, _AY = (Measurement._fields.index(n) for n in ("vx", "t", "yaw_rate", "ay"))


def compiled_update(obs, state, params):
    """:func:`rear_axle_step` on the simulator's arrays (``state`` = [w, beta, started, t]); returns beta_hat."""
    w, beta, started, t_last = rear_axle_step((params[0], params[1], params[2], params[3], params[4], params[5]),
                                              (state[0], state[1], state[2], state[3]), obs[_VX], obs[_T], obs[_YAW_RATE], obs[_AY])
    state[0], state[1], state[2], state[3] = w, beta, started, t_last
    return beta
