"""CommonRoad's multi-body vehicle model as an external plant (``--plant commonroad-mb``).

Source: M. Althoff, G. Würsching, *CommonRoad: Vehicle Models* (2020), section 6
(the multi-body model after the US DOT vehicle dynamics), implemented by PyPI
``commonroad-vehicle-models`` 3.0.2 (``vehiclemodels.vehicle_dynamics_mb``):
29 states (sprung mass in roll, pitch and heave, two unsprung axles in roll and
heave, four wheel spins, compliant pin joints), pure-Python right-hand side
``f(x, u, p)`` with inputs steering velocity and longitudinal acceleration.

How it runs here (:mod:`pathfollow.sim.external`): our steering actuator (eq. 14)
sets the road-wheel angle, written into CommonRoad's steering state before every
evaluation with zero steering velocity; our PI speed loop's acceleration command
is CommonRoad's second input (its own ``acceleration_constraints`` still apply);
RK4 at ``plant_dt``.

Parameter sets: ``commonroad-mb`` adapts the run's vehicle and tyre
(:func:`adapt_vehicle`, mapping in docs/commonroad.md); ``commonroad-mb-vehicle1``
to ``-vehicle3`` are CommonRoad's own sets (Ford Escort, BMW 320i, VW Vanagon)
unchanged. :func:`dual_track_equivalent` maps one of them onto our parameter
objects, for the cross-validation against ``dual-track``.

Guards (a ``plant-limit`` status, never a traceback): the model divides by the
wheel-centre speed (slip ratio ``1 - R*omega/u_w``, slip angle ``atan(v/u)``),
so it is singular at standstill (``standstill``: forward speed or a wheel-centre
speed under MIN_SPEED); its tyre load is a spring with no lift-off, so beyond
about 0.95 mu*g the inner front wheel's load goes negative (``wheel-lift``) and
the wheel, driven and unloaded, spins up (``wheel-spin``: |slip ratio| above
MAX_SLIP_RATIO). A ZeroDivisionError raised inside it is reported the same way.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from pathfollow.errors import ValidationError
from pathfollow.models.external import ExternalModel, ExternalPlant, PlantLimit
from pathfollow.params.vehicle import VehicleParams

MIN_SPEED = 1.0  # m/s; the model switches to kinematics below 0.1 m/s and divides by wheel speeds near it
MAX_SLIP_RATIO = 1.0  # a wheel turning at twice (or at zero) its road speed has left any tyre's range
BASE_VEHICLE = 1  # CommonRoad set whose suspension, roll and compliance data the adaptation keeps
COMMONROAD_GRAVITY = 9.81  # m/s^2, hard-coded in vehicle_dynamics_mb
STATE_NAMES = (
    "x", "y", "steer", "vx", "yaw", "yaw_rate", "roll", "roll_rate", "pitch", "pitch_rate", "vy", "z", "vz",
    "roll_front", "roll_rate_front", "vy_front", "z_front", "vz_front",
    "roll_rear", "roll_rate_rear", "vy_rear", "z_rear", "vz_rear",
    "omega_fl", "omega_fr", "omega_rl", "omega_rr", "delta_y_front", "delta_y_rear",
)
_I = {name: i for i, name in enumerate(STATE_NAMES)}
# tyre-model shifts and asymmetries that a symmetric, camber-free tyre (ours) does not have
_ZEROED_TIRE_TERMS = ("p_hx1", "p_vx1", "p_dx3", "p_hy1", "p_hy3", "p_vy1", "p_vy3", "p_dy3", "r_hx1", "r_hy1", "r_vy1", "r_vy3")


def commonroad_parameters(vehicle_id: int):
    """CommonRoad's own parameter set ``vehicle_id`` (1: Ford Escort, 2: BMW 320i, 3: VW Vanagon)."""
    from vehiclemodels.vehicle_parameters import setup_vehicle_parameters

    if vehicle_id not in (1, 2, 3):
        raise ValidationError("commonroad vehicle", vehicle_id, "must be 1, 2 or 3 (4 is a truck with a trailer)")
    return setup_vehicle_parameters(vehicle_id=vehicle_id)


