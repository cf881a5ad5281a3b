"""Cases in lockstep (sim/lockstep.py, experiments/executor_lockstep.py) give each case the single-case
loop's results bit for bit: every trace column (but the timed step_time_us), status, message, the
controller's final state and every metric (but the timings), whatever the batch, its width or its order."""

from __future__ import annotations

import functools
import random

import numpy as np
import pytest

from pathfollow.controllers.registry import make_controller
from pathfollow.experiments.case import Case, resolve, run_case
from pathfollow.experiments.executor import run_cases
from pathfollow.experiments.executor_lockstep import lockstep_case, run_block
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim import lockstep
from pathfollow.sim.config import SimConfig
from pathfollow.sim.lockstep import BatchRun, simulate_batch
from pathfollow.controllers.sta_rate.params import LAW_0_4_0
from pathfollow.sim.plant import PlantSetup
from pathfollow.sim.simulator import simulate
from pathfollow.sim.trace_buffer import TraceBuffer

TIMED = {"step_time_us"}
TIMED_METRICS = {"wall_time_s", "real_time_factor", "samples_over_control_period", "step_time_max_us", "step_time_median_us", "step_time_p99_us", "step_time_total_ms"}


AUTO = SimConfig(loop="auto")  # (the default loop is "python": a run the compiled loop does not take, run alone)


def _case_run(case: Case, tag: str) -> BatchRun:
    r = resolve(case)
    return BatchRun(r.path, r.controller, r.plant, r.case.sim, observer=r.observer, nominal_vehicle=r.case.nominal_vehicle, faults=list(r.faults),
                    tag=tag)


def _straight(speeds, config: SimConfig, tag: str) -> BatchRun:
    """test_loop's straight path whose speed target changes at 40 m (a stall where it drops to 0)."""
    x = np.arange(0.0, 200.0, 1.0)
    v = np.where(x < 40.0, speeds[0], speeds[1]) / 3.6
    return BatchRun(ReferencePath.from_waypoints(x, np.zeros_like(x), v), make_controller("stanley"), PlantSetup(), config, tag=tag)


def _mix() -> list[BatchRun]:
    """Fresh runs (a controller holds its run's state) that end at different times, in four batches by what compiles together."""
    dlc = functools.partial(Case, scenario="dlc-120", sim=AUTO)
    return [
        _case_run(dlc(controller="sta-rate"), "completed"),
        _case_run(dlc(controller="sta-rate", gains={"lam": 3.0, "c": 6.0, "k1": 20.0, **LAW_0_4_0}), "off-path"),
        _case_run(dlc(controller="sta"), "spun"),
        _case_run(dlc(controller="sta-rate", vehicle=Case().vehicle.replace(friction=0.6), tire="B"), "low-mu"),
        _case_run(dlc(controller="sta-rate", sim=AUTO.replace(duration=2.5)), "duration"),
        _straight((20.0, 0.0), AUTO.replace(stall_time=3.0), "stall"),
        _straight((20.0, 20.0), AUTO.replace(max_time=4.0), "max-time"),
        _straight((20.0, 20.0), AUTO.replace(initial_offset=2.5), "initial-off-path"),
        _case_run(dlc(controller="lqr", sim=AUTO.replace(use_true_beta=True)), "lqr"),
        _case_run(dlc(controller="stanley", faults=("sensor-bias",)), "faults"),  # runs alone (faults: the Python loop)
        _case_run(dlc(controller="sta-rate", vehicle=Case().vehicle.replace(mass=1670.0), sim=SimConfig()), "python-loop"),  # alone too
    ]


def _runs_in_lanes(item: BatchRun) -> bool:
    return item.tag not in ("faults", "python-loop")


STATUS = {"completed": "completed", "off-path": "off-path", "spun": "spun", "duration": "completed", "stall": "timeout", "max-time": "timeout",
          "initial-off-path": "off-path"}


def singles(items: list[BatchRun]) -> dict:
    """Each run of ``items`` alone through simulate() (its loop as sim.loop picks it), with its controller's
    and observer's final state, by tag: the truth a batch is held to."""
    out = {}
    for item in items:
        result = simulate(item.path, item.controller, item.plant, item.config, observer=item.observer, nominal_vehicle=item.nominal_vehicle,
                          faults=list(item.faults))
        out[item.tag] = (result, _final_state(item))
    return out


@functools.lru_cache(maxsize=None)
def _single() -> dict:
    """The mix's runs alone: the truth."""
    return singles(_mix())


def _final_state(item: BatchRun):
    c = item.controller
    return (np.array(getattr(c, "_state", [])).tolist(), tuple(c.diagnostics()), None if item.observer is None else item.observer.compiled()[2].tolist())


def _assert_same(a, b, tag):
    assert (a.status, a.message) == (b.status, b.message), tag
    assert list(a.columns) == list(b.columns), tag
    for name in a.columns:
        if name not in TIMED:
            assert np.array_equal(a.columns[name], b.columns[name], equal_nan=True), f"{tag}: {name}"
    assert a.n_samples == b.n_samples and a.sim_time_s == b.sim_time_s and a.controller_stats == b.controller_stats, tag
    assert a.wall_time_s > 0.0 and np.all(b.columns["step_time_us"] >= 0.0)


def _batch(items, lanes) -> dict:
    got = {}
    for item, result in simulate_batch(items, lanes=lanes):
        if isinstance(result, BaseException):
            raise result
        got[item.tag] = (result, _final_state(item))
    return got


