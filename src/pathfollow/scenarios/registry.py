"""Registry of named scenarios: lazy lookup, parameter checking, caching.

Builder modules are imported only when one of their scenarios is asked for.
Building is deterministic, so a scenario is cached per (name, resolved
parameters): asking twice returns the same object.
"""

from __future__ import annotations

import functools
import importlib
from typing import Any

from pathfollow.errors import ValidationError
from pathfollow.scenarios.base import Scenario, ScenarioBuilder

# name -> module that defines it in its BUILDERS dict
_MODULES: dict[str, str] = {
    "handling": "pathfollow.scenarios.handling",
    "iso3888-1": "pathfollow.scenarios.iso3888",
    "iso3888-2": "pathfollow.scenarios.iso3888",
    "dlc-120": "pathfollow.scenarios.iso3888",
    "circle": "pathfollow.scenarios.library",
    "slalom": "pathfollow.scenarios.library",
    "straight": "pathfollow.scenarios.library",
    "curvy": "pathfollow.scenarios.library",
}


def scenario_names() -> list[str]:
    return list(_MODULES)


def _builder(name: str) -> ScenarioBuilder:
    if not isinstance(name, str) or name not in _MODULES:
        raise ValidationError("scenario", name, f"unknown scenario; known: {', '.join(_MODULES)}")
    module = importlib.import_module(_MODULES[name])
    return module.BUILDERS[name]


@functools.lru_cache(maxsize=64)
def _build_cached(name: str, frozen_params: tuple[tuple[str, Any], ...]) -> Scenario:
    return _builder(name).build(**dict(frozen_params))


def get_scenario(name: str, **params: Any) -> Scenario:
    """Scenario ``name`` built with ``params`` (defaults for the rest); cached."""
    resolved = _builder(name).resolve(params)
    return _build_cached(name, tuple(sorted(resolved.items())))


def describe_scenarios() -> list[dict[str, Any]]:
    """Name, version, description and parameters (default, unit, doc) of every scenario."""
    out = []
    for name in _MODULES:
        b = _builder(name)
        out.append({
            "name": b.name,
            "version": b.version,
            "description": b.description,
            "parameters": [{"name": p.name, "default": p.default, "unit": p.unit, "doc": p.doc} for p in b.parameters],
        })
    return out
