"""Errors raised for bad input, before any work starts."""

from __future__ import annotations

from typing import Any


class ValidationError(ValueError):
    """Bad user input. The message names the field, the value and what is allowed."""

    def __init__(self, field: str, value: Any, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"invalid {field}={value!r}: {allowed}")


def require_finite(field: str, value: float) -> float:
    import math

    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValidationError(field, value, "must be a number") from None
    if not math.isfinite(v):
        raise ValidationError(field, value, "must be finite")
    return v


def require_positive(field: str, value: float) -> float:
    v = require_finite(field, value)
    if v <= 0.0:
        raise ValidationError(field, value, "must be > 0")
    return v


def require_non_negative(field: str, value: float) -> float:
    v = require_finite(field, value)
    if v < 0.0:
        raise ValidationError(field, value, "must be >= 0")
    return v


def require_range(field: str, value: float, low: float, high: float, *, low_open: bool = False) -> float:
    v = require_finite(field, value)
    if (v <= low if low_open else v < low) or v > high:
        bracket = "(" if low_open else "["
        raise ValidationError(field, value, f"must be in {bracket}{low}, {high}]")
    return v
