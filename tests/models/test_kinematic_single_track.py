"""The kinematic single-track plant against its closed forms, RK4's order on it, and its doors
(the compiled loop, lockstep, ``pathfollow plants``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathfollow.models import kinematic_single_track as ks
from pathfollow.models.base import OUT_AY, OUT_BETA, OUT_VX, OUT_VY, OUT_YAW_RATE
from pathfollow.models.registry import get_model
from pathfollow.params.vehicle import C_CLASS
from pathfollow.sim.integrators import make_advance_model, make_rk4
from pathfollow.sim.plant import PlantSetup

MODEL = get_model("kinematic-single-track")
P = PlantSetup(model="kinematic-single-track").pack()
LF, LR = C_CLASS.cg_to_front_axle, C_CLASS.cg_to_rear_axle
L = LF + LR


def _advance(x0, steer, speed_target, dt, t_end, integrator="rk4-exact-actuator"):
    """The simulator's own advance (actuator at rest on ``steer``: the angle is held)."""
    x = np.array(x0, dtype=float)
    n = int(round(t_end / dt))
    _, applied, ok = make_advance_model(MODEL, integrator)(0.0, x, steer, steer, speed_target, n, dt, P, 0.5, 1.0, 0.0)
    assert ok and applied == steer
    return x


def test_registered_with_its_layout():
    assert MODEL is ks.MODEL and MODEL.state_names == ("x", "y", "yaw", "vx") and MODEL.tags.kinematic
    assert not MODEL.uses_tire and MODEL.param_index == {}  # no forces: no external-load slots


@pytest.mark.parametrize("steer, v", [(0.1, 10.0), (-0.25, 4.0), (0.4, 20.0)])
def test_constant_steer_and_speed_is_the_closed_form_circle(steer, v):
    x0, y0, yaw0, t_end = 3.0, -1.0, 0.4, 7.0
    x = _advance([x0, y0, yaw0, v], steer, v, 1e-3, t_end)
    r = v * math.tan(steer) / L
    radius = L / math.tan(steer)  # of the rear axle, signed (left turn: centre on the left)
    yaw = yaw0 + r * t_end
    assert x[3] == v
    assert x[2] == pytest.approx(yaw, abs=1e-12)
    # the rear axle on its circle about the centre, the CG lr ahead of it
    rear0 = np.array([x0 - LR * math.cos(yaw0), y0 - LR * math.sin(yaw0)])
    centre = rear0 + radius * np.array([-math.sin(yaw0), math.cos(yaw0)])
    rear = centre + radius * np.array([math.sin(yaw), -math.cos(yaw)])
    cg = rear + LR * np.array([math.cos(yaw), math.sin(yaw)])
    assert np.allclose(x[:2], cg, rtol=0.0, atol=1e-9)
    assert math.hypot(x[0] - centre[0], x[1] - centre[1]) == pytest.approx(math.hypot(radius, LR), abs=1e-9)
    # outputs: the yaw rate v tan(delta)/L; at the CG vy = lr r, beta = atan(lr tan(delta)/L), a_y = v r;
    # at the rear axle (vy - lr r) no sideslip
    out = MODEL.outputs(0.0, x, np.array([steer, v]), P)
    assert out[OUT_YAW_RATE] == pytest.approx(r, rel=1e-14) and out[OUT_VX] == v
    assert out[OUT_VY] == pytest.approx(LR * r, rel=1e-14) and out[OUT_VY] - LR * out[OUT_YAW_RATE] == pytest.approx(0.0, abs=1e-15)
    assert out[OUT_BETA] == pytest.approx(math.atan(LR * math.tan(steer) / L), rel=1e-14)
    assert out[OUT_AY] == pytest.approx(v * r, rel=1e-14)


def test_speed_lag_and_heading_follow_their_closed_forms():
    # v(t) = vt + (v0 - vt) exp(-t/tau); yaw(t) = yaw0 + tan(delta)/L * integral of v
    v0, vt, steer, t_end, tau = 2.0, 12.0, 0.2, 3.0, ks.SPEED_TIME_CONSTANT
    x = _advance([0.0, 0.0, 0.0, v0], steer, vt, 1e-3, t_end)
    decay = math.exp(-t_end / tau)
    assert x[3] == pytest.approx(vt + (v0 - vt) * decay, rel=1e-11)
    travelled = vt * t_end + (v0 - vt) * tau * (1.0 - decay)
    assert x[2] == pytest.approx(math.tan(steer) / L * travelled, rel=1e-11)


