"""``sta-rate``: super-twisting on the steer rate, eq. 14 inside the design.

Every closed-loop case runs with eq. 14 on (25 deg/s, 20 deg), the observer's
sideslip (``sto``, ``use_true_beta`` false) and, unless the case says the design
model, the dual-track plant. Every trace is checked for the contract of the
controller: the command is within +-max_steer_angle and within
max_steer_rate*T of the applied steer at the sample, so the actuator never
clips it (``steer_cmd`` vs ``steer``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathfollow.controllers.registry import make_controller
from pathfollow.controllers.sta_rate.law import implicit_twist
from pathfollow.experiments.case import Case, run_case
from pathfollow.params.vehicle import C_CLASS
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim.config import SimConfig
from pathfollow.testing.measurements import context, measurement

DT = 0.01
RATE = C_CLASS.max_steer_rate
ANGLE = C_CLASS.max_steer_angle
KMH = 1 / 3.6


def assert_within_eq14(result):
    cmd, steer = result["steer_cmd"], result["steer"]
    assert np.all(np.abs(cmd) <= ANGLE + 1e-12)
    assert np.max(np.abs(cmd - steer)) <= RATE * DT * (1 + 1e-9) + 1e-12


def run(scenario, *, tire="A", mass=1270.0, plant="dual-track", params=None, sim=SimConfig(), vehicle=None, gains=None):
    veh = vehicle if vehicle is not None else C_CLASS.replace(mass=mass)
    case = Case(scenario=scenario, scenario_params=params or {}, controller="sta-rate", gains=gains or {}, plant=plant, vehicle=veh, tire=tire, sim=sim)
    assert case.observer == "sto" and not case.sim.use_true_beta
    out = run_case(case)
    assert_within_eq14(out.result)
    return out


# ----------------------------------------------------------------- the law, by hand
def _ctx(kappa=0.0, speed=20.0):
    path = ReferencePath.from_curvature(np.array([0.0, 500.0]), np.array([kappa, kappa]), speed)
    return context(path, control_dt=DT)


def _m(**kw):
    return measurement(**{"vx": 20.0, "s": 100.0, "s_front": 101.0, "speed_ref": 20.0, **kw})


def test_implicit_twist_branches_by_hand():
    # outside the band: r^2 + H k1 r = |sigma - H w| - H T k2
    h, t, k1, k2 = 0.03, 0.01, 3.0, 2.0
    v, w = implicit_twist(0.3, 0.0, k1, k2, h, t)
    r = 0.5 * (-h * k1 + math.sqrt((h * k1) ** 2 + 4 * (0.3 - h * t * k2)))
    assert w == pytest.approx(t * k2)
    assert v == pytest.approx(-k1 * r - t * k2, rel=1e-12)
    # the prediction it solved: x = sigma + H v = r^2
    assert 0.3 + h * v == pytest.approx(r * r, rel=1e-9)
    # inside the band: deadbeat, v = -sigma/H, integral moves by (sigma - H w)/H
    v, w = implicit_twist(1e-4, 0.0, k1, k2, h, t)
    assert v == pytest.approx(-1e-4 / h)
    assert w == pytest.approx(1e-4 / h)
    v, w = implicit_twist(-0.5, 0.1, k1, k2, h, t)
    assert v > 0 and w == pytest.approx(0.1 - t * k2)


def test_law_against_hand_computed_command():
    """Car 0.1 m left of a straight path, at rest in yaw: steer right by T*u."""
    ctl = make_controller("sta-rate")
    ctl.reset(_ctx())
    p = ctl.params
    cmd = ctl.compute(_m(lateral_error=0.1))
    s = p.lam * 0.1
    sigma = p.c * s
    g_nom = 0.85 * 25750.0 / 1270.0
    g = g_nom * 400.0 / (400.0 + g_nom * C_CLASS.wheelbase)
    h = DT * p.gain_ratio_max
    r = 0.5 * (-h * p.k1 + math.sqrt((h * p.k1) ** 2 + 4 * (sigma - h * DT * p.k2)))
    twist = -p.k1 * r - DT * p.k2
    phi = 0.0  # e_ddot = s_dot = 0, design model at rest
    u = (-phi + twist) / g
    assert abs(u) < RATE
    assert cmd == pytest.approx(DT * u, rel=1e-12)
    d = dict(zip(ctl.diagnostic_names, ctl.diagnostics()))
    assert d["sigma"] == pytest.approx(sigma) and d["sliding_variable"] == pytest.approx(s)
    assert d["saturated"] == 0.0 and d["feedforward"] == 0.0
    assert d["integral_term"] == pytest.approx(-DT * p.k2 / g)


def test_law_uses_design_model_drift_and_ay():
    """phi = V*(a11*beta_dot + a12*r_dot + r_dot) + lambda*e_ddot + c*s_dot, eq. 1 by hand (the drift weighted by the
    law's fade and the low-speed factor V^4/(V^4 + (g*L)^2), paper-notes 5.16)."""
    ctl = make_controller("sta-rate", {"k1": 0.0, "k2": 0.0})
    ctl.reset(_ctx())
    p = ctl.params
    beta, r, delta, ay, e_dot, v = 0.01, 0.05, 0.02, 0.8, 0.1, 20.0
    cmd = ctl.compute(_m(beta=beta, yaw_rate=r, steer=delta, ay=ay, lateral_error_rate=e_dot))
    m_, iz, lf, lr = 1270.0, 1536.7, 1.015, 1.895
    kf, kr = 0.85 * 25750.0, 0.85 * 34950.0
    a11 = -(kf + kr) / (m_ * v)
    a12 = -1.0 - (lf * kf - lr * kr) / (m_ * v * v)
    a21 = -(lf * kf - lr * kr) / iz
    a22 = -(lf * lf * kf + lr * lr * kr) / (iz * v)
    bd = a11 * beta + a12 * r + kf / (m_ * v) * delta
    rd = a21 * beta + a22 * r + lf * kf / iz * delta
    e_ddot = ay
    s_dot = e_ddot + p.lam * e_dot
    g_nom = kf / m_
    fade = v * v / (v * v + g_nom * (lf + lr))  # kinematic blend below sqrt(g L)
    g = g_nom * fade
    low = v**4 / (v**4 + (g_nom * (lf + lr)) ** 2)  # low_speed_drift: the drift faded out of the command below sqrt(g L)
    phi = fade * low * v * (a11 * bd + a12 * rd + rd) + p.lam * e_ddot + p.c * s_dot
    u = min(max(-phi / g, -RATE), RATE)
    assert cmd == pytest.approx(delta + DT * u, rel=1e-9)


def test_saturates_at_rate_and_angle_limits_with_anti_windup():
    ctl = make_controller("sta-rate")
    ctl.reset(_ctx())
    cmd = ctl.compute(_m(lateral_error=1.5, lateral_error_rate=1.0))
    assert cmd == pytest.approx(-RATE * DT)
    d = dict(zip(ctl.diagnostic_names, ctl.diagnostics()))
    assert d["saturated"] == -1.0 and d["steer_rate"] == pytest.approx(-RATE)
    # the integral does not wind deeper into saturation
    assert d["integral_term"] == 0.0
    # at the angle limit the command cannot leave it, whatever the error
    cmd = ctl.compute(_m(t=DT, lateral_error=1.5, steer=-ANGLE + 0.001))  # (a sample with the same t is a held one)
    assert cmd == pytest.approx(-ANGLE)


def test_feedforward_is_eq8_rate_ahead_on_the_path():
    """On a clothoid the feed-forward is V * d(delta_ref)/ds of eq. 8 at s + V*preview."""
    speed = 20.0
    path = ReferencePath.from_curvature(np.array([0.0, 100.0, 300.0]), np.array([0.0, 0.0, 0.01]), speed)
    ctl = make_controller("sta-rate")
    ctl.reset(context(path, control_dt=DT))
    ctl.compute(_m(s=150.0, vx=speed))
    ff = dict(zip(ctl.diagnostic_names, ctl.diagnostics()))["feedforward"]
    v = C_CLASS  # eq. 8 written out: delta_ref = L*rho + m*V^2*(lr*Cr - lf*Cf)/(mu*Cf*Cr*L)*rho
    k_us = v.mass * (v.cg_to_rear_axle * v.cornering_stiffness_rear - v.cg_to_front_axle * v.cornering_stiffness_front) / (
        v.friction * v.cornering_stiffness_front * v.cornering_stiffness_rear * v.wheelbase)
    slope = (C_CLASS.wheelbase + k_us * speed**2) * 0.01 / 200.0
    assert ff == pytest.approx(speed * slope, rel=1e-6)
    ctl.compute(_m(s=80.0, vx=speed))  # 80 + 20*0.2 = 84 m: still straight
    assert dict(zip(ctl.diagnostic_names, ctl.diagnostics()))["feedforward"] == pytest.approx(0.0, abs=1e-12)


def test_parameters_validated_and_sweepable():
    from pathfollow.errors import ValidationError

    ctl = make_controller("sta-rate", {"k1": "4.0", "c": 3.0})
    assert ctl.params.k1 == 4.0 and ctl.params.c == 3.0
    with pytest.raises(ValidationError, match="gain_ratio_max"):
        make_controller("sta-rate", {"gain_ratio_min": 2.0, "gain_ratio_max": 1.5})
    with pytest.raises(ValidationError, match="k1"):
        make_controller("sta-rate", {"k1": -1.0})
    case = Case(scenario="straight", controller="sta-rate").with_value("controller.k2", 3.0)
    assert case.gains == {"k2": 3.0}


# ----------------------------------------------------------------- closed loop
@pytest.mark.slow
@pytest.mark.parametrize("tire", ["A", "B"])
@pytest.mark.parametrize("mass", [1270.0, 1470.0, 1670.0])
def test_handling_course(tire, mass):
    out = run("handling", tire=tire, mass=mass)
    assert out.metrics["status"] == "completed", out.metrics["message"]
    assert out.metrics["max_abs_lateral_error_m"] < 0.3


@pytest.mark.parametrize("tire", ["A", "B"])
@pytest.mark.parametrize("mass", [1270.0, 1470.0, 1670.0])
def test_dlc_120_robustness_plants(tire, mass):
    out = run("dlc-120", tire=tire, mass=mass)
    assert out.metrics["status"] == "completed", out.metrics["message"]
    assert out.metrics["max_abs_lateral_error_m"] < 0.5


@pytest.mark.parametrize("scenario,params,max_e", [
    ("iso3888-1", {"speed_kmh": 80.0}, 0.3),
    ("slalom", {}, 0.3),
    ("circle", {}, 0.3),
    ("curvy", {}, 0.1),
])
def test_library_scenarios(scenario, params, max_e):
    out = run(scenario, params=params)
    assert out.metrics["status"] == "completed", out.metrics["message"]
    assert out.metrics["max_abs_lateral_error_m"] < max_e


def test_standing_start():
    """From 0 km/h on a 36 km/h path with a left bend (as tests/reliability/test_low_speed.py)."""
    path = ReferencePath.from_curvature([0.0, 15.0, 45.0, 60.0], [0.0, 0.01, 0.01, 0.0], 10.0)
    from pathfollow.sim.simulator import PlantSetup, simulate
    from pathfollow.observers.sideslip import make_observer
    from pathfollow.params.tyres import tire_preset

    r = simulate(path, make_controller("sta-rate"), PlantSetup("dual-track", C_CLASS, tire_preset("A")), SimConfig(initial_speed=0.0), observer=make_observer("sto"))
    assert r.status == "completed", r.message
    assert_within_eq14(r)
    assert np.max(np.abs(r["lateral_error"])) < 0.2


def test_low_friction_course():
    """mu = 0.5 road (plant only: the controller keeps its 0.85 design model), lane change sized for mu = 0.5."""
    out = run("dlc-120", params={"friction": 0.5, "speed_kmh": 80.0}, vehicle=C_CLASS.replace(friction=0.5))
    assert out.metrics["status"] == "completed", out.metrics["message"]
    assert out.metrics["max_abs_ay_mps2"] < 0.5 * 9.81
    assert out.metrics["max_abs_lateral_error_m"] < 0.5


def _settle_case(plant, radius, speed_kmh, offset, heading_deg):
    length = speed_kmh * KMH * 8.0 + 50.0
    if radius is None:
        scenario, params = "straight", {"length_m": length, "speed_kmh": speed_kmh}
    else:
        scenario, params = "circle", {"radius_m": radius, "speed_kmh": speed_kmh, "laps": 2}
    sim = SimConfig(initial_offset=offset, initial_heading=math.radians(heading_deg), duration=7.0)
    out = run(scenario, plant=plant, params=params, sim=sim)
    assert out.metrics["status"] == "completed", out.metrics["message"]
    t, e = out.result["t"], out.result["lateral_error"]
    assert np.max(np.abs(e[t >= 5.0])) < 0.05, (plant, radius, speed_kmh, offset, heading_deg, float(np.max(np.abs(e[t >= 5.0]))))


# the maps' two grids: offset alone (heading 0) and heading error alone (offset 0); both at
# once (1 m and 5 deg away at 120 km/h) reaches the 2 m off-path limit in 0.37 s whatever the steer
INITIAL = [(1.0, 0.0), (-1.0, 0.0), (0.5, 0.0), (0.0, 5.0), (0.0, -5.0), (0.0, 2.5)]


@pytest.mark.parametrize("speed_kmh", [30.0, 75.0, 120.0])
@pytest.mark.parametrize("offset,heading_deg", INITIAL)
def test_settles_on_design_model_straight(speed_kmh, offset, heading_deg):
    _settle_case("linear-single-track", None, speed_kmh, offset, heading_deg)


def _circle_feasible(speed_kmh, heading_deg):
    """The run starts with zero yaw rate and steer: at 100 km/h on 150 m a 5 deg heading error
    outwards leaves 2 m within 0.6 s even with full steer rate from t = 0 (bang-rate bound on
    eq. 1: e(t) = -2.4 t - 2.57 t^2 + 1.25 t^3 reaches -5.4 m), so heading errors are asked up to 65 km/h."""
    return heading_deg == 0.0 or speed_kmh <= 65.0


@pytest.mark.parametrize("speed_kmh,offset,heading_deg", [(v, o, h) for v in (30.0, 65.0, 100.0) for o, h in INITIAL if _circle_feasible(v, h)])
def test_settles_on_design_model_circle(speed_kmh, offset, heading_deg):
    _settle_case("linear-single-track", 150.0, speed_kmh, offset, heading_deg)


def _dual_track_grid():
    # on the 150 m circle: up to 100 km/h (120 km/h needs 0.76 g, beyond the 0.7*mu*g the maps
    # use) and heading errors only where the start is feasible (_circle_feasible)
    for radius in (None, 150.0):
        for v in (30.0, 75.0, 100.0, 120.0):
            for o, h in ((1.0, 0.0), (-1.0, 0.0), (0.0, 5.0), (0.0, -5.0)):
                if radius is None or (v <= 100.0 and _circle_feasible(v, h)):
                    yield radius, v, o, h


@pytest.mark.slow
@pytest.mark.parametrize("radius,speed_kmh,offset,heading_deg", list(_dual_track_grid()))
def test_settles_on_dual_track(radius, speed_kmh, offset, heading_deg):
    _settle_case("dual-track", radius, speed_kmh, offset, heading_deg)


def test_steady_circle_integral_removes_offset():
    """400 m at 60 km/h: the design model mismatch would leave an offset without the integral term."""
    out = run("circle", params={"radius_m": 400.0, "speed_kmh": 60.0}, sim=SimConfig(duration=40.0))
    t, e = out.result["t"], out.result["lateral_error"]
    assert np.max(np.abs(e[t >= 35.0])) < 0.02
    # the integral term carries the mismatch (not zero at the end)
    assert abs(out.result["integral_term"][-1]) > 0.0


def test_default_sensor_noise_fault():
    """The default sensor-noise fault (2 cm, 0.2 deg, 0.1 m/s^2 on a_y, ...): sigma uses the measured a_y."""
    case = Case(scenario="dlc-120", controller="sta-rate", faults=("sensor-noise",))
    out = run_case(case)
    assert out.metrics["status"] == "completed", out.metrics["message"]
    assert_within_eq14(out.result)
    assert out.metrics["max_abs_lateral_error_m"] < 0.5


# ----------------------------------------------------------------- online understeer gradient (option)
ESTIMATE = {"understeer_estimation": True}


def _understeer_closed_form(car):
    """Eq. 8's K = m/L*(lr/(mu Cf) - lf/(mu Cr)) of ``car`` (the linear single-track plant's own)."""
    mu, length = car.friction, car.wheelbase
    return car.mass / length * (car.cg_to_rear_axle / (mu * car.cornering_stiffness_front) - car.cg_to_front_axle / (mu * car.cornering_stiffness_rear))


def test_understeer_estimate_converges_to_the_plant_on_a_steady_circle():
    """Linear single-track plant stiffer than the design (Cf x2, Cr x1.2): K is 0.28 x the design's.
    delta - L*r/V = K*a_y + D*r_dot is exact for eq. 1, so on the steady circle (a_y = 2.8 m/s^2)
    the estimate reaches the closed form; what remains after 20 s is the prior's weight,
    forgotten as exp(-t/memory) (memory 2 s): well below 1e-3."""
    car = C_CLASS.replace(cornering_stiffness_front=2.0 * C_CLASS.cornering_stiffness_front,
                          cornering_stiffness_rear=1.2 * C_CLASS.cornering_stiffness_rear)
    out = run("circle", plant="linear-single-track", vehicle=car, gains=ESTIMATE,
              params={"radius_m": 100.0, "speed_kmh": 60.0, "laps": 2}, sim=SimConfig(duration=20.0))
    assert out.metrics["status"] == "completed", out.metrics["message"]
    k_true = _understeer_closed_form(car)
    assert k_true < 0.3 * _understeer_closed_form(C_CLASS)
    assert out.result["understeer_gradient"][-1] == pytest.approx(k_true, rel=1e-3)


def test_understeer_estimate_on_the_dual_track_plant():
    """Tyre A, 150 m at 60 km/h (a_y = 1.85 m/s^2): docs/paper-notes.md 4 gives the plant's K at the
    static axle loads, 2.43e-3 rad/(m/s^2) (linear tyres). Lateral load transfer and the degressive
    K_y(Fz) can only raise it: the estimate lies in [1, 1.25] x that, a tenth of the design's 2.29e-2."""
    out = run("circle", gains=ESTIMATE, params={"radius_m": 150.0, "speed_kmh": 60.0, "laps": 2}, sim=SimConfig(duration=20.0))
    assert out.metrics["status"] == "completed", out.metrics["message"]
    assert 2.43e-3 <= out.result["understeer_gradient"][-1] <= 1.25 * 2.43e-3


def test_understeer_estimate_stays_at_design_on_a_straight_and_when_off():
    """No excitation (|a_y| under the 1 m/s^2 threshold, default sensor noise 0.1 m/s^2): the design value, exactly."""
    k_design = _understeer_closed_form(C_CLASS)
    case = Case(scenario="straight", scenario_params={"length_m": 600.0, "speed_kmh": 100.0}, controller="sta-rate",
                gains=ESTIMATE, faults=("sensor-noise",))
    out = run_case(case)
    assert out.metrics["status"] == "completed", out.metrics["message"]
    assert np.all(out.result["understeer_gradient"] == pytest.approx(k_design, rel=1e-12))
    off = run("circle", params={"radius_m": 150.0, "speed_kmh": 60.0, "laps": 1}, sim=SimConfig(duration=5.0))
    assert np.all(off.result["understeer_gradient"] == pytest.approx(k_design, rel=1e-12))


def test_feedforward_uses_the_estimated_understeer_gradient():
    """With the estimate, the feed-forward is V * d/ds (L*rho + K_hat*V^2*rho), K_hat the diagnostic."""
    speed = 20.0
    path = ReferencePath.from_curvature(np.array([0.0, 100.0, 300.0]), np.array([0.0, 0.0, 0.01]), speed)
    ctl = make_controller("sta-rate", ESTIMATE)
    ctl.reset(context(path, control_dt=DT))
    for k in range(1500):  # 15 s of a steady turn at a_y = 2 m/s^2, steered as a car with K = 3e-3 would be; the
        # error decays with the 2 s memory once the covariance settles
        ctl.compute(_m(t=DT * k, s=150.0, vx=speed, ay=2.0, yaw_rate=0.1, steer=C_CLASS.wheelbase * 0.1 / speed + 3e-3 * 2.0))
    d = dict(zip(ctl.diagnostic_names, ctl.diagnostics()))
    assert d["understeer_gradient"] == pytest.approx(3e-3, rel=1e-2)
    slope = (C_CLASS.wheelbase + d["understeer_gradient"] * speed**2) * 0.01 / 200.0
    assert d["feedforward"] == pytest.approx(speed * slope, rel=1e-6)


def test_understeer_estimation_flag_is_boolean():
    from pathfollow.errors import ValidationError

    with pytest.raises(ValidationError, match="understeer_estimation"):
        make_controller("sta-rate", {"understeer_estimation": 1.0})


@pytest.mark.parametrize("gains", [{}, {"understeer_estimation": True, "estimator_min_ay": 0.1}, {"filter_time_ay": 0.02, "filter_time_error": 0.05}])
def test_compute_is_the_plain_python_sample_step_bit_for_bit(gains):
    """compute runs sample_step compiled; the same function run by the Python interpreter gives the same bits."""
    from pathfollow.controllers.sta_rate import law as sta_rate

    ctl = make_controller("sta-rate", gains)
    ctl.reset(_ctx(kappa=1 / 150.0))
    state = ctl._state.copy()
    rng = np.random.default_rng(5)
    for k in range(400):
        m = _m(t=DT * k, vx=float(abs(rng.normal(20.0, 10.0))), steer=float(rng.normal(0.0, 0.2)), ay=float(rng.normal(0.0, 3.0)),
               yaw_rate=float(rng.normal(0.0, 0.3)), lateral_error=float(rng.normal(0.0, 0.3)), lateral_error_rate=float(rng.normal(0.0, 0.5)),
               beta=float(rng.normal(0.0, 0.02)), s=float(abs(rng.normal(50.0, 30.0))))
        if k == 100:
            m = m._replace(ay=math.nan)
        cmd = ctl.compute(m)
        py = sta_rate.sample_step(ctl._packed, ctl._ff_slope, ctl._ff_slope_ay, state, m.t, m.vx, m.steer, m.ay, m.yaw_rate,
                                  m.lateral_error_rate, m.lateral_error, m.curvature, m.beta, m.s)
        assert py[0] == cmd and np.array_equal(np.array(py[1:]), np.array(ctl.diagnostics()), equal_nan=True)
        assert np.array_equal(state, ctl._state, equal_nan=True)
    if gains.get("understeer_estimation"):
        assert ctl.diagnostics()[-1] != ctl._k_design  # the estimator moved
    if gains.get("filter_time_ay"):
        base, names = sta_rate.S_MEASUREMENT_FILTER, sta_rate.measurement_filter
        assert state[base + names.STARTED] == 1.0 and state[base + names.AY] != m.ay  # filtering


def test_a_controller_pickled_after_reset_computes_in_a_fresh_process(tmp_path):
    import pickle
    import subprocess
    import sys

    ctl = make_controller("sta-rate")
    ctl.reset(_ctx(kappa=1 / 150.0))
    m = _m(lateral_error=0.2)
    ctl.compute(m)
    (tmp_path / "c.pkl").write_bytes(pickle.dumps((ctl, m)))
    expected = ctl.compute(m)
    code = f"import pickle; c, m = pickle.load(open({str(tmp_path / 'c.pkl')!r}, 'rb')); print(repr(c.compute(m)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert float(out) == expected
