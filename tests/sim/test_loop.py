"""The shared stepper (sim/loop.py): start, step and the one compiled end-condition function.

Truth here is the equations of the end conditions written out on hand-made vectors, the
closed-form initial condition and end-condition vector, and the kinematics of one control
period; the drivers (Python loop, compiled chunk runner, env) are checked to end alike."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathfollow.controllers.registry import make_controller
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim import kernel as K
from pathfollow.sim import loop as L
from pathfollow.sim.config import SimConfig
from pathfollow.sim.faults import parse_fault
from pathfollow.sim.plant import PlantSetup
from pathfollow.sim.simulator import simulate


def straight(length: float, speed: float) -> ReferencePath:
    return ReferencePath.from_curvature(np.array([0.0, length]), np.zeros(2), speed)


def ends_vector(**values) -> np.ndarray:
    """An end-condition vector: 2 m, 20 deg, no duration, a 100 m open path, 60 s stall, 500 s max time."""
    ends = np.zeros(L.N_ENDS)
    ends[L.E_MAX_E], ends[L.E_MAX_BETA], ends[L.E_END_S], ends[L.E_LENGTH] = 2.0, math.radians(20.0), 100.0 - 1e-6, 100.0
    ends[L.E_MAX_TIME], ends[L.E_N_MAX], ends[L.E_STALL_TIME] = 500.0, 1e9, 60.0
    ends[L.E_STOP_ZONE], ends[L.E_STOP_SPEED], ends[L.E_STALL_DISTANCE] = L.STOP_ZONE, L.STOP_SPEED, L.STALL_DISTANCE
    for name, value in values.items():
        ends[getattr(L, name)] = value
    return ends


def sample(t=1.0, s=10.0, e=0.0, beta=0.0, vx=20.0) -> np.ndarray:
    obs = np.zeros(K.N_OBS)
    obs[K.O_T], obs[K.O_S], obs[K.O_E], obs[K.O_BETA], obs[K.O_VX] = t, s, e, beta, vx
    return obs


def lane(progress=9.0, s_prev=9.0, mark=10.0, deadline=61.0, k=100.0) -> np.ndarray:
    return np.array([progress, s_prev, mark, deadline, k])


def test_each_end_condition_holds_past_its_limit_and_not_at_it():
    assert L.end_code(sample(e=2.0), ends_vector(), lane()) == L.GOING  # |e| > 2 m, not >=
    assert L.end_code(sample(e=-2.0000001), ends_vector(), lane()) == L.OFF_PATH
    assert L.end_code(sample(beta=-math.radians(20.0) * (1 + 1e-9)), ends_vector(), lane()) == L.SPUN
    assert L.end_code(sample(e=3.0, beta=1.0), ends_vector(), lane()) == L.OFF_PATH  # off-path is checked first
    # the path's end: by progress (9 + 91 m) or, on an open path, by s
    assert L.end_code(sample(s=100.0), ends_vector(), lane()) == L.END
    assert L.end_code(sample(s=100.0), ends_vector(), lane(progress=0.0, s_prev=99.9)) == L.END
    assert L.end_code(sample(s=100.0), ends_vector(E_CLOSED=1.0), lane(progress=0.0, s_prev=99.9)) == L.GOING  # a loop: by progress only
    # with a duration the path's end does not end the run, the duration does
    assert L.end_code(sample(s=100.0, t=1.0), ends_vector(E_DURATION=5.0), lane()) == L.GOING
    assert L.end_code(sample(t=5.0 - 5e-10), ends_vector(E_DURATION=5.0), lane()) == L.DURATION
    # stopped: a profile ending at 0, within 5 m of the end, slower than 0.05 m/s
    stops = ends_vector(E_STOPS=1.0)
    assert L.end_code(sample(s=95.5, vx=0.04), stops, lane(progress=95.5, s_prev=95.5)) == L.STOPPED
    assert L.end_code(sample(s=94.5, vx=0.04), stops, lane(progress=94.5, s_prev=94.5)) == L.GOING
    assert L.end_code(sample(s=95.5, vx=0.04), ends_vector(), lane(progress=95.5, s_prev=95.5)) == L.GOING
    # timeout: at max_time (to 1e-9 s) or at n_max samples
    assert L.end_code(sample(t=500.0 - 5e-10), ends_vector(), lane(deadline=1e3)) == L.TIMEOUT
    assert L.end_code(sample(t=49.9), ends_vector(E_N_MAX=101.0), lane(k=100.0)) == L.TIMEOUT
    assert L.end_code(sample(t=49.9), ends_vector(E_N_MAX=102.0), lane(k=100.0)) == L.GOING


def test_end_code_advances_the_lane():
    run_lane = lane(progress=9.0, s_prev=9.0, mark=10.0, deadline=61.0, k=100.0)
    assert L.end_code(sample(t=2.0, s=10.25), ends_vector(), run_lane) == L.GOING
    # progress 9 + 1.25; past the mark 10 m: the next mark 1 m on, the deadline stall_time from now
    np.testing.assert_array_equal(run_lane, [10.25, 10.25, 11.25, 62.0, 101.0])
    assert L.end_code(sample(t=3.0, s=10.5), ends_vector(), run_lane) == L.GOING
    np.testing.assert_array_equal(run_lane, [10.5, 10.5, 11.25, 62.0, 102.0])  # short of the mark: both kept


def test_stall_is_less_than_a_metre_in_stall_time_and_not_with_a_duration():
    assert L.end_code(sample(t=61.0, s=9.5), ends_vector(), lane()) == L.STALLED
    assert L.end_code(sample(t=60.9, s=9.5), ends_vector(), lane()) == L.GOING
    assert L.end_code(sample(t=61.0, s=9.5), ends_vector(E_DURATION=100.0), lane()) == L.GOING
    assert L.end_code(sample(t=61.0, s=10.0), ends_vector(), lane()) == L.GOING  # the metre made: re-armed
    assert L.end_code(sample(t=61.0, s=9.5), ends_vector(E_STALL_TIME=math.inf), lane(deadline=math.inf)) == L.GOING


def test_progress_on_a_closed_path_crosses_the_seam_the_short_way():
    closed = ends_vector(E_CLOSED=1.0)
    run_lane = lane(progress=50.0, s_prev=99.5, mark=60.0)
    assert L.end_code(sample(s=0.3), closed, run_lane) == L.GOING
    assert run_lane[L.L_PROGRESS] == pytest.approx(50.8, abs=1e-12)  # 99.5 -> 100 = 0 -> 0.3
    run_lane = lane(progress=99.9, s_prev=99.5)
    assert L.end_code(sample(s=0.3), closed, run_lane) == L.END  # a lap done by progress, though s is small


def test_end_conditions_vector_is_the_config_and_the_path():
    path = straight(300.0, 15.0)
    ends = L.end_conditions(path, SimConfig(max_lateral_error=1.5, stall_time=0.0), 15.0)
    assert ends[L.E_MAX_E] == 1.5 and ends[L.E_MAX_BETA] == math.radians(20.0)
    assert ends[L.E_LENGTH] == path.length and ends[L.E_END_S] == path.length - 1e-6 and ends[L.E_CLOSED] == 0.0
    max_time = 2.5 * path.length / 15.0 + 20.0  # the default: 2.5 travel times + 20 s
    assert ends[L.E_MAX_TIME] == pytest.approx(max_time, rel=1e-12)
    assert ends[L.E_N_MAX] == math.ceil(max_time / 0.01) + 2
    assert ends[L.E_STALL_TIME] == math.inf and ends[L.E_STOPS] == 0.0  # stall_time 0: off; the profile does not end at 0
    # a duration past the default max time extends it to one sample beyond the duration
    assert L.end_conditions(path, SimConfig(duration=500.0), 15.0)[L.E_MAX_TIME] == pytest.approx(500.01, rel=1e-12)


def test_start_puts_the_car_on_the_path_at_its_offset_heading_and_speed():
    path = straight(200.0, 20.0)
    config = SimConfig(initial_offset=0.4, initial_heading=0.05, stall_time=7.0)
    run = L.start(path, PlantSetup(model="linear-single-track"), config, controller=make_controller("stanley"))
    o = run.obs
    assert o[K.O_T] == 0.0 and o[K.O_S] == pytest.approx(0.0, abs=1e-9)
    assert o[K.O_E] == pytest.approx(0.4, abs=1e-9) and o[K.O_HEADING_ERROR] == pytest.approx(0.05, abs=1e-12)
    assert o[K.O_VX] == pytest.approx(20.0, rel=1e-12) and run.speed0 == 20.0
    np.testing.assert_array_equal(run.lane, [0.0, o[K.O_S], L.STALL_DISTANCE, 7.0, 0.0])
    assert L.start_failure(run) is None


def test_a_prepared_start_is_the_fresh_start_and_is_used_only_where_it_fits():
    """An env's episodes start from the first episode's Prepared (kernel, packed car and path, end
    conditions): each start equals a start from nothing, array for array, at any offset, heading and seed."""
    path = ReferencePath.from_curvature(np.array([0.0, 40.0, 80.0, 160.0]), np.array([0.0, 0.01, -0.02, 0.0]), np.array([12.0, 15.0, 18.0, 14.0]))
    plant = PlantSetup(model="dual-track")
    base = SimConfig(initial_offset=0.3, initial_heading=0.02, seed=1, stall_time=9.0)
    first = L.start(path, plant, base)
    arrays = ("x", "p", "path2d", "cfg", "obs", "ends", "lane")

    def assert_same_start(run, fresh):
        for name in arrays:
            np.testing.assert_array_equal(getattr(run, name), getattr(fresh, name), err_msg=name)
        assert run.actuator == fresh.actuator and run.speed0 == fresh.speed0 and run.kernel_step is fresh.kernel_step

    for offset, heading, seed in [(-0.4, 0.05, 7), (0.0, 0.0, 0), (1.2, -0.1, 3)]:
        config = base.replace(initial_offset=offset, initial_heading=heading, seed=seed)
        again = L.start(path, plant, config, prepared=first.prepared)
        assert again.prepared is first.prepared
        assert_same_start(again, L.start(path, plant, config))
        assert again.obs[K.O_E] == pytest.approx(offset, abs=1e-6)
        # each run owns the arrays it writes into
        assert all(getattr(again, name) is not getattr(first, name) for name in ("x", "p", "cfg", "obs", "ends", "lane"))
    # another path, car or configuration field: prepared afresh
    for other in [(straight(160.0, 15.0), plant, base), (path, PlantSetup(model="linear-single-track"), base),
                  (path, plant, base.replace(control_dt=0.02)), (path, plant, base.replace(max_lateral_error=3.0)),
                  (path, plant, base.replace(initial_speed=10.0))]:
        run = L.start(*other, prepared=first.prepared)
        assert run.prepared is not first.prepared and not first.prepared.fits(*other)
        assert_same_start(run, L.start(*other))
    # a fault writes into its run's copy of the car, never into what the next episode starts from
    packed = plant.pack()
    run = L.start(path, plant, base, faults=[parse_fault("split-mu")], prepared=first.prepared)
    for _ in range(20):
        assert L.step(run, 0.01)
    assert not np.array_equal(run.p, packed)
    np.testing.assert_array_equal(first.prepared.p, packed)


def test_step_is_one_control_period_through_the_actuator():
    path = straight(200.0, 20.0)
    config = SimConfig(control_dt=0.02)
    run = L.start(path, PlantSetup(model="linear-single-track"), config)
    max_rate = run.actuator[1]
    assert L.step(run, 0.0)
    # straight wheels on a straight path at the path's speed: 0.02 s later, 0.4 m on, still on the line
    assert run.obs[K.O_T] == pytest.approx(0.02, abs=1e-12)
    assert run.obs[K.O_S] == pytest.approx(0.4, abs=1e-9) and run.obs[K.O_E] == pytest.approx(0.0, abs=1e-12)
    assert L.step(run, 0.3)
    # no lag (tau 0): the applied angle moves at the rate limit for the whole period, short of 0.3 rad
    assert max_rate * 0.02 < 0.3 and run.obs[K.O_STEER] == pytest.approx(max_rate * 0.02, rel=1e-9)
    assert not L.step(run, math.nan)  # a non-finite state: the step fails
    assert L.finish(run, L.PLANT, run.obs.tolist())[0] == "diverged"


def test_step_applies_the_faults_plant_hooks_first():
    path = straight(200.0, 20.0)
    fault = parse_fault("rate-fault:factor=0.25")
    run = L.start(path, PlantSetup(), SimConfig(), faults=[fault])
    nominal_rate = PlantSetup().vehicle.max_steer_rate
    assert run.cfg[K.C_MAX_RATE] == nominal_rate
    assert L.step(run, 0.2)
    assert run.cfg[K.C_MAX_RATE] == pytest.approx(0.25 * nominal_rate, rel=1e-12)
    assert run.obs[K.O_STEER] == pytest.approx(0.25 * nominal_rate * 0.01, rel=1e-9)


def test_end_status_words_each_code():
    ends = ends_vector()
    o = sample(t=3.0, e=2.5).tolist()
    assert L.end_status(L.OFF_PATH, o, ends, 0.0) == ("off-path", "|lateral error| 2.50 m > 2 m at t=3.00 s")
    assert L.end_status(L.COMMAND, o, ends, 0.0)[0] == "diverged"
    assert L.end_status(L.DURATION, o, ends, 0.0) == L.end_status(L.END, o, ends, 0.0) == ("completed", "")
    assert L.end_status(L.STALLED, o, ends, 41.7)[1] == "no progress along the path: less than 1 m in 60 s, at t=3.0 s (progress 41.7 of 100.0 m)"
    assert L.end_status(L.TIMEOUT, o, ends, 41.7) == ("timeout", "path not finished after 3.0 s (progress 41.7 of 100.0 m)")
    assert {L.end_status(code, o, ends, 0.0)[0] for code in range(1, len(L.END_NAMES))} <= set(L.STATUSES)


@pytest.mark.parametrize("speeds, config, status", [
    ((20.0, 0.0), SimConfig(stall_time=3.0), "timeout"),  # the speed target drops to 0 half-way: a stall
    ((20.0, 20.0), SimConfig(max_time=4.0), "timeout"),  # the time limit
    ((20.0, 20.0), SimConfig(initial_offset=2.5), "off-path"),  # on the initial sample
], ids=["stall", "max-time", "initial-off-path"])
def test_python_and_compiled_loops_end_alike(tmp_path, speeds, config, status):
    """Both loops call the one end_code: same status, message and every sample."""
    x = np.arange(0.0, 200.0, 1.0)
    v = np.where(x < 40.0, speeds[0], speeds[1]) / 3.6
    path = ReferencePath.from_waypoints(x, np.zeros_like(x), v)
    runs = [simulate(path, make_controller("stanley"), PlantSetup(), config.replace(loop=loop)) for loop in ("python", "compiled")]
    python, compiled = runs
    assert python.status == compiled.status == status and python.message == compiled.message
    for name in python.columns:
        if name != "step_time_us":
            np.testing.assert_array_equal(python[name], compiled[name], err_msg=name)
    if status == "off-path":
        assert python.n_samples == 1
