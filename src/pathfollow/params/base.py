"""Frozen, validated parameter objects.

Every tunable in pathfollow is a field of a frozen dataclass declared with
:func:`param`, which carries its unit, a one-line description and a check.
The checks run at construction, so a bad value fails before any work starts,
with an error naming the field. ``replace`` and ``to_dict`` make sweeps by
name trivial, as scikit-learn's ``set_params`` does for estimators.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import numbers
from typing import Any, Callable, ClassVar, NamedTuple, TypeVar

from pathfollow.errors import ValidationError, unknown_name

T = TypeVar("T", bound="Params")

Check = Callable[[str, Any], Any]

# The one validation vocabulary: a check takes (field name, value), raises a
# ValidationError naming both, and returns the value (as a float for the number checks). It is used by
# ``param(..., check)`` and directly (``positive("--mass", value)``).


def positive(name: str, value: Any) -> float:
    if not _is_real(value) or not value > 0.0:
        raise ValidationError(name, value, "must be a finite number > 0")
    return float(value)


def non_negative(name: str, value: Any) -> float:
    if not _is_real(value) or value < 0.0:
        raise ValidationError(name, value, "must be a finite number >= 0")
    return float(value)


def finite(name: str, value: Any) -> float:
    if not _is_real(value):
        raise ValidationError(name, value, "must be a finite number")
    return float(value)


def in_range(low: float, high: float, *, low_open: bool = False, high_open: bool = False) -> Check:
    def check(name: str, value: Any) -> float:
        ok = _is_real(value)
        if ok:
            ok = (value > low if low_open else value >= low) and (value < high if high_open else value <= high)
        if not ok:
            lb = "(" if low_open else "["
            hb = ")" if high_open else "]"
            raise ValidationError(name, value, f"must be in {lb}{low}, {high}{hb}")
        return float(value)

    return check


def plausible(low: float, high: float, unit: str, reason: str, mixup: Callable[[float], str] | None = None, *,
              low_open: bool = False, high_open: bool = False) -> Check:
    """:func:`in_range` for a physical field: outside it, the error says first which unit mix-up the
    value looks like (``mixup(value)``, e.g. "25 rad/s is 1432 deg/s: give rad/s"), then the range."""

    def check(name: str, value: Any) -> float:
        if not _is_real(value):
            raise ValidationError(name, value, "must be a finite number")
        if not ((value > low if low_open else value >= low) and (value < high if high_open else value <= high)):
            hint = mixup(float(value)) if mixup is not None else ""
            span = f"{'(' if low_open else '['}{low:.4g}, {high:.4g}{')' if high_open else ']'} {unit}"
            raise ValidationError(name, value, f"{hint + '; ' if hint else ''}must be in {span} ({reason})")
        return float(value)

    return check


def integer_at_least(low: int) -> Check:
    """An integer (not a bool) >= ``low``; returns it unchanged (an int)."""

    def check(name: str, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValidationError(name, value, f"must be an integer >= {low}")
        return value

    return check


def integer_in(low: int, high: int, reason: str = "") -> Check:
    """An integer (not a bool) in [low, high]: a size-like parameter (grid points, horizon, iterations)."""

    def check(name: str, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise ValidationError(name, value, f"must be an integer in [{low}, {high}]" + (f" ({reason})" if reason else ""))
        return value

    return check


def one_of(choices: tuple[str, ...]) -> Check:
    """One of the names ``choices`` (a str)."""

    def check(name: str, value: Any) -> str:
        if not isinstance(value, str) or value not in choices:
            raise ValidationError(name, value, "must be one of " + ", ".join(repr(c) for c in choices))
        return value

    return check


positive_int = integer_at_least(1)
non_negative_int = integer_at_least(0)


def instance_of(name: str, value: Any, cls: type | tuple[type, ...], what: str) -> Any:
    """``value`` if it is a ``cls``, else a ValidationError saying ``what`` is expected."""
    if not isinstance(value, cls):
        raise ValidationError(name, type(value).__name__, f"must be {what}")
    return value


def name_list(name: str, value: Any, *, allow_empty: bool = False) -> list[str]:
    """A list or tuple of non-empty names (str), as a list."""
    if isinstance(value, str) or not isinstance(value, (list, tuple)) or not all(isinstance(v, str) and v and "\x00" not in v for v in value):
        raise ValidationError(name, value, "must be a list of names (non-empty str)")
    if not value and not allow_empty:
        raise ValidationError(name, value, "give at least one name")
    return list(value)


def number_list(name: str, value: Any, check: Check = finite) -> list[float]:
    """A non-empty list or tuple of numbers, each passing ``check``."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)) or not value:
        raise ValidationError(name, value, "must be a non-empty list of numbers")
    return [check(f"{name}[{i}]", v) for i, v in enumerate(value)]


