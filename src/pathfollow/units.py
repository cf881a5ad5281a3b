"""Unit conversions used at the edges (config, CLI, plots). Inside: SI and radians."""

from __future__ import annotations

import math

GRAVITY = 9.80665  # m/s^2, standard gravity
AIR_DENSITY = 1.204  # kg/m^3 at 20 degC, sea level

_KMH = 1.0 / 3.6


def kmh_to_ms(v_kmh: float) -> float:
    return v_kmh * _KMH


def ms_to_kmh(v_ms: float) -> float:
    return v_ms * 3.6


def deg_to_rad(angle_deg: float) -> float:
    return angle_deg * (math.pi / 180.0)


def rad_to_deg(angle_rad: float) -> float:
    return angle_rad * (180.0 / math.pi)
