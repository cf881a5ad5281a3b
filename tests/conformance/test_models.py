"""The shared model conformance suite (pathfollow.testing) over every registered vehicle model.

One test per (model, check), so a failure names both; known failures are declared
on the model (``VehicleModel.tags``) and run as strict xfails.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pathfollow.models.registry import get_model, model_names
from pathfollow.testing import MODEL_CHECKS, check_model, model_checks

NAMES = model_names()
CHECK_NAMES = [fn.__name__.removeprefix("check_") for fn in MODEL_CHECKS]


def _params():
    out = []
    for name in NAMES:
        tags = get_model(name).tags
        for check in CHECK_NAMES:
            reason = tags.known_failures.get(check)
            marks = [pytest.mark.xfail(strict=True, raises=AssertionError, reason=reason)] if reason else []
            out.append(pytest.param(name, check, marks=marks, id=f"{name}-{check}"))
    return out


@pytest.mark.parametrize("name,check", _params())
def test_conformance(name, check):
    (c,) = [c for c in model_checks(get_model(name)) if c.name == check]
    c.run()


def test_all_models_registered_and_complete():
    assert set(NAMES) == {"linear-single-track", "nonlinear-single-track", "dual-track", "kinematic-single-track"}
    for name in NAMES:
        assert get_model(name).name == name
        check_model(name)


def _with(model, **kw):
    return dataclasses.replace(model, **kw)


def test_an_impure_rhs_is_caught():
    model = get_model("linear-single-track")
    inner = model.derivative

    def mutating(t, x, u, p):
        d = inner(t, x, u, p)
        x[0] += 1.0
        return d

    mutating.__module__ = "__main__"
    with pytest.raises(AssertionError, match="fails check 'rhs_pure'.*mutated"):
        check_model(_with(model, derivative=mutating, tags=dataclasses.replace(model.tags, known_failures={})))


def test_a_wrong_external_force_response_is_caught():
    model = get_model("dual-track")
    inner = model.derivative

    def halved(t, x, u, p):
        d = inner(t, x, u, p).copy()
        d[model.state_index("yaw_rate")] *= 0.5
        return d

    halved.__module__ = "__main__"
    with pytest.raises(AssertionError, match="fails check 'reference_derivative_under_external_load'"):
        check_model(_with(model, derivative=halved, derivative_into=None))


def test_a_fixed_known_failure_must_be_removed():
    model = get_model("dual-track")  # passes standstill_steer_does_not_move
    claims = _with(model, tags=dataclasses.replace(model.tags, known_failures={"standstill_steer_does_not_move": "claimed"}))
    with pytest.raises(AssertionError, match="passes check 'standstill_steer_does_not_move'.*remove it"):
        check_model(claims)


def test_state_grid_includes_standstill():
    from pathfollow.testing.model_checks import pack, state_grid

    model = get_model("dual-track")
    speeds = {float(x[model.state_index("vx")]) for x, _ in state_grid(model, pack(model))}
    assert 0.0 in speeds and 1e-3 in speeds
    assert np.isfinite(sorted(speeds)).all()