def test_rk4_is_fourth_order_against_the_closed_form():
    v0, vt, steer, t_end, tau = 2.0, 12.0, 0.3, 2.0, ks.SPEED_TIME_CONSTANT
    decay = math.exp(-t_end / tau)
    v_exact = vt + (v0 - vt) * decay
    yaw_exact = math.tan(steer) / L * (vt * t_end + (v0 - vt) * tau * (1.0 - decay))
    errors = []
    for dt in (0.1, 0.05, 0.025, 0.0125):
        x = _advance([0.0, 0.0, 0.0, v0], steer, vt, dt, t_end)
        errors.append(max(abs(x[3] - v_exact), abs(x[2] - yaw_exact)))
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(len(errors) - 1)]
    assert all(3.8 < o < 4.2 for o in orders), (errors, orders)


def test_rk4_is_fourth_order_on_the_position():
    # the position has no closed form under a speed transient: a fine RK4 run is the reference
    step = make_rk4(MODEL.derivative)
    x0, u = np.array([0.0, 0.0, 0.3, 3.0]), np.array([0.35, 15.0])

    def run(dt):
        x = x0.copy()
        for k in range(int(round(2.0 / dt))):
            x = step(k * dt, x, u, P, dt)
        return x

    ref = run(1e-4)
    errors = [float(np.max(np.abs(run(dt) - ref))) for dt in (0.08, 0.04, 0.02, 0.01)]
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(len(errors) - 1)]
    assert all(3.7 < o < 4.3 for o in orders), (errors, orders)


def test_steer_limits_are_the_actuators():
    # a command past the angle limit is clipped to it by the simulator's actuator, as on every native plant
    x = np.array([0.0, 0.0, 0.0, 10.0])
    _, applied, ok = make_advance_model(MODEL)(0.0, x, 0.0, 1.0, 10.0, 1000, 1e-3, P, 0.3, 10.0, 0.0)
    assert ok and applied == 0.3


def test_compiled_loop_and_lockstep_repeat_the_python_loop():
    from pathfollow.experiments.case import Case, resolve
    from pathfollow.sim.config import SimConfig
    from pathfollow.sim.lockstep import BatchRun, simulate_batch
    from pathfollow.sim.simulator import simulate

    def runs():
        out = []
        for controller, speed in (("stanley", 60.0), ("sta-rate", 80.0), ("stanley", 100.0)):
            r = resolve(Case(scenario="dlc-120", scenario_params={"speed_kmh": speed}, controller=controller, plant="kinematic-single-track",
                             sim=SimConfig(loop="auto")))
            out.append((r, f"{controller}-{speed:g}"))
        return out

    truth = {}
    for loop in ("python", "compiled"):
        for r, tag in runs():
            res = simulate(r.path, r.controller, r.plant, r.case.sim.replace(loop=loop), observer=r.observer, nominal_vehicle=r.case.nominal_vehicle)
            assert res.status == "completed", (tag, res.message)
            truth.setdefault(tag, []).append(res)
    items = [BatchRun(r.path, r.controller, r.plant, r.case.sim, observer=r.observer, nominal_vehicle=r.case.nominal_vehicle, tag=tag) for r, tag in runs()]
    for item, result in simulate_batch(items, lanes=3):
        truth[item.tag].append(result)
    for tag, results in truth.items():
        first = results[0]
        for other in results[1:]:
            assert other.status == first.status and other.n_samples == first.n_samples, tag
            for name in first.columns:
                if name != "step_time_us":
                    assert np.array_equal(first.columns[name], other.columns[name], equal_nan=True), (tag, name)


def test_listed_by_pathfollow_plants(capsys):
    import json

    from pathfollow.cli import main

    assert main(["plants", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["kinematic-single-track"]["kind"] == "native"
