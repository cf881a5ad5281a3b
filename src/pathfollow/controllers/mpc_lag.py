"""Inversion of the steering actuator's first-order lag for the MPCs' command.

With an actuator lag (``vehicle.steering_time_constant`` tau > 0, opt-in) the
MPC's command is the angle whose rate-limited first-order response reaches the
planned steer after one control period, not the planned steer itself. The
actuator is the continuous-time model of
:func:`pathfollow.sim.integrators.steering_actuator` (eq. 14 plus the lag).
"""

from __future__ import annotations

import math


def lag_command(target: float, applied_steer: float, period: float, max_rate: float, max_angle: float, tau: float) -> float:
    """Command whose response reaches ``target`` after ``period`` from ``applied_steer``
    through the actuator of eq. 14 with a first-order lag ``tau`` > 0.

    The actuator moves at rate min(max_rate, |c - delta| / tau) towards the command c:
    with g = |c - delta0| <= tau R the response is pure lag, d = g (1 - exp(-T/tau));
    beyond, it slews at R for t1 = (g - tau R)/R and then lags, d = h + tau R (1 - exp(-(T - t1)/tau))
    with h = g - tau R. Both are increasing in g; the inverse is closed-form in the first
    case and found by bisection in the second. A target beyond what the slew reaches (d >= R T)
    asks for the smallest command that slews the whole period. The result is clipped to
    +-max_angle; a non-finite applied steer counts as 0.
    """
    T = period
    R = max_rate
    amax = max_angle
    d0 = min(max(applied_steer, -amax), amax) if math.isfinite(applied_steer) else 0.0
    d = target - d0
    sgn = 1.0 if d >= 0.0 else -1.0
    d = abs(d)
    a = math.exp(-T / tau)
    if d <= tau * R * (1.0 - a):
        g = d / (1.0 - a)
    elif d >= R * T:
        g = R * T + tau * R
    else:
        lo, hi = 0.0, R * T
        for _ in range(60):
            h = 0.5 * (lo + hi)
            if h + tau * R * (1.0 - math.exp(-(T - h / R) / tau)) < d:
                lo = h
            else:
                hi = h
        g = 0.5 * (lo + hi) + tau * R
    cmd = d0 + sgn * g
    return min(max(cmd, -amax), amax)


class ActuatorLagEstimator:
    """Online estimate of an unmodelled first-order steering lag (``MPCParams.estimate_actuator_lag``).

    Between two samples the actuator of eq. 14 with a lag tau takes the applied steer from
    delta_0 towards the command c as delta_1 - c = a (delta_0 - c), a = exp(-T/tau), as long
    as it does not slew at the rate limit (an ideal actuator, tau = 0, reaches c: a = 0).
    With x = delta_0 - c and y = delta_1 - c, a is estimated by exponentially weighted least
    squares a = sum(w y x) / sum(w x^2) over the samples that excite it (|x| >= ``min_step``)
    and did not slew (|delta_1 - delta_0| < 0.95 R T), with forgetting time ``memory``;
    tau = -T / ln(a), 0 while a <= exp(-T/0.005) (a lag below 5 ms is no lag at this period).
    Measured signals only: the previous command, and the applied steer then and now.
    """

    def __init__(self, period: float, max_rate: float, min_step: float, memory: float) -> None:
        self.period, self.max_rate, self.min_step = float(period), float(max_rate), float(min_step)
        self.forget = 1.0 - self.period / memory if memory > self.period else 0.5
        self.sxy = 0.0
        self.sxx = 0.0
        self.tau = 0.0
        self._last_steer: float | None = None  # the applied steer of the previous sample

    def update(self, applied_steer: float, previous_command: float | None) -> float:
        """The estimate after this sample's applied steer (``previous_command``: what was sent last)."""
        delta0 = self._last_steer
        if delta0 is not None and previous_command is not None and math.isfinite(applied_steer) and math.isfinite(previous_command):
            command = previous_command
            x, y = delta0 - command, applied_steer - command
            if abs(x) >= self.min_step and abs(applied_steer - delta0) < 0.95 * self.max_rate * self.period:
                self.sxy = self.forget * self.sxy + x * y
                self.sxx = self.forget * self.sxx + x * x
                a = self.sxy / self.sxx
                floor = math.exp(-self.period / 0.005)
                self.tau = -self.period / math.log(a) if floor < a < 1.0 else (0.0 if a <= floor else self.tau)
        self._last_steer = applied_steer if math.isfinite(applied_steer) else None
        return self.tau
