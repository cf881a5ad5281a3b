"""Fuzz the path loader, the spec loader and the --gain/--fault parsers: nothing
escapes but the documented ValidationError."""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pathfollow.controllers.registry import make_controller
from pathfollow.errors import ValidationError
from pathfollow.experiments.spec import case_from_mapping
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim.faults import FAULTS, parse_fault

FUZZ = settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

cell = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-1000, 1000).map(str),
    st.text(alphabet="0123456789.-eE,xyv abc\"'", max_size=8),
    st.just(""),
)


@FUZZ
@given(header=st.lists(st.sampled_from(["x", "y", "v", "z", "", "X"]), min_size=0, max_size=4),
       rows=st.lists(st.lists(cell, min_size=0, max_size=4), min_size=0, max_size=8),
       speed=st.one_of(st.none(), st.floats(0.0, 200.0)))
def test_path_csv_loader_only_raises_validation_error(tmp_path_factory, header, rows, speed):
    f = tmp_path_factory.mktemp("csv") / "p.csv"
    f.write_text("\n".join([",".join(header)] + [",".join(r) for r in rows]) + "\n")
    try:
        p = ReferencePath.from_csv(f, speed)
    except ValidationError as exc:
        assert exc.field
        return
    assert p.length > 0
    assert np.all(np.isfinite(p.curvature))


@FUZZ
@given(x=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0, max_size=8),
       dy=st.lists(st.floats(-50, 50), min_size=0, max_size=8), closed=st.booleans())
def test_waypoint_builder_only_raises_validation_error(x, dy, closed):
    n = min(len(x), len(dy))
    xs = np.array(x[:n], dtype=float)
    ys = np.cumsum(np.array(dy[:n], dtype=float)) if n else np.array([])
    try:
        p = ReferencePath.from_waypoints(xs, ys, 10.0, closed=closed)
    except ValidationError:
        return
    assert p.length > 0 and np.all(np.isfinite(p.x))


gain_value = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=6), st.integers().map(str))


@FUZZ
@given(controller=st.sampled_from(["pure-pursuit", "stanley", "smc", "sta", "sta-literal", "lqr"]),
       name=st.one_of(st.sampled_from(["k", "k1", "k2", "lam", "lambda_", "alpha1", "boundary_layer", "lookahead_time", "min_lookahead", "x"]), st.text(max_size=8)),
       value=gain_value)
def test_gain_parser_only_raises_validation_error(controller, name, value):
    try:
        c = make_controller(controller, {name: value})
    except ValidationError as exc:
        assert exc.field
        return
    for field, v in c.params.to_dict().items():
        if isinstance(v, float):
            assert math.isfinite(v), field


fault_text = st.one_of(
    st.builds(lambda n, kv: n + (":" + ",".join(f"{k}={v}" for k, v in kv) if kv else ""),
              st.one_of(st.sampled_from(list(FAULTS)), st.text(max_size=6)),
              st.lists(st.tuples(st.one_of(st.sampled_from(["std", "signal", "latency", "probability", "friction", "start", "factor", "force", "delta_kg", "start_m"]), st.text(max_size=5)), gain_value), max_size=3)),
    st.text(max_size=20),
)


@FUZZ
@given(spec=fault_text)
def test_fault_parser_only_raises_validation_error(spec):
    try:
        f = parse_fault(spec)
    except ValidationError as exc:
        assert exc.field
        return
    assert f.name in FAULTS


spec_value = st.one_of(st.none(), st.booleans(), st.integers(-5, 5000), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6),
                       st.lists(st.text(max_size=5), max_size=2))
spec_section = st.dictionaries(st.sampled_from(["mass", "friction", "control_dt", "plant_dt", "seed", "k1", "speed_kmh", "nope", "yaw_inertia", "initial_heading"]), spec_value, max_size=3)


@FUZZ
@given(data=st.dictionaries(st.sampled_from(["scenario", "controller", "plant", "tire", "observer", "faults", "gains", "vehicle", "sim", "speed_kmh", "bogus", "path_file"]),
                            st.one_of(spec_value, spec_section), max_size=6))
def test_spec_loader_only_raises_validation_error(data):
    from pathfollow.experiments.case import validate_case

    try:
        case = case_from_mapping(data)
        validate_case(case)
    except ValidationError as exc:
        assert exc.field
        return
