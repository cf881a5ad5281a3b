"""RK4 with the exact steering actuator over blocks of cars (sim/integrators_lanes.py) against the single-car
advance (sim/integrators.py, ``make_advance_model(get_model("dual-track"))``): the states to rounding, time,
applied angle and ``ok`` exactly, a failing car stopped at the scalar's step without touching its neighbours,
and RK4's fourth order."""

from __future__ import annotations

import functools
import math

import numpy as np

from pathfollow.models import dual_track as D
from pathfollow.models import dual_track_lanes as DL
from pathfollow.models.registry import get_model
from pathfollow.params.tyres import TIRE_A, TIRE_B
from pathfollow.params.vehicle import C_CLASS
from pathfollow.sim import integrators_lanes as IL
from pathfollow.sim.integrators import make_advance_model

B = DL.LANE_BLOCK
REL = 1e-12  # per state, relative to that state's largest magnitude over the cars (observed: ~1e-15)


@functools.cache
def _scalar():
    return make_advance_model(get_model("dual-track"))


def _car(x, p, *, steer=0.0, cmd=0.0, speed=20.0, n_steps=10, dt=1e-3, max_angle=0.6, max_rate=1.0, tau=0.0, t=0.0, go=True):
    return {"x": np.array(x, dtype=float), "p": np.array(p, dtype=float), "steer": steer, "cmd": cmd, "speed": speed, "n_steps": n_steps, "dt": dt,
            "max_angle": max_angle, "max_rate": max_rate, "tau": tau, "t": t, "go": go}