def worker_count(name: str, value: Any) -> int:
    """Worker processes: an integer in [1, 256]."""
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 256:
        raise ValidationError(name, value, "must be an integer in [1, 256]")
    return value


def boolean(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ValidationError(name, value, "must be true or false")
    return value


def _is_real(value: Any) -> bool:
    """A finite real number: Python's int and float, and numpy's scalars (np.int64 was refused as
    "must be a finite number"); never a bool (numpy's neither)."""
    if isinstance(value, bool) or type(value).__name__ == "bool_" or not isinstance(value, numbers.Real):
        return False
    return math.isfinite(value)


def param(default: Any, unit: str, doc: str, check: Check | None = finite) -> Any:
    """Declare a parameter field with its unit, description and validity check."""
    return dataclasses.field(default=default, metadata={"unit": unit, "doc": doc, "check": check})


class Tunable(NamedTuple):
    """One dimension of a parameter object's search space for tuning (``pathfollow tune``):
    the field ``name`` searched in [low, high], on a log scale when ``log`` (then low > 0)."""

    name: str
    low: float
    high: float
    log: bool = False


@dataclasses.dataclass(frozen=True)
class Params:
    """Base of all parameter objects: frozen, validated, replaceable by name."""

    kind: ClassVar[str] = "params"
    #: what ``pathfollow tune`` searches, declared beside the fields (empty: not tunable)
    search_space: ClassVar[tuple[Tunable, ...]] = ()

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            self._check_field(f, getattr(self, f.name))
        self.validate()

    def _check_field(self, f: dataclasses.Field, value: Any) -> None:
        """``value`` checked as field ``f`` and stored (a float field's int as a float)."""
        check = f.metadata.get("check")
        if check is not None:
            # ints (and numpy's real scalars) are accepted where floats are expected; store Python floats,
            # so the parameters stay JSON (a case's key and record) whatever the caller computed them with
            if _is_real(value) and not isinstance(value, (int, float)) or isinstance(value, int) and not isinstance(value, bool):
                if f.type in ("float", float):
                    value = float(value)
            check(f"{self.kind}.{f.name}", value)
        object.__setattr__(self, f.name, value)

    def validate(self) -> None:
        """Cross-field checks; override in subclasses."""

    def replace(self: T, **changes: Any) -> T:
        """A copy with ``changes``: each changed field checked as at construction, then the cross-field
        checks (the unchanged fields were checked when ``self`` was made; an episode's reset changes 3 of 26)."""
        fields = {f.name: f for f in dataclasses.fields(self)}
        for key, value in changes.items():
            if key not in fields:
                raise unknown_name(f"{self.kind}.{key}", value, "parameter", set(fields), sort=True, name=key)
            if not fields[key].init:
                return dataclasses.replace(self, **changes)  # dataclasses' own error
        new = copy.copy(self)
        for key, value in changes.items():
            new._check_field(fields[key], value)
        new.validate()
        return new

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """Name, default, unit and description of every parameter."""
        out = []
        for f in dataclasses.fields(cls):
            out.append({"name": f.name, "default": f.default, "unit": f.metadata.get("unit", ""), "doc": f.metadata.get("doc", "")})
        return out

    @classmethod
    def from_dict(cls: type[T], data: dict[str, Any]) -> T:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise unknown_name(f"{cls.kind}.{unknown[0]}", data[unknown[0]], "parameter", names, sort=True, name=unknown[0])
        return cls(**data)
