"""The pool sends cases that share a set-up (path, controller) to one worker (executor_affinity.py), so that
what a reset computes once per process (sta-rate's reference plan) is computed once per group, not once per
worker per group; the work stays balanced by stealing from the back of the longest queue."""

from __future__ import annotations

import dataclasses
import os
from collections import deque

from pathfollow.experiments.case import Case
from pathfollow.experiments.executor import run_cases
from pathfollow.experiments.executor_affinity import affinity_queues, setup_key, take
from pathfollow.params.vehicle import C_CLASS
from pathfollow.sim.config import SimConfig


def _case(speed: float, mass: float, friction: float = 1.0) -> Case:
    return Case(scenario="dlc-120", scenario_params={"speed_kmh": speed}, controller="stanley",
                vehicle=dataclasses.replace(C_CLASS, mass=mass, friction=friction), tire="B" if mass > 1400 else "A",
                sim=SimConfig(duration=0.05, loop="python"))


def test_the_set_up_key_is_the_path_and_controller_side_only():
    base = _case(80.0, 1270.0)
    assert setup_key(base) == setup_key(_case(80.0, 1570.0, 0.6))  # the plant: mass, tyre, friction
    assert setup_key(base) == setup_key(dataclasses.replace(base, faults=("noise",), label="x", sim=base.sim.replace(seed=7, plant_dt=0.002)))
    assert setup_key(base) != setup_key(_case(90.0, 1270.0))  # the path's speed
    assert setup_key(base) != setup_key(dataclasses.replace(base, gains={"k": 2.0}))
    assert setup_key(base) != setup_key(dataclasses.replace(base, nominal_vehicle=dataclasses.replace(C_CLASS, mass=1500.0)))
    assert setup_key(base) != setup_key(dataclasses.replace(base, sim=base.sim.replace(control_dt=0.02)))


def test_groups_are_whole_runs_of_equal_length_in_order_of_first_appearance():
    # a sweep's order: the speed (3 values) varies fastest, the mass (4) slowest
    cases = [_case(v, m) for m in (1270.0, 1370.0, 1470.0, 1570.0) for v in (80.0, 90.0, 100.0)]
    speeds = [c.scenario_params["speed_kmh"] for c in cases]
    queues = affinity_queues(cases, 3)
    assert [len(q) for q in queues] == [4, 4, 4]
    assert [sorted({speeds[i] for i in q}) for q in queues] == [[80.0], [90.0], [100.0]]
    assert [list(q) for q in queues][0] == [0, 3, 6, 9]  # within a group, the cases' own order
    assert sorted(i for q in affinity_queues(cases, 5) for i in q) == list(range(12))  # every case once
    assert [len(q) for q in affinity_queues(cases, 5)] == [2, 2, 3, 2, 3]
    assert [list(q) for q in affinity_queues(cases, 1)] == [[0, 3, 6, 9, 1, 4, 7, 10, 2, 5, 8, 11]]


def test_a_worker_takes_its_own_front_then_steals_the_back_of_the_longest():
    queues = [deque([0, 1, 2]), deque([3, 4, 5, 6, 7]), deque([8])]
    assert take(queues, 0, 2) == [0, 1]
    assert take(queues, 2, 4) == [8]
    assert take(queues, 2, 2) == [7, 6]  # its own empty: the longest's back, newest first
    assert take(queues, 0, 3) == [2]
    assert take(queues, 0, 3) == [5, 4, 3]
    assert take(queues, 1, 3) == [] and not any(queues)
    # a block holds only cases that fit one; one that does not goes alone
    queues = [deque([0, 1, 2, 3])]
    fits = {0: True, 1: True, 2: False, 3: True}.__getitem__
    assert take(queues, 0, 4, fits) == [0, 1]
    assert take(queues, 0, 4, fits) == [2]
    assert take(queues, 0, 4, fits) == [3]


def _pid(output) -> int:
    return os.getpid()


def test_the_pool_sends_a_group_to_one_worker_and_each_result_under_its_own_index():
    # two groups (speeds) listed alternately: sent in list order, both workers would start both groups
    cases = [_case(v, m) for m in (1270.0, 1370.0, 1470.0, 1570.0) for v in (80.0, 100.0)]
    pids = run_cases(cases, workers=2, reduce=_pid)
    first = {v: [pids[i] for i, c in enumerate(cases) if c.scenario_params["speed_kmh"] == v][:2] for v in (80.0, 100.0)}
    # each worker's first two messages (PREFETCH) come from its own group, before anything can be stolen
    assert len(set(first[80.0])) == 1 and len(set(first[100.0])) == 1 and first[80.0][0] != first[100.0][0]
    assert os.getpid() not in pids
    metrics = run_cases(cases, workers=2, reduce=lambda out: out.metrics["max_abs_lateral_error_m"])
    assert metrics == run_cases(cases, workers=1, reduce=lambda out: out.metrics["max_abs_lateral_error_m"])


def _blas_threads(output) -> list[int]:
    from threadpoolctl import threadpool_info

    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def test_a_pool_worker_runs_blas_on_one_thread():
    # one worker per core: a worker's matrix products on every core took the other worker's (a reset's plan)
    cases = [_case(80.0, 1270.0), _case(90.0, 1270.0)]
    threads = run_cases(cases, workers=2, reduce=_blas_threads)
    assert all(t and set(t) == {1} for t in threads), threads
