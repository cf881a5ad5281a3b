"""Scenario: a named, versioned reference path with optional cones.

A scenario is what a test engineer sets up on the proving ground: the line to
drive (a :class:`~pathfollow.paths.reference_path.ReferencePath` with its speed
profile) and, for lane changes, the cones that mark the lanes. It records the
parameters that built it, so a result can always be traced back to the exact
geometry. Builders live in the other modules of this package and are looked up
by name in :mod:`pathfollow.scenarios.registry`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

import numpy as np

from pathfollow.errors import ValidationError, unknown_name
from pathfollow.params.base import finite, in_range
from pathfollow.paths.reference_path import ReferencePath

CONE_SIDES = ("left", "right")


@dataclasses.dataclass(frozen=True)
class SpeedRule:
    """A course's speed rule (ISO 3888, docs/paper-notes.md 6.2): between the entry line ``entry_x`` and
    the exit line ``exit_x`` (m, world x of the CG) the forward speed ``vx`` stays within ``tolerance``
    (m/s) of the test speed ``speed`` (m/s, the scenario's); ``standard`` names where the rule comes from."""

    entry_x: float
    exit_x: float
    speed: float
    tolerance: float
    standard: str

    def __post_init__(self) -> None:
        for name in ("entry_x", "exit_x", "speed", "tolerance"):
            finite(f"speed_rule.{name}", getattr(self, name))
        if not self.exit_x > self.entry_x:
            raise ValidationError("speed_rule.exit_x", self.exit_x, f"must lie beyond entry_x ({self.entry_x:g} m)")
        if not self.tolerance > 0.0:
            raise ValidationError("speed_rule.tolerance", self.tolerance, "must be positive (m/s)")


@dataclasses.dataclass(frozen=True, eq=False)
class Cones:
    """Cone positions (m, world frame) with the side of the lane they mark.

    ``side`` is 'left' or 'right' seen in the direction of travel; ``gate`` is
    the index of the cone gate (lane section) a cone belongs to and
    ``section`` the ISO section number (1-based) of that lane. ``speed_rule``: the
    course's speed rule where the scenario declares one (the ISO 3888 courses), judged
    with the cones (metrics ``course_speed_error_mps``, ``speed_kept``); None elsewhere.
    """

    x: np.ndarray
    y: np.ndarray
    side: np.ndarray
    gate: np.ndarray
    section: np.ndarray
    speed_rule: SpeedRule | None = None

    def __post_init__(self) -> None:
        n = np.shape(self.x)[0]
        for name in ("x", "y", "side", "gate", "section"):
            arr = getattr(self, name)
            if np.shape(arr) != (n,):
                raise ValidationError(f"cones.{name}", np.shape(arr), f"must have shape ({n},)")
        if not (np.all(np.isfinite(self.x)) and np.all(np.isfinite(self.y))):
            raise ValidationError("cones", "non-finite", "cone positions must be finite")
        bad = set(np.unique(self.side)) - set(CONE_SIDES)
        if bad:
            raise ValidationError("cones.side", sorted(bad), "must be 'left' or 'right'")
        for name in ("x", "y", "side", "gate", "section"):
            getattr(self, name).setflags(write=False)

    def __len__(self) -> int:
        return int(self.x.shape[0])

    def on_path(self, path):
        """``path`` with these cones as the points its car's body must clear (``ReferencePath.obstacles``), where
        a controller reads them; a path that has obstacles already keeps its own."""
        if path.obstacles is not None:
            return path
        return path.with_obstacles(np.column_stack((np.asarray(self.x, dtype=float), np.asarray(self.y, dtype=float))))

    @classmethod
    def from_csv(cls, filename) -> "Cones":
        """Cones from a CSV with columns x, y, side ('left'/'right') and optional gate, section (as ``scenario export`` writes them)."""
        import csv

        from pathfollow.io import check_input_file

        path = check_input_file("--cones", filename)
        try:
            with path.open(newline="", encoding="utf-8-sig") as fh:
                rows = [{k.strip().lower(): (v or "").strip() for k, v in r.items() if k} for r in csv.DictReader(fh)]
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise ValidationError("--cones", str(filename), f"cannot be read as CSV text ({exc})") from None
        if rows and not {"x", "y", "side"} <= set(rows[0]):
            raise ValidationError(f"{path.name}: columns", sorted(rows[0]), "need x, y, side and optionally gate, section")
        cols: dict[str, list] = {"x": [], "y": [], "side": [], "gate": [], "section": []}
        for line_no, r in enumerate(rows, start=2):
            try:
                cols["x"].append(float(r["x"]))
                cols["y"].append(float(r["y"]))
                cols["gate"].append(int(float(r.get("gate") or 0)))
                cols["section"].append(int(float(r.get("section") or 1)))
            except ValueError:
                raise ValidationError(f"{path.name}: line {line_no}", r, "x, y must be numbers, gate and section whole numbers") from None
            cols["side"].append(r["side"].lower())
        return cls.from_lists(cols["x"], cols["y"], cols["side"], cols["gate"], cols["section"])

    @classmethod
    def from_lists(cls, x, y, side, gate, section, speed_rule: SpeedRule | None = None) -> "Cones":
        return cls(np.asarray(x, dtype=float), np.asarray(y, dtype=float), np.asarray(side, dtype="<U5"), np.asarray(gate, dtype=int), np.asarray(section, dtype=int),
                   speed_rule)


@dataclasses.dataclass(frozen=True, eq=False)
class Scenario:
    """A reference path (with speed profile), optional cones and the parameters that built it."""

    name: str
    version: str
    description: str
    path: ReferencePath
    default_speed_kmh: float
    params: dict[str, Any]
    closed: bool
    cones: Cones | None = None

    def __post_init__(self) -> None:
        if self.closed != self.path.closed:
            raise ValidationError("scenario.closed", self.closed, f"must match the path (path.closed={self.path.closed})")

    def cones_frame(self):
        """Cones as a DataFrame with columns x, y, side, gate, section (empty if none)."""
        import pandas as pd

        if self.cones is None:
            return pd.DataFrame({"x": np.zeros(0), "y": np.zeros(0), "side": np.zeros(0, dtype="<U5"), "gate": np.zeros(0, dtype=int), "section": np.zeros(0, dtype=int)})
        c = self.cones
        return pd.DataFrame({"x": np.array(c.x), "y": np.array(c.y), "side": np.array(c.side), "gate": np.array(c.gate), "section": np.array(c.section)})


@dataclasses.dataclass(frozen=True)
class ScenarioParam:
    """One parameter of a scenario builder: default, unit and meaning."""

    name: str
    default: Any
    unit: str
    doc: str
    low: float | None = None  # inclusive bounds checked before building; None = unbounded
    high: float | None = None
    integer: bool = False

    def check(self, scenario: str, value: Any) -> Any:
        """``value`` checked with the package's one validation vocabulary (params.base)."""
        field = f"{scenario}.{self.name}"
        if isinstance(value, (np.integer, np.floating)):
            value = value.item()
        value = finite(field, value)
        if self.integer:
            if value != int(value):
                raise ValidationError(field, value, "must be a whole number")
            value = int(value)
        if self.low is not None or self.high is not None:
            low = -math.inf if self.low is None else self.low
            high = math.inf if self.high is None else self.high
            in_range(low, high)(field, value)
        return value


@dataclasses.dataclass(frozen=True)
class ScenarioBuilder:
    """How to build one named scenario; ``build(**params)`` gets every parameter, checked."""

    name: str
    version: str
    description: str
    parameters: tuple[ScenarioParam, ...]
    build: Callable[..., Scenario]

    def resolve(self, params: dict[str, Any]) -> dict[str, Any]:
        known = {p.name: p for p in self.parameters}
        for key, value in params.items():
            if key == "speed_kmh" and key not in known:
                raise ValidationError(f"{self.name}.speed_kmh", value, f"{self.name} has its own speed profile (see `pathfollow scenario export {self.name}`): "
                                      "a constant speed (--speed-kmh) does not apply to it")
            if key not in known:
                raise unknown_name(f"{self.name}.{key}", value, "parameter", known, sort=True, name=key)
        return {p.name: p.check(self.name, params.get(p.name, p.default)) for p in self.parameters}
