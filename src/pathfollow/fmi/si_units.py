"""A unit as pathfollow writes it (``m/s^2``, ``1/rad^2``, ``m^0.5/s^1.5``, ``-``) as an FMI 2.0 ``<Unit>``.

Source: FMI 2.0.4 standard, section 2.2.2 "Definition of Units (UnitDefinitions)": a unit is
``factor * (kg^kg * m^m * s^s * A^A * K^K * mol^mol * cd^cd * rad^rad) + offset`` with
**integer** exponents in its ``<BaseUnit>`` (xs:int in fmi2Unit.xsd). A unit text is read here
as a product of powers of ``kg, m, s, rad`` (and ``us`` = 1e-6 s), numerator ``/`` denominator,
each power ``NAME``, ``NAME^E`` or ``NAME`` followed by digits (``m/s2``). ``-`` and ``1`` are
dimensionless (a ``<BaseUnit/>`` with every exponent 0).

A unit with a non-integer exponent (the super-twisting gains: ``m^0.5/s^1.5``) cannot be written
as a ``<BaseUnit>``: :func:`base_unit` returns its exponents anyway and :func:`fmi_exponents`
``None`` for it, so the FMU declares the unit by name without a ``<BaseUnit>`` (the standard's
"unit not related to SI"), its exponents left in the variable's description.
"""

from __future__ import annotations

import re
from fractions import Fraction

BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")  # the order of fmi2Unit.xsd's BaseUnit attributes
_SYMBOLS = {"kg": ("kg", 1.0), "m": ("m", 1.0), "s": ("s", 1.0), "rad": ("rad", 1.0), "us": ("s", 1e-6)}
_POWER = re.compile(r"^(kg|rad|us|m|s)(?:\^?(-?\d+(?:\.\d+)?))?$")
DIMENSIONLESS = "1"


def unit_name(text: str) -> str:
    """The name an FMU declares for ``text``: pathfollow's ``-`` (no unit) is ``1``; ``m/s2`` is ``m/s^2``."""
    text = text.strip()
    if text in ("-", "", "1"):
        return DIMENSIONLESS
    return re.sub(r"(?<=[a-z])(\d)", r"^\1", text) if "^" not in text else text


def base_unit(text: str) -> tuple[dict[str, Fraction], float]:
    """``text``'s exponents of the SI base units (those not 0) and its factor; ValueError on a unit it cannot read."""
    name = unit_name(text)
    exponents: dict[str, Fraction] = {}
    factor = 1.0
    if name == DIMENSIONLESS:
        return exponents, factor
    parts = name.split("/")
    if len(parts) > 2:
        raise ValueError(f"unit {text!r}: at most one '/'")
    for sign, part in zip((1, -1), parts):
        for token in filter(None, re.split(r"[*·\s]+", part)):
            if token == "1":
                continue
            match = _POWER.match(token)
            if match is None:
                raise ValueError(f"unit {text!r}: cannot read {token!r} (powers of kg, m, s, rad, us)")
            base, scale = _SYMBOLS[match.group(1)]
            power = Fraction(match.group(2) or "1") * sign
            exponents[base] = exponents.get(base, Fraction(0)) + power
            factor *= scale ** float(power)
    return {k: v for k, v in exponents.items() if v != 0}, factor


def fmi_exponents(text: str) -> dict[str, str] | None:
    """The ``<BaseUnit>`` attributes of ``text`` (exponent and, unless 1, ``factor``), or None where an exponent is not an integer."""
    exponents, factor = base_unit(text)
    if any(v.denominator != 1 for v in exponents.values()):
        return None
    attrib = {k: str(int(exponents[k])) for k in BASE if k in exponents}
    if factor != 1.0:
        attrib["factor"] = repr(factor)
    return attrib
