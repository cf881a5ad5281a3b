"""The sliding variable and the equivalent command shared by SMC and STA.

Eq. 16: s = e_dot + lambda*e. Eq. 19 (from s_dot = 0 with eq. 18):

    delta_EQ = (Cf+Cr)/Cf*beta + (lf*Cf - lr*Cr)/(Cf*Vx)*r + m*Vx^2/(mu*Cf)*rho - m*lambda/(mu*Cf)*e_dot

with the nominal (Table I) parameters, taken from
:mod:`pathfollow.models.design_model` (m/(mu*Cf) is the inverse of its steer gain); Vx in the 1/Vx term is floored at
``min_speed`` so the command stays finite at standstill.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

from pathfollow.controllers.base import Measurement
from pathfollow.models import design_model
from pathfollow.params.base import Params, param, positive
from pathfollow.params.vehicle import VehicleParams


@dataclasses.dataclass(frozen=True)
class SlidingSurfaceParams(Params):
    """The parameters of s = e_dot + lambda*e and of delta_EQ that SMC and STA share."""

    kind = "sliding-surface"

    lam: float = param(9.0, "1/s", "sliding-surface slope lambda in s = e_dot + lambda*e (eq. 16)", positive)
    min_speed: float = param(1.0, "m/s", "floor on Vx in the 1/Vx term of the equivalent command", positive)


class EquivalentGains(NamedTuple):
    beta: float  # (Cf+Cr)/Cf
    yaw_rate: float  # (lf*Cf - lr*Cr)/Cf, divided by Vx at run time
    m_over_mu_cf: float  # m/(mu*Cf)


def equivalent_gains(vehicle: VehicleParams) -> EquivalentGains:
    """Eq. 19's coefficients from the design model's (mu cancels in the first two ratios)."""
    c = design_model.coefficients(vehicle)
    cf = c.axle_stiffness_front
    cr = c.axle_stiffness_rear
    return EquivalentGains((cf + cr) / cf, (c.cg_to_front_axle * cf - c.cg_to_rear_axle * cr) / cf, c.mass / cf)


def sliding_and_equivalent(m: Measurement, lam: float, min_speed: float, g: EquivalentGains) -> tuple[float, float]:
    """(s, delta_EQ) of eqs. 16 and 19."""
    return sliding_and_equivalent_of(m.vx, m.lateral_error_rate, m.lateral_error, m.beta, m.yaw_rate, m.curvature, lam, min_speed,
                                     g.beta, g.yaw_rate, g.m_over_mu_cf)


def sliding_and_equivalent_of(vx, e_dot, e, beta, yaw_rate, curvature, lam, min_speed, g_beta, g_yaw_rate, k):
    """:func:`sliding_and_equivalent` on plain floats (``k`` = m/(mu*Cf)): numba compiles it for the
    simulator's compiled loop."""
    v = max(abs(vx), min_speed)
    s = e_dot + lam * e
    eq = g_beta * beta + g_yaw_rate / v * yaw_rate + k * vx * vx * curvature - k * lam * e_dot
    return s, eq


def sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)