def _run_lanes(cars):
    """advance_lanes over ``cars`` (padded to whole blocks): (states (cars, N_STATES), control table rows)."""
    n = len(cars)
    n_blocks = -(-n // B)
    w = IL.LaneWork(n_blocks)
    w.X[:] = DL.to_lanes(np.array([c["x"] for c in cars]))
    w.P[:] = DL.to_lanes(np.array([c["p"] for c in cars]))
    for i, c in enumerate(cars):
        row = w.CTRL[i]
        row[IL.A_STEER], row[IL.A_CMD], row[IL.A_SPEED], row[IL.A_N_STEPS], row[IL.A_DT] = c["steer"], c["cmd"], c["speed"], c["n_steps"], c["dt"]
        row[IL.A_MAX_ANGLE], row[IL.A_MAX_RATE], row[IL.A_TAU], row[IL.A_T], row[IL.A_GO] = c["max_angle"], c["max_rate"], c["tau"], c["t"], float(c["go"])
    w.CTRL[n:] = w.CTRL[0]  # padding: car 0's row, not advanced
    w.CTRL[n:, IL.A_GO] = 0.0
    IL.advance_lanes(n_blocks, w.LANES, w.X, w.P, w.CTRL, w.K1, w.K2, w.K3, w.K4, w.TMP, w.WS, w.U0, w.U_MID, w.U1, w.SPEED, w.DT, w.ACTIVE)
    return DL.from_lanes(w.X, n, D.N_STATES), w.CTRL[:n].copy()


def _run_scalar(cars):
    """The single-car advance of each car that goes: (states, [(t, steer, ok)])."""
    xs, out = [], []
    for c in cars:
        x = c["x"].copy()
        if c["go"]:
            out.append(_scalar()(c["t"], x, c["steer"], c["cmd"], c["speed"], c["n_steps"], c["dt"], c["p"], c["max_angle"], c["max_rate"], c["tau"]))
        else:
            out.append((c["t"], c["steer"], False))
        xs.append(x)
    return np.array(xs), out


def _moving_state(rng, p, speed):
    x = D.initial_state(rng.normal(0.0, 50.0), rng.normal(0.0, 50.0), rng.uniform(-3.0, 3.0), speed, p)
    x[D.S_VY] = rng.normal(0.0, 0.3)
    x[D.S_R] = rng.normal(0.0, 0.2)
    x[D.S_OMEGA:D.S_OMEGA + 4] *= 1.0 + rng.normal(0.0, 0.02, 4)
    x[D.S_SLIP_RATIO:D.S_SLIP_RATIO + 4] = rng.normal(0.0, 0.02, 4)
    x[D.S_LATERAL_SLIP:D.S_LATERAL_SLIP + 4] = rng.normal(0.0, 0.02, 4)
    x[D.S_AX] = rng.normal(0.0, 1.0)
    x[D.S_AY] = rng.normal(0.0, 2.0)
    x[D.S_SPEED_INTEGRAL] = rng.normal(0.0, 0.5)
    return x


def _mixed_cars(seed=0, n=28):
    """Cars with their own commands, speeds, plant steps, step counts (0 and 'not going' too), limits and lags."""
    rng = np.random.default_rng(seed)
    cars = []
    for i in range(n):
        p = D.pack(C_CLASS, (TIRE_A, TIRE_B)[i % 2], rng.uniform(0.4, 1.1))
        speed = rng.uniform(0.0, 40.0)
        cars.append(_car(_moving_state(rng, p, speed), p, steer=rng.uniform(-0.8, 0.8), cmd=rng.uniform(-0.8, 0.8),
                         speed=max(speed + rng.normal(0.0, 3.0), 0.0), n_steps=int((10, 10, 7, 3, 1, 0, 12)[i % 7]), dt=(1e-3, 5e-4, 2e-3)[i % 3],
                         max_angle=(0.6, 0.3)[i % 2], max_rate=(0.5, 2.0, 8.0, 0.0)[i % 4], tau=(0.0, 0.05, 0.2)[i % 3], t=rng.uniform(0.0, 30.0),
                         go=i % 9 != 4))
        if not cars[-1]["go"]:
            cars[-1]["steer"] = 0.9  # beyond its max_angle: a car that does not go keeps it unclipped
    return cars


def _assert_states_close(got, ref):
    scale = np.max(np.abs(ref), axis=0)
    err = np.abs(got - ref)
    assert np.all(err <= REL * scale + 1e-300), np.max(err / np.maximum(scale, 1e-300), axis=0)


def test_advance_lanes_matches_the_single_car_advance():
    cars = _mixed_cars()
    got, ctrl = _run_lanes(cars)
    ref, out = _run_scalar(cars)
    assert all(ok for (_, _, ok), c in zip(out, cars) if c["go"])  # (every car that goes stays finite)
    _assert_states_close(got, ref)
    for i, (c, (t, steer, ok)) in enumerate(zip(cars, out)):
        if c["go"]:
            assert ctrl[i, IL.A_T] == t and ctrl[i, IL.A_STEER] == steer and ctrl[i, IL.A_GO] == 1.0, i
        else:  # not advanced: state, time, angle (not even clipped) and the flag as given
            assert np.array_equal(got[i].view(np.int64), c["x"].view(np.int64)), i
            assert (ctrl[i, IL.A_T], ctrl[i, IL.A_STEER], ctrl[i, IL.A_GO]) == (c["t"], c["steer"], 0.0), i
    # the mix is what it says: tau 0 and > 0, cars not going, zero steps (the angle only clipped), moved angles
    assert {c["tau"] for c in cars} == {0.0, 0.05, 0.2} and sum(not c["go"] for c in cars) >= 2
    zero = [i for i, c in enumerate(cars) if c["go"] and c["n_steps"] == 0]
    assert zero and all(np.array_equal(got[i], cars[i]["x"]) and ctrl[i, IL.A_STEER] == min(max(cars[i]["steer"], -cars[i]["max_angle"]), cars[i]["max_angle"])
                        and ctrl[i, IL.A_T] == cars[i]["t"] for i in zero)
    assert sum(abs(ctrl[i, IL.A_STEER] - c["steer"]) > 1e-3 for i, c in enumerate(cars) if c["go"]) >= 10


def test_a_cars_trajectory_does_not_depend_on_its_block():
    cars = _mixed_cars(seed=1, n=24)
    got, ctrl = _run_lanes(cars)
    for order in (list(range(23, -1, -1)), [5, 17, 2, 11]):
        moved, moved_ctrl = _run_lanes([cars[i] for i in order])
        for k, i in enumerate(order):
            assert np.array_equal(moved[k].view(np.int64), got[i].view(np.int64)) and np.array_equal(moved_ctrl[k], ctrl[i]), (k, i)


def _failing_cars():
    """Two blocks: three cars that blow up at different steps of 40 (a NaN slip: the first; a tiny load-filter
    time constant, a tiny yaw inertia: later ones) among healthy ones."""
    rng = np.random.default_rng(7)
    cars = []
    for i in range(16):
        p = D.pack(C_CLASS, TIRE_A if i % 3 else TIRE_B)
        cars.append(_car(_moving_state(rng, p, rng.uniform(5.0, 35.0)), p, steer=rng.uniform(-0.2, 0.2), cmd=rng.uniform(-0.3, 0.3),
                         speed=rng.uniform(5.0, 35.0), n_steps=40, dt=1e-3, tau=(0.0, 0.05)[i % 2], max_rate=1.0, t=rng.uniform(0.0, 5.0)))
    cars[2]["x"][D.S_SLIP_RATIO + 1] = np.nan
    cars[9]["p"][D.P_YAW_INERTIA] = 1e-3
    cars[9]["x"][D.S_VY], cars[9]["x"][D.S_AY] = 0.5, 1.0
    cars[13]["p"][D.P_LOAD_TAU] = 1e-6
    cars[13]["x"][D.S_VY], cars[13]["x"][D.S_AY] = 0.5, 1.0
    return cars, (2, 9, 13)


def test_a_failing_car_stops_where_the_single_car_advance_does():
    cars, failing = _failing_cars()
    got, ctrl = _run_lanes(cars)
    ref, out = _run_scalar(cars)
    steps = {}
    for i in failing:
        t, steer, ok = out[i]
        assert not ok
        steps[i] = round((t - cars[i]["t"]) / cars[i]["dt"])
        assert ctrl[i, IL.A_GO] == 0.0 and ctrl[i, IL.A_T] == t and ctrl[i, IL.A_STEER] == steer, i
        assert not np.all(np.isfinite(got[i])), i
        # the non-finite state kept: the same car run for exactly its failing step count ends in the same bits
        again, again_ctrl = _run_lanes([dict(cars[i], n_steps=steps[i])])
        assert np.array_equal(again[0], got[i], equal_nan=True) and again_ctrl[0, IL.A_T] == t and again_ctrl[0, IL.A_GO] == 0.0, i
    assert steps[2] == 1 and 1 < steps[13] < steps[9] < 40, steps  # failures at the first step and at two later ones
    healthy = [i for i in range(len(cars)) if i not in failing]
    _assert_states_close(got[healthy], ref[healthy])
    for i in healthy:
        assert out[i][2] and ctrl[i, IL.A_GO] == 1.0 and ctrl[i, IL.A_T] == out[i][0] and ctrl[i, IL.A_STEER] == out[i][1], i


def test_a_failing_car_leaves_its_neighbours_bit_for_bit():
    cars, failing = _failing_cars()
    got, ctrl = _run_lanes(cars)
    healthy = [i for i in range(len(cars)) if i not in failing]
    rng = np.random.default_rng(8)
    parked = [dict(c, go=False) if i in failing else c for i, c in enumerate(cars)]  # the failing cars not going
    replaced = [dict(c, x=_moving_state(rng, c["p"], 20.0), p=D.pack(C_CLASS, TIRE_B)) if i in failing else c for i, c in enumerate(cars)]
    for other in (parked, replaced):
        got2, ctrl2 = _run_lanes(other)
        assert np.array_equal(got2[healthy].view(np.int64), got[healthy].view(np.int64))
        assert np.array_equal(ctrl2[healthy], ctrl[healthy])
    alone = [_run_lanes([cars[i]]) for i in (0, 10)]  # and each of them alone in a block
    for (x, c), i in zip(alone, (0, 10)):
        assert np.array_equal(x[0].view(np.int64), got[i].view(np.int64)) and np.array_equal(c[0], ctrl[i])


def test_rk4_is_fourth_order_in_lanes():
    """A smooth transient (yawing, slipping, the steering under its lag only: no ramp corner) over 0.2 s: the
    error against dt = 0.125 ms falls 16-fold per halving of dt from 2 ms."""
    p = D.pack(C_CLASS, TIRE_A)
    x0 = D.initial_state(0.0, 0.0, 0.0, 20.0, p)
    x0[D.S_VY], x0[D.S_R] = 0.3, 0.1
    x0[D.S_LATERAL_SLIP:D.S_LATERAL_SLIP + 4] = 0.01
    dts = (2e-3, 1e-3, 5e-4, 1.25e-4)
    # the lag alone: the 0.02 rad gap is under max_rate * tau = 0.1 rad
    cars = [_car(x0, p, cmd=0.02, speed=20.0, n_steps=round(0.2 / dt), dt=dt, max_rate=1.0, tau=0.1) for dt in dts]
    got, ctrl = _run_lanes(cars)
    assert np.allclose(ctrl[:, IL.A_T], 0.2, rtol=0.0, atol=1e-12) and np.all(ctrl[:, IL.A_GO] == 1.0)
    errs = [np.max(np.abs(got[k] - got[-1])) for k in range(3)]
    orders = [math.log2(errs[k] / errs[k + 1]) for k in range(2)]
    assert all(3.5 < o < 4.5 for o in orders), (errs, orders)
    assert errs[1] < 1e-8  # (and small: the asymptotic range)
    # the single-car advance converges to the same trajectory
    ref, _ = _run_scalar([cars[-1]])
    assert np.max(np.abs(ref[0] - got[-1])) < 1e-3 * errs[-1] + 1e-12