def adapt_vehicle(vehicle: VehicleParams, tire, friction: float | None = None):
    """CommonRoad MB parameters for our ``vehicle`` and ``tire``; what we lack is kept from vehicle 1.

    Ours -> CommonRoad: mass m; unsprung masses m_uf = m_ur = 2*unsprung_mass_per_wheel
    and sprung mass m_s = m - m_uf - m_ur; a, b from the sprung mass's CG such that the
    static axle loads are ours; I_z = yaw_inertia; tracks T_f, T_r; h_cg = cg_height and
    h_s from it; R_w, I_y_w; brake and drive splits T_sb, T_se; the tyre's pure-slip
    shape, curvature, peak (times mu) and slip stiffness. Kept: suspension, roll, pitch,
    compliance, tyre-spring data and the combined-slip coefficients (ours has none).
    """
    mu = vehicle.friction if friction is None else friction
    p = copy.deepcopy(commonroad_parameters(BASE_VEHICLE))
    m = vehicle.mass
    m_axle = 2.0 * vehicle.unsprung_mass_per_wheel
    m_s = m - 2.0 * m_axle
    if m_s <= 0.2 * m:
        raise ValidationError("vehicle.unsprung_mass_per_wheel", vehicle.unsprung_mass_per_wheel, "leaves too little sprung mass for commonroad-mb")
    wheelbase = vehicle.wheelbase
    p.m, p.m_s, p.m_uf, p.m_ur = m, m_s, m_axle, m_axle
    # sprung CG such that m_s*g*b/L + m_uf*g (CommonRoad's static front load) is ours
    p.a = (m * vehicle.cg_to_front_axle - m_axle * wheelbase) / m_s
    p.b = wheelbase - p.a
    p.I_z = vehicle.yaw_inertia
    p.T_f, p.T_r = vehicle.track_front, vehicle.track_rear
    p.h_cg = vehicle.cg_height
    p.h_s = (m * vehicle.cg_height - 2.0 * m_axle * vehicle.wheel_radius) / m_s
    p.R_w, p.I_y_w = vehicle.wheel_radius, vehicle.wheel_inertia
    p.T_sb, p.T_se = vehicle.front_brake_share, vehicle.front_drive_share
    p.l, p.w = vehicle.length, vehicle.width
    p.steering.max, p.steering.min = vehicle.max_steer_angle, -vehicle.max_steer_angle
    p.steering.v_max, p.steering.v_min = vehicle.max_steer_rate, -vehicle.max_steer_rate
    p.tire = adapt_tire(p.tire, tire, mu, vehicle)
    return p


def adapt_tire(base, tire, mu: float, vehicle: VehicleParams):
    """CommonRoad tyre coefficients carrying our tyre's pure-slip curves at the car's static loads.

    CommonRoad's slip stiffnesses are linear in load (K_y = p_ky1*Fz); ours saturate
    (MF 5.2 pKy1, pKy2): p_ky1 is the mean of K_y/Fz over the front and rear static
    wheel loads. Peaks D = p_d*Fz carry mu (CommonRoad has no road friction) and
    take ours at the mean static load.
    """
    t = copy.deepcopy(base)
    front, rear = (0.5 * load for load in vehicle.static_axle_loads())
    loads = (front, rear)
    t.p_ky1 = -sum(tire.cornering_stiffness_at(fz) / fz for fz in loads) / 2.0  # CommonRoad: negative
    fz_mean = 0.5 * (front + rear)
    dfz = (fz_mean - tire.nominal_load) / tire.nominal_load
    t.p_cy1 = tire.lateral_shape_factor
    t.p_dy1 = mu * (tire.lateral_peak_friction + tire.lateral_peak_friction_load_sensitivity * dfz)
    t.p_ey1 = tire.lateral_curvature + tire.lateral_curvature_load_sensitivity * dfz
    t.p_cx1 = tire.longitudinal_shape_factor
    t.p_dx1 = mu * (tire.longitudinal_peak_friction + tire.longitudinal_peak_friction_load_sensitivity * dfz)
    t.p_ex1 = tire.longitudinal_curvature + tire.longitudinal_curvature_load_sensitivity * dfz
    t.p_kx1 = tire.slip_stiffness_factor * math.exp(tire.slip_stiffness_load_exponent * dfz)
    for name in _ZEROED_TIRE_TERMS:
        setattr(t, name, 0.0)
    return t


