"""The shared controller conformance suite (pathfollow.testing) over every registered controller.

One test per (controller, check), so a failure names both. What to expect of a
controller (slow set-up, known failures and why) is declared on its class
(``Controller.tags``), not here; a known failure is a strict xfail, so an entry
that starts to pass fails the suite until it is removed.
"""

from __future__ import annotations

import pytest

from pathfollow.controllers.base import ControllerTags
from pathfollow.controllers.registry import CONTROLLERS, controller_class, controller_names
from pathfollow.controllers.stanley import Stanley
from pathfollow.testing import CONTROLLER_CHECKS, check_controller, controller_checks

ALL = controller_names()
CHECK_NAMES = [fn.__name__.removeprefix("check_") for fn in CONTROLLER_CHECKS]


def _params():
    out = []
    for name in ALL:
        cls = controller_class(name)  # an import failure is an error here, never a skip
        for check in CHECK_NAMES:
            marks = [pytest.mark.slow] if cls.tags.slow_setup else []
            reason = cls.tags.known_failures.get(check)
            if reason is not None:
                marks.append(pytest.mark.xfail(strict=True, raises=AssertionError, reason=reason))
            out.append(pytest.param(name, check, marks=marks, id=f"{name}-{check}"))
    return out


@pytest.mark.parametrize("name,check", _params())
def test_conformance(name, check):
    cls = controller_class(name)
    (c,) = [c for c in controller_checks(cls) if c.name == check]
    c.run()


@pytest.mark.parametrize("name", ALL)
def test_registry_entry_matches_class(name):
    cls = controller_class(name)
    assert cls.name == name
    module, clsname = CONTROLLERS.target(name).split(":")
    assert cls.__module__ == module and cls.__name__ == clsname
    assert set(cls.tags.known_failures) <= set(CHECK_NAMES), "known_failures names a check that does not exist"


def test_every_registered_controller_is_importable():
    failed = {}
    for name in ALL:  # every registered name resolves to its class (a lazy target imports here)
        try:
            controller_class(name)
        except Exception as exc:  # noqa: BLE001 - reported by name
            failed[name] = f"{type(exc).__name__}: {exc}"
    assert not failed, f"registered controllers that fail to import: {failed}"
    assert {"pure-pursuit", "stanley", "smc", "sta", "sta-literal", "lqr", "mpc", "mpc-ipopt", "ltv-mpc"} <= set(ALL)


def test_check_controller_passes_a_conforming_controller():
    check_controller("stanley")


class ClaimsAFailure(Stanley):
    """Stanley handles non-finite input; claiming it does not is a stale entry."""

    tags = ControllerTags(known_failures={"non_finite_input_gives_defined_command": "claimed"})


class ClaimsAnUnknownCheck(Stanley):
    tags = ControllerTags(known_failures={"no_such_check": "typo"})


def test_a_known_failure_that_passes_is_reported():
    with pytest.raises(AssertionError, match="passes check 'non_finite_input_gives_defined_command'.*remove it"):
        check_controller(ClaimsAFailure)
    with pytest.raises(AssertionError, match="unknown checks.*no_such_check"):
        check_controller(ClaimsAnUnknownCheck)
