"""Vehicle parameters (SI units) and the ``c-class`` preset.

Table I of the paper gives m, mu, Cf, Cr, lf, lr and Iz. The remaining values,
which a dual-track plant needs and the paper does not give, are realistic for a
C-segment hatchback; their sources are listed in docs/paper-notes.md.
"""

from __future__ import annotations

import dataclasses
import math

from pathfollow.errors import ValidationError, unknown_name
from pathfollow.params import limits as L
from pathfollow.params.base import Params, in_range, non_negative, param, plausible, positive

_DEG = math.pi / 180.0


@dataclasses.dataclass(frozen=True)
class VehicleParams(Params):
    kind = "vehicle"

    # --- Table I (design model) ---
    mass: float = param(1270.0, "kg", "total vehicle mass", plausible(*L.MASS_RANGE, "kg", L.MASS_REASON, L.mass_mixup))
    yaw_inertia: float = param(1536.7, "kg m^2", "yaw moment of inertia about the CG", positive)
    cg_to_front_axle: float = param(1.015, "m", "distance CG to front axle (lf)", plausible(0.0, 10.0, "m", L.LENGTH_REASON, L.metres_mixup, low_open=True))
    cg_to_rear_axle: float = param(1.895, "m", "distance CG to rear axle (lr)", plausible(0.0, 10.0, "m", L.LENGTH_REASON, L.metres_mixup, low_open=True))
    cornering_stiffness_front: float = param(25750.0, "N/rad", "front axle cornering stiffness (Cf, design model)", positive)
    cornering_stiffness_rear: float = param(34950.0, "N/rad", "rear axle cornering stiffness (Cr, design model)", positive)
    friction: float = param(0.85, "-", "road friction coefficient mu", in_range(0.0, 1.5, low_open=True))
    # --- beyond Table I (dual-track plant) ---
    track_front: float = param(1.549, "m", "front track width", positive)
    track_rear: float = param(1.520, "m", "rear track width", positive)
    cg_height: float = param(0.55, "m", "CG height above ground", positive)
    wheel_radius: float = param(0.316, "m", "effective rolling radius", plausible(0.1, 1.5, "m", "a road wheel's rolling radius", L.metres_mixup))
    wheel_inertia: float = param(1.1, "kg m^2", "spin inertia of one wheel with tyre, hub and brake disc", positive)
    unsprung_mass_per_wheel: float = param(38.0, "kg", "unsprung mass at each corner", non_negative)
    drag_area: float = param(0.66, "m^2", "aerodynamic drag coefficient times frontal area (Cd*A = 0.30*2.2)", non_negative)
    rolling_resistance: float = param(0.012, "-", "rolling resistance coefficient", non_negative)
    front_drive_share: float = param(1.0, "-", "share of drive torque on the front axle (1 = front-wheel drive)", in_range(0.0, 1.0))
    front_brake_share: float = param(0.7, "-", "share of brake torque on the front axle", in_range(0.0, 1.0))
    max_drive_torque: float = param(3200.0, "N m", "largest total drive torque at the wheels", positive)
    max_brake_torque: float = param(8000.0, "N m", "largest total brake torque at the wheels", positive)
    width: float = param(1.80, "m", "overall body width b (ISO 3888 lane widths)", positive)
    length: float = param(4.26, "m", "overall body length", positive)
    front_overhang: float = param(0.90, "m", "front bumper ahead of the front axle", non_negative)
    # --- steering (eq. 14) ---
    max_steer_angle: float = param(20.0 * _DEG, "rad", "road-wheel steer angle limit (eq. 14)",
                                   plausible(0.0, L.MAX_STEER_ANGLE, "rad", "below 90 deg", L.angle_mixup, low_open=True, high_open=True))
    max_steer_rate: float = param(25.0 * _DEG, "rad/s", "road-wheel steer rate limit (eq. 14)",
                                  plausible(0.0, L.MAX_STEER_RATE, "rad/s", "1000 deg/s at most: the no-rate-limit reading", L.rate_mixup, low_open=True))
    steering_time_constant: float = param(0.0, "s", "first-order steering actuator lag (0 = none, as eq. 14 alone; 0.03 s is typical of an electric power-steering position loop)",
                                          plausible(0.0, L.LAG_MAX, "s", L.LAG_REASON, L.seconds_mixup))

    def validate(self) -> None:
        if self.max_steer_angle >= math.pi / 2:
            raise ValidationError("vehicle.max_steer_angle", self.max_steer_angle, "must be < pi/2 rad")
        if self.track_front >= self.width + 0.2 or self.track_rear >= self.width + 0.2:
            raise ValidationError("vehicle.track_front", self.track_front, "track must not exceed the body width")
        if self.cg_height >= 0.5 * min(self.track_front, self.track_rear) * 2.0:
            raise ValidationError("vehicle.cg_height", self.cg_height, "must be below the track width (the car would roll over at rest)")

    @property
    def wheelbase(self) -> float:
        return self.cg_to_front_axle + self.cg_to_rear_axle

    @property
    def rear_overhang(self) -> float:
        return max(self.length - self.front_overhang - self.wheelbase, 0.0)

    def static_axle_loads(self, gravity: float = 9.80665) -> tuple[float, float]:
        """Static front and rear axle loads in N."""
        w = self.mass * gravity
        return w * self.cg_to_rear_axle / self.wheelbase, w * self.cg_to_front_axle / self.wheelbase


C_CLASS = VehicleParams()

PRESETS: dict[str, VehicleParams] = {"c-class": C_CLASS}


def vehicle_preset(name: str) -> VehicleParams:
    try:
        return PRESETS[name]
    except KeyError:
        raise unknown_name("vehicle", name, "preset", PRESETS, sort=True) from None