def test_a_batch_gives_each_run_the_single_loop_results_bit_for_bit(monkeypatch):
    truth = _single()
    started = []
    fill = lockstep._Batch.fill
    monkeypatch.setattr(lockstep._Batch, "fill", lambda self, b, lane, *a: started.append(lane.item.tag) or fill(self, b, lane, *a))
    for tag, status in STATUS.items():  # the mix ends every way it should
        assert truth[tag][0].status == status, (tag, truth[tag][0].message)
    lengths = {truth[t][0].n_samples for t in truth}
    assert len(lengths) >= 8  # ... and at different times (refills mid-run)
    got = _batch(_mix(), lanes=4)
    assert sorted(started) == sorted(i.tag for i in _mix() if _runs_in_lanes(i))  # the runs the compiled loop takes went to lanes
    assert set(got) == set(truth)
    for tag, (single, state) in truth.items():
        _assert_same(got[tag][0], single, tag)
        assert got[tag][1] == state, tag  # the controller's and observer's final state handed back


@pytest.mark.parametrize("lanes, seed", [(1, 0), (2, 1), (3, 2), (16, 3)])
def test_refill_order_and_width_do_not_change_results(lanes, seed):
    truth = _single()
    items = _mix()
    random.Random(seed).shuffle(items)
    got = _batch(items, lanes=lanes)
    for tag, (single, state) in truth.items():
        _assert_same(got[tag][0], single, tag)
        assert got[tag][1] == state, tag


def test_full_chunks_leave_and_rejoin_their_lane(monkeypatch):
    """A lane whose trace chunk fills goes back to Python, flushes and goes on: with a 97-sample chunk every
    run crosses chunks at different samples, and the columns are the same."""
    monkeypatch.setattr(lockstep, "TraceBuffer", functools.partial(TraceBuffer, chunk=97))
    truth = _single()
    chunks = []

    class Sink:
        def write(self, columns):
            chunks.append(columns["t"].size)

    items = _mix()
    items[0].trace_sink = Sink()
    got = _batch(items, lanes=3)
    for tag, (single, _) in truth.items():
        if tag != "completed":
            _assert_same(got[tag][0], single, tag)
    n = truth["completed"][0].n_samples
    assert chunks == [97] * (n // 97) + [n % 97]  # the sink saw the lane's chunks, in order


def test_the_chunk_is_the_single_loop_chunk():
    item = _mix()[0]
    got = list(simulate_batch([item], lanes=2))
    assert got[0][1].n_samples == _single()["completed"][0].n_samples


def test_a_run_that_raises_is_its_result_and_the_batch_goes_on():
    items = _mix()[:3]
    items[1].config = "not a config"
    got = dict((i.tag, r) for i, r in simulate_batch(items, lanes=2))
    assert "config" in str(got["off-path"]) and got["completed"].status == "completed" and got["spun"].status == "spun"


def test_lanes_must_be_a_positive_integer():
    from pathfollow.errors import ValidationError

    with pytest.raises(ValidationError, match="lanes"):
        list(simulate_batch([], lanes=0))


def _metrics_equal(a: dict, b: dict, tag) -> None:
    assert set(a) == set(b), tag
    for name in a:
        if name not in TIMED_METRICS:
            assert a[name] == b[name] or (a[name] != a[name] and b[name] != b[name]), f"{tag}: {name} {a[name]!r} != {b[name]!r}"


def _cases() -> list[Case]:
    dlc = functools.partial(Case, scenario="dlc-120", sim=AUTO)
    mass = [1270.0, 1470.0, 1670.0]
    mixed = [dlc(controller="sta-rate", vehicle=Case().vehicle.replace(mass=m, friction=mu), tire=t, label=f"{m}-{mu}-{t}")
             for m in mass for mu in (1.0, 0.6) for t in ("A", "B")]
    mixed += [dlc(controller="sta"), dlc(controller="stanley", faults=("sensor-bias",)), dlc(controller="sta-rate", sim=SimConfig()),
              Case(scenario="no-such-scenario", controller="sta-rate", sim=AUTO)]
    return mixed


def test_cases_in_a_block_score_as_run_case():
    """run_block (resolve, simulate in lockstep, score) against run_case: every metric, status and verdict."""
    cases = _cases()
    truth = {}
    for i, case in enumerate(cases):
        try:
            truth[i] = run_case(case).metrics
        except Exception as exc:  # noqa: BLE001
            truth[i] = exc
    got = {i: r for i, r, wall in run_block(list(enumerate(cases)), lanes=3)}
    assert set(got) == set(truth)
    for i, expected in truth.items():
        if isinstance(expected, Exception):
            assert type(got[i]) is type(expected) and str(got[i]) == str(expected)
        else:
            _metrics_equal(got[i].metrics, expected, cases[i].label or i)
    assert lockstep_case(cases[0]) and not lockstep_case(cases[-3]) and not lockstep_case(cases[-2])


def test_the_pool_runs_blocks_in_lockstep_with_the_results_of_one_at_a_time():
    """Two workers, blocks of cases answered in the order they finish: the same metrics as lanes=1."""
    cases = _cases()[:-1] * 2  # (twice: blocks of several cases per worker)
    reduce = functools.partial(_metrics)
    one = run_cases(cases, workers=2, reduce=reduce, lanes=1)
    many = run_cases(cases, workers=2, reduce=reduce, lanes=3)
    for i, (a, b) in enumerate(zip(one, many)):
        _metrics_equal(b, a, i)


def _metrics(output):
    return output.metrics
