"""Stanley steering law (Hoffmann, Tomlin, Montemerlo, Thrun, "Autonomous
automobile trajectory tracking for off-road driving", ACC 2007), the paper's
benchmark I, eq. 15.

Eq. 15 is printed as ``delta = e_phi + atan(k*e/Vx)`` in a convention where
the errors are measured path-minus-vehicle. In ISO 8855 signs (lateral error
positive when the car is LEFT of the path, heading error = yaw - path
heading, steer positive left) the same law reads

    delta = -heading_error_front - atan(k*e_front / (v_soft + |vx|))
            - k_r*(yaw_rate - vx*kappa)                 (k_r = 0 by default)

with both errors taken at the front axle as in the original method.
``v_soft`` (``softening_speed``) is Hoffmann's low-speed softening constant:
at 0 km/h the law stays finite; at the paper's speeds (>= 9 m/s) 1 m/s
changes the effective gain by at most ~10 %. The optional yaw-rate damping
term (Hoffmann 2007, sec. V) is off by default. The command is clipped to
+-max_steer_angle of the context vehicle.
"""

from __future__ import annotations

import dataclasses
import math

from pathfollow.controllers.base import Controller, Measurement, clip_steer
from pathfollow.params.base import Params, Tunable, non_negative, param, positive


@dataclasses.dataclass(frozen=True)
class StanleyParams(Params):
    kind = "stanley"

    k: float = param(9.0, "1/s", "cross-track gain: atan(k*e_front/(v_soft+vx)) (paper: k = 9)", positive)
    softening_speed: float = param(1.0, "m/s", "low-speed softening constant added to |vx| in the atan denominator", positive)
    yaw_rate_gain: float = param(0.0, "s", "yaw-rate damping gain k_r on (r - vx*kappa) (0 = off)", non_negative)

    search_space = (Tunable("k", 0.5, 40.0, log=True), Tunable("softening_speed", 0.1, 10.0, log=True), Tunable("yaw_rate_gain", 0.0, 0.5))


class Stanley(Controller):
    name = "stanley"
    params_type = StanleyParams
    description = "Stanley law (eq. 15, ISO signs) on front-axle errors with low-speed softening"
    diagnostic_names = ("heading_term", "crosstrack_term", "saturated")

    def reset(self, context) -> None:
        super().reset(context)
        self._heading_term = 0.0
        self._crosstrack_term = 0.0
        self._saturated = 0.0

    def compute(self, m: Measurement) -> float:
        p = self.params
        limit = self.context.vehicle.max_steer_angle
        heading_term = -m.heading_error_front
        crosstrack_term = -math.atan(p.k * m.lateral_error_front / (p.softening_speed + abs(m.vx)))
        delta = heading_term + crosstrack_term
        if p.yaw_rate_gain > 0.0:
            delta -= p.yaw_rate_gain * (m.yaw_rate - m.vx * m.curvature)
        self._heading_term = heading_term
        self._crosstrack_term = crosstrack_term
        delta, side = clip_steer(delta, limit)
        self._saturated = abs(side)
        return delta

    def diagnostics(self) -> tuple[float, ...]:
        return (self._heading_term, self._crosstrack_term, self._saturated)