def dual_track_equivalent(vehicle_id: int = BASE_VEHICLE):
    """(VehicleParams, TireParams) of CommonRoad's set ``vehicle_id`` for our ``dual-track``.

    Same mass, yaw inertia, axle distances (CommonRoad's a, b: the sprung mass's),
    tracks, CG height, wheel radius and inertia, brake/drive split; the tyre's
    pure-slip coefficients (camber-free: CommonRoad's shifts are not carried),
    K_y linear in load as CommonRoad's (pKy2 = 50: within 4e-4 of linear at the
    nominal load) and short relaxation lengths (CommonRoad has none). No drag,
    no rolling resistance (CommonRoad has neither); friction 1 (in the peaks).
    """
    from pathfollow.params.tyres import fit_tire

    p = commonroad_parameters(vehicle_id)
    c = p.tire
    fz0 = 0.25 * p.m * COMMONROAD_GRAVITY
    tire = fit_tire(
        f"commonroad-{vehicle_id}", "ADAMS (CommonRoad)", -c.p_ky1 * fz0, c.p_dy1 * fz0, fz0,
        lateral_shape_factor=c.p_cy1, lateral_curvature=c.p_ey1, cornering_stiffness_load_factor=50.0,
        lateral_peak_friction_load_sensitivity=0.0, longitudinal_shape_factor=c.p_cx1, longitudinal_curvature=c.p_ex1,
        longitudinal_peak_ratio=c.p_dx1 / c.p_dy1, longitudinal_peak_friction_load_sensitivity=0.0,
        slip_stiffness_factor=c.p_kx1, slip_stiffness_load_exponent=0.0,
        relaxation_length_longitudinal=0.1, relaxation_length_lateral=0.1,
    )
    front_load = p.m * COMMONROAD_GRAVITY * p.b / (p.a + p.b)
    vehicle = VehicleParams(
        mass=p.m, yaw_inertia=p.I_z, cg_to_front_axle=p.a, cg_to_rear_axle=p.b,
        cornering_stiffness_front=-c.p_ky1 * front_load, cornering_stiffness_rear=-c.p_ky1 * (p.m * COMMONROAD_GRAVITY - front_load),
        friction=1.0, track_front=p.T_f, track_rear=p.T_r, cg_height=p.h_cg, wheel_radius=p.R_w, wheel_inertia=p.I_y_w,
        unsprung_mass_per_wheel=0.5 * p.m_uf, drag_area=0.0, rolling_resistance=0.0, front_drive_share=p.T_se,
        front_brake_share=p.T_sb, width=p.w, length=p.l, front_overhang=min(0.9, 0.5 * (p.l - p.a - p.b)),
    )
    return vehicle, tire


