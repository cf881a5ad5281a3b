"""Hypothesis fuzzing of every public API function (issue 14 item 15): wrong types and values raise
the named ValidationError, as the CLI does; nothing else escapes; an input that passes validation
stops where work would begin (fuzz_support.Reached), so no fuzzed call runs a simulation.

FUZZ_TARGETS is the list to extend: (name, function, strategy of (args, kwargs)).
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pathfollow.errors import ValidationError
from tests.reliability.fuzz_support import Reached, anything, names, numbers, stop_before_work

EXAMPLES = int(os.environ.get("PATHFOLLOW_FUZZ_EXAMPLES", "500"))  # per target: 14 x 500 + the CLI's 5000 = 1.2 x 10^4 in CI
# CI draws the same examples every time (derandomize: a run passes or fails for the code, not for the
# draw); PATHFOLLOW_FUZZ_RANDOM=1 explores new ones, as a fuzzing session should
DERANDOMIZE = os.environ.get("PATHFOLLOW_FUZZ_RANDOM", "") != "1"


def _case_strategy():
    from pathfollow.experiments.case import Case
    from pathfollow.params.vehicle import C_CLASS
    from pathfollow.sim.config import SimConfig

    field = {
        "scenario": st.one_of(names, anything), "scenario_params": st.one_of(st.dictionaries(st.sampled_from(["speed_kmh", "length_m", "radius_m", "laps", "seed", "x"]), numbers, max_size=2), anything),
        "path_file": st.one_of(st.none(), anything), "speed": st.one_of(st.none(), numbers, anything),
        "controller": st.one_of(names, anything), "gains": st.one_of(st.dictionaries(st.sampled_from(["k", "k1", "n_speeds", "horizon", "x"]), st.one_of(numbers, names), max_size=2), anything),
        "plant": st.one_of(names, anything), "vehicle": st.one_of(st.just(C_CLASS), anything), "tire": st.one_of(names, anything),
        "nominal_vehicle": st.one_of(st.just(C_CLASS), anything), "observer": st.one_of(names, st.none(), anything),
        "sim": st.one_of(st.just(SimConfig()), anything), "faults": st.one_of(st.lists(names, max_size=2).map(tuple), anything), "label": anything,
    }
    return st.fixed_dictionaries({}, optional=field).map(lambda kw: Case(**kw))


def _targets():
    from pathfollow.analysis.gains import gains_report
    from pathfollow.controllers.registry import make_controller
    from pathfollow.experiments.case import resolve, run_case
    from pathfollow.experiments.compare import compare
    from pathfollow.experiments.fault_matrix import fault_matrix
    from pathfollow.experiments.robustness import robustness
    from pathfollow.paths.reference_path import ReferencePath
    from pathfollow.scenarios.registry import get_scenario
    from pathfollow.sim.simulator import simulate

    import pathfollow as pf

    case = _case_strategy()
    maybe_case = st.one_of(case, anything)
    # the Python API's keyword arguments (issue 11 item 4): names and values from the same pools
    api_value = st.one_of(names, numbers, anything, st.dictionaries(st.sampled_from(["mass", "k1", "friction", "plant_dt", "x"]), st.one_of(numbers, names), max_size=2))
    api_kwargs = st.dictionaries(st.sampled_from(["scenario", "controller", "speed_kmh", "gains", "plant", "vehicle", "nominal", "tire", "reading",
                                                  "observer", "faults", "sim", "path", "cones", "scenario_params", "smooth_path"]), api_value, max_size=4)
    controllers = st.one_of(st.lists(names, max_size=3), anything)
    workers = st.one_of(st.just(1), numbers, anything)
    return [
        ("resolve", resolve, st.tuples(st.tuples(maybe_case), st.just({}))),
        ("run_case", run_case, st.tuples(st.tuples(maybe_case), st.fixed_dictionaries({}, optional={"norm_error": anything, "norm_steer": anything}))),
        ("compare", compare, st.tuples(st.tuples(maybe_case, controllers), st.fixed_dictionaries({}, optional={"workers": workers, "norm_error": anything, "norm_steer": anything}))),
        ("robustness", robustness, st.tuples(st.tuples(maybe_case, controllers), st.fixed_dictionaries({}, optional={"masses": anything, "tires": anything, "workers": workers}))),
        ("fault_matrix", fault_matrix, st.tuples(st.just(()), st.fixed_dictionaries({}, optional={"controllers": controllers, "faults": controllers, "scenario": st.one_of(names, anything), "workers": workers}))),
        ("simulate", simulate, st.tuples(st.tuples(anything, anything), st.fixed_dictionaries({}, optional={"plant": anything, "config": anything, "observer": anything, "nominal_vehicle": anything, "faults": anything}))),
        ("make_controller", make_controller, st.tuples(st.tuples(st.one_of(names, anything)), st.fixed_dictionaries({}, optional={"gains": st.one_of(st.dictionaries(st.sampled_from(["k", "k1", "n_speeds", "horizon", "x"]), st.one_of(numbers, names), max_size=2), anything)}))),
        ("get_scenario", get_scenario, st.tuples(st.tuples(st.one_of(names, anything)), st.dictionaries(st.sampled_from(["speed_kmh", "length_m", "radius_m", "laps", "seed", "n_cones"]), st.one_of(numbers, anything), max_size=2))),
        ("ReferencePath.from_waypoints", ReferencePath.from_waypoints, st.tuples(st.tuples(st.one_of(st.lists(numbers, max_size=5), anything), st.one_of(st.lists(numbers, max_size=5), anything)), st.fixed_dictionaries({}, optional={"speed": anything, "closed": anything, "ds": anything}))),
        ("pf.make_case", pf.make_case, st.tuples(st.just(()), api_kwargs)),
        ("pf.run", pf.run, st.tuples(st.just(()), api_kwargs)),
        ("pf.compare", pf.compare, st.tuples(st.just(()), st.one_of(api_kwargs, st.builds(lambda k, c: {**k, "controllers": c}, api_kwargs, controllers)))),
        ("pf.sweep", pf.sweep, st.tuples(st.tuples(st.one_of(st.dictionaries(st.sampled_from(["plant.mass", "controller.k1", "sim.seed", "scenario.speed_kmh", "x"]),
                                                                                st.one_of(st.lists(st.one_of(numbers, names), max_size=3), anything), max_size=2), anything)), api_kwargs)),
        ("gains_report", gains_report, st.tuples(st.just(()), st.fixed_dictionaries({}, optional={k: st.one_of(numbers, anything) for k in ("k1", "k2", "lambda1", "lambda2", "xi_plus", "s0")}))),
    ]


TARGETS = _targets()
FUZZ_TARGETS = {name: (fn, strategy) for name, fn, strategy in TARGETS}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(FUZZ_TARGETS))
def test_api_raises_only_validation_error(name, monkeypatch):
    fn, strategy = FUZZ_TARGETS[name]
    stop_before_work(monkeypatch)

    @settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=DERANDOMIZE, suppress_health_check=list(HealthCheck))
    @given(call=strategy)
    def check(call):
        args, kwargs = call
        try:
            fn(*args, **kwargs)
        except (ValidationError, Reached):
            pass

    check()
