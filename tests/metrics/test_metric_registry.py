"""The metric registry: every metric declared once, the views read it, runs are scored once."""

from __future__ import annotations

import numpy as np
import pytest

from pathfollow.errors import ValidationError
from pathfollow.metrics import iwpei as iw
from pathfollow.metrics import registry as reg
from pathfollow.metrics.summary import compute_metrics, renormalise
from pathfollow.params.vehicle import C_CLASS


def _trace(n=801, dt=0.01, amp=0.1, steer=0.05):
    tt = np.arange(n) * dt
    z = np.zeros(n)
    return {
        "t": tt, "x": 20 * tt, "y": z, "yaw": z, "lateral_error": amp * np.sin(tt), "yaw_rate": 0.02 * np.cos(tt),
        "yaw_rate_ref": z, "steer": steer * np.sin(2 * tt), "heading_error": 0.01 * np.sin(tt), "beta": -0.02 * np.ones(n),
        "ay": 3.0 * np.sin(tt), "step_time_us": np.full(n, 40.0),
    }


def test_every_metric_key_is_declared_once_with_unit_and_description():
    m = compute_metrics(_trace(), vehicle=C_CLASS, control_dt=0.01)
    trace_specs = [s.name for s in reg.METRICS.values() if s.source == "trace"]
    assert list(m) == trace_specs
    for spec in reg.METRICS.values():
        assert spec.unit and spec.description and spec.aggregate in reg.AGGREGATES
    names = [d["name"] for d in reg.describe_metrics()]
    assert len(names) == len(set(names))


def test_views_name_registered_metrics_and_keep_the_table_contracts():
    from pathfollow.experiments.compare import TABLE_COLUMNS
    from pathfollow.experiments.sweep import SCALAR_METRICS

    for name, cols in reg.VIEWS.items():
        assert all(c in reg.METRICS for c in cols), name
    # the columns users script against stay as they were, in order; new ones come beside them
    assert TABLE_COLUMNS[:11] == ("controller", "status", "iwpei", "iate", "iape", "iasa", "max_abs_lateral_error_m", "rms_lateral_error_m",
                                  "steer_tv_per_s", "cone_hits", "step_time_median_us")
    assert {"verdict", "verdict_reason", "iwpei_pct"} <= set(TABLE_COLUMNS)
    assert SCALAR_METRICS[:4] == ("iwpei", "iate", "iape", "iasa") and "sim_time_s" in SCALAR_METRICS and "iwpei_pct" in SCALAR_METRICS
    with pytest.raises(ValidationError, match="unknown view"):
        reg.view("nope")
    with pytest.raises(ValidationError, match="unknown metric"):
        reg._check_views({"bad": ("iwpei", "no_such_metric")})


def test_a_bad_spec_is_refused():
    with pytest.raises(ValidationError, match="aggregate"):
        reg.MetricSpec("x", "m", "x", "average", lambda s, m: 0.0)


def test_a_registered_metric_appears_in_every_run():
    spec = reg.register_metric(reg.MetricSpec("mean_abs_steer_rad", "rad", "mean |steer|", "integral",
                                              lambda s, m: m["iasa"] / m["duration_s"]))
    try:
        m = compute_metrics(_trace(), vehicle=C_CLASS, control_dt=0.01)
        assert m["mean_abs_steer_rad"] == pytest.approx(np.trapezoid(np.abs(_trace()["steer"]), _trace()["t"]) / 8.0)
        with pytest.raises(ValidationError, match="already registered"):
            reg.register_metric(spec)
    finally:
        reg.METRICS.unregister("mean_abs_steer_rad")
    assert "mean_abs_steer_rad" not in compute_metrics(_trace(), vehicle=C_CLASS, control_dt=0.01)


def test_renormalise_equals_scoring_the_trace_with_the_shared_normalisers():
    a, b = _trace(), _trace(amp=0.4, steer=0.09)
    ne, nd = iw.comparison_normalisers([a, b])
    own = compute_metrics(a, vehicle=C_CLASS, control_dt=0.01)
    full = compute_metrics(a, vehicle=C_CLASS, control_dt=0.01, norm_error=ne, norm_steer=nd)
    re = renormalise(own, ne, nd)
    assert re == full  # bit for bit, every key
    assert re["iwpei"] != own["iwpei"] and re["iwpei_norm_error"] == ne
    zero = dict(a, lateral_error=np.zeros(801), yaw_rate=np.zeros(801), steer=np.zeros(801))
    assert renormalise(compute_metrics(zero, vehicle=C_CLASS, control_dt=0.01), 0.0, 0.0)["iwpei"] is None


def test_compare_scores_each_run_once_and_matches_a_full_rescore(monkeypatch):
    from pathfollow.experiments import case as case_mod
    from pathfollow.experiments.case import Case
    from pathfollow.experiments.compare import compare
    from pathfollow.metrics import summary
    from pathfollow.sim.config import SimConfig

    calls = []
    original = summary.compute_metrics

    def counting(*args, **kw):
        calls.append(kw.get("norm_error"))
        return original(*args, **kw)

    monkeypatch.setattr(summary, "compute_metrics", counting)
    base = Case(scenario="slalom", plant="linear-single-track", observer=None, sim=SimConfig(duration=4.0, initial_offset=0.3))
    comp = compare(base, ["stanley", "pure-pursuit"])
    assert len(calls) == 2 and calls == [None, None]  # once per run, in the run itself
    assert comp.norm_error > 0 and comp.norm_steer > 0
    for o in comp.outputs:
        again = case_mod.score(o.case, o.result, o.cones, norm_error=comp.norm_error, norm_steer=comp.norm_steer)
        assert {k: v for k, v in again.items() if k != "controller_stats"} == {k: v for k, v in o.metrics.items() if k != "controller_stats"}