class CommonRoadMBPlant(ExternalPlant):
    """One run of CommonRoad's MB model with parameters ``params`` (a CommonRoad VehicleParameters)."""

    drive_input = "acceleration"

    def __init__(self, params) -> None:
        from vehiclemodels.init_mb import init_mb
        from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

        self.params = params
        self._f = vehicle_dynamics_mb
        self._init = init_mb

    def derivative(self, t, x, steer, accel):
        state = x.tolist()  # vehicle_dynamics_mb writes into its state argument (negative wheel spins)
        state[2] = steer  # the applied road-wheel angle, ours; its rate input is then zero
        return self._f(state, [0.0, accel], self.params)

    def forward_speed(self, state) -> float:
        return float(state[3])

    def start(self, x, y, yaw, speed):
        if speed < MIN_SPEED:
            raise PlantLimit("standstill", f"commonroad-mb cannot start at {speed:.2f} m/s (< {MIN_SPEED} m/s: it divides by the wheel speeds)")
        return np.array(self._init([x, y, 0.0, speed, yaw, 0.0, 0.0], self.params), dtype=float)

    def outputs(self, t, state, steer, accel):
        f = self.derivative(t, state, steer, accel)
        vx, vy, r = state[3], state[10], state[5]
        beta = math.atan2(vy, max(vx, 0.1))
        return (state[0], state[1], state[4], vx, vy, r, beta, f[10] + vx * r, f[3] - vy * r)

    def check(self, t, state) -> None:
        p = self.params
        vx, r, vy = state[3], state[5], state[10]
        if vx < MIN_SPEED:
            raise PlantLimit("standstill", f"forward speed {vx:.2f} m/s < {MIN_SPEED} m/s, where commonroad-mb divides by the wheel speeds")
        loads = _wheel_loads(state, p)
        ay_g = abs(vx * r) / COMMONROAD_GRAVITY
        for name, fz in zip(("front left", "front right", "rear left", "rear right"), loads):
            if fz <= 0.0:
                raise PlantLimit("wheel-lift", f"{name} wheel unloaded (Fz = {fz:.0f} N) at V*r = {ay_g:.2f} g; commonroad-mb has no lift-off")
        cos_d, sin_d = math.cos(state[2]), math.sin(state[2])
        speeds = (
            (vx + 0.5 * p.T_f * r) * cos_d + (vy + p.a * r) * sin_d,
            (vx - 0.5 * p.T_f * r) * cos_d + (vy + p.a * r) * sin_d,
            vx + 0.5 * p.T_r * r,
            vx - 0.5 * p.T_r * r,
        )
        for k, u_w in enumerate(speeds):
            if u_w < MIN_SPEED:
                raise PlantLimit("standstill", f"wheel-centre speed {u_w:.2f} m/s < {MIN_SPEED} m/s (the slip ratio divides by it)")
            slip = 1.0 - p.R_w * state[23 + k] / u_w
            if abs(slip) > MAX_SLIP_RATIO:
                raise PlantLimit("wheel-spin", f"wheel {k + 1} slip ratio {slip:.2f} at V*r = {ay_g:.2f} g (an unloaded wheel spun up or locked)")


def _wheel_loads(state, p) -> tuple[float, float, float, float]:
    """The tyre-spring loads of vehicle_dynamics_mb (front left, front right, rear left, rear right)."""
    cf, sf = math.cos(state[13]), math.sin(state[13])
    cr, sr = math.cos(state[18]), math.sin(state[18])
    zf, zr = state[16] + p.R_w * (cf - 1.0), state[21] + p.R_w * (cr - 1.0)
    return ((zf - 0.5 * p.T_f * sf) * p.K_zt, (zf + 0.5 * p.T_f * sf) * p.K_zt, (zr - 0.5 * p.T_r * sr) * p.K_zt, (zr + 0.5 * p.T_r * sr) * p.K_zt)


def _build_adapted(setup) -> CommonRoadMBPlant:
    if setup.tire_rear is not None:
        raise ValidationError("tire", setup.tire_rear.name, "commonroad-mb has one tyre for all four wheels; give no separate rear tyre")
    return CommonRoadMBPlant(adapt_vehicle(setup.vehicle, setup.resolved_tire()))


def _builder(vehicle_id: int):
    def build(setup) -> CommonRoadMBPlant:
        return CommonRoadMBPlant(commonroad_parameters(vehicle_id))

    return build


_DESCRIPTION = "CommonRoad multi-body model (vehiclemodels 3.0.2, pure Python, ~50x the dual-track's cost)"
MODELS = {
    "commonroad-mb": ExternalModel("commonroad-mb", _DESCRIPTION + ", adapted to the run's vehicle and tyre", STATE_NAMES, _build_adapted),
}
for _id, _car in ((1, "Ford Escort"), (2, "BMW 320i"), (3, "VW Vanagon")):
    MODELS[f"commonroad-mb-vehicle{_id}"] = ExternalModel(f"commonroad-mb-vehicle{_id}", f"{_DESCRIPTION}, CommonRoad's vehicle {_id} ({_car})", STATE_NAMES, _builder(_id), uses_tire=False)
