"""Registry of sideslip observers by name; modules are imported on first use only."""

from __future__ import annotations

from pathfollow.observers.base import SideslipObserver
from pathfollow.registry import Registry

OBSERVERS: Registry[type[SideslipObserver]] = Registry("observer", {
    "sto": "pathfollow.observers.sideslip:SuperTwistingSideslipObserver",
    "rear-axle": "pathfollow.observers.rear_axle:RearAxleSideslipObserver",
})


def make_observer(name: str = "sto", params: dict | None = None) -> SideslipObserver:
    """Build a registered observer with its default parameters changed by ``params``."""
    cls = OBSERVERS[name]
    base = cls.params_type()
    return cls(base.replace(**params) if params else base)
