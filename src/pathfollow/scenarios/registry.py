"""Registry of named scenarios: lazy lookup, parameter checking, caching.

Builder modules are imported only when one of their scenarios is asked for.
Building is deterministic, so a scenario is cached per (name, resolved
parameters): asking twice returns the same object.
"""

from __future__ import annotations

import functools
from typing import Any

from pathfollow.registry import Registry
from pathfollow.scenarios.base import Scenario, ScenarioBuilder

# name -> the module whose BUILDERS table defines it
SCENARIOS: Registry[ScenarioBuilder] = Registry("scenario", {
    "handling": "pathfollow.scenarios.handling:BUILDERS",
    "iso3888-1": "pathfollow.scenarios.iso3888:BUILDERS",
    "iso3888-2": "pathfollow.scenarios.iso3888:BUILDERS",
    "dlc-120": "pathfollow.scenarios.dlc120:BUILDERS",
    "circle": "pathfollow.scenarios.library:BUILDERS",
    "slalom": "pathfollow.scenarios.library:BUILDERS",
    "straight": "pathfollow.scenarios.library:BUILDERS",
    "curvy": "pathfollow.scenarios.library:BUILDERS",
    "corner": "pathfollow.scenarios.library:BUILDERS",
})


def scenario_names() -> list[str]:
    return SCENARIOS.names()


def _builder(name: str) -> ScenarioBuilder:
    return SCENARIOS[name]


@functools.lru_cache(maxsize=64)
def _build_cached(name: str, frozen_params: tuple[tuple[str, Any], ...]) -> Scenario:
    return with_cones_on_path(_builder(name).build(**dict(frozen_params)))


def with_cones_on_path(scenario: Scenario) -> Scenario:
    """The scenario with its cones also on its path (:meth:`Cones.on_path`), where a controller can read them."""
    if scenario.cones is None:
        return scenario
    import dataclasses

    path = scenario.cones.on_path(scenario.path)  # (a path with obstacles of its own keeps them)
    return scenario if path is scenario.path else dataclasses.replace(scenario, path=path)


def get_scenario(name: str, **params: Any) -> Scenario:
    """Scenario ``name`` built with ``params`` (defaults for the rest); cached."""
    resolved = _builder(name).resolve(params)
    return _build_cached(name, tuple(sorted(resolved.items())))


def describe_scenarios() -> list[dict[str, Any]]:
    """Name, version, description and parameters (default, unit, doc) of every scenario."""
    out = []
    for name in SCENARIOS:
        b = _builder(name)
        out.append({
            "name": b.name,
            "version": b.version,
            "description": b.description,
            "parameters": [{"name": p.name, "default": p.default, "unit": p.unit, "doc": p.doc} for p in b.parameters],
        })
    return out
