"""Gains files: one or several controllers' parameters, read by ``--gains FILE``.

Format (TOML, ``.toml``; or the same structure as JSON, ``.json``): one table per
controller, named as in ``pathfollow controllers``, holding parameter = value in the
parameter's own units (SI, as ``pathfollow controllers`` lists them)::

    # written by pathfollow tune ...
    [sta-rate]
    k1 = 4.2
    k2 = 1.7

    [stanley]
    k = 6.5

Nothing else is allowed at the top level. An unknown controller, an unknown parameter or
a value its parameter rejects (out of bounds, wrong type) is a ValidationError naming
``<file>: <controller>.<parameter>`` before any run. A command uses the table of each
controller it runs; a controller without a table keeps its defaults, but a file with no
table for any controller the command runs is an error. ``--gain NAME=VALUE`` given on top
changes the file's value (``run``, ``sweep``).
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any, Mapping, Sequence

from pathfollow.errors import ValidationError

GainsTable = dict[str, dict[str, Any]]


def _check_value(where: str, value: Any) -> Any:
    if isinstance(value, bool) or isinstance(value, int) or (isinstance(value, float) and math.isfinite(value)):
        return value
    raise ValidationError(where, value, "must be a finite number or true/false")


def check_gains(gains: Mapping[str, Any], source: str = "gains") -> GainsTable:
    """Validated copy of a gains table: every controller known, every parameter known and accepted by its check."""
    from pathfollow.controllers.registry import controller_class, controller_names

    if not isinstance(gains, Mapping):
        raise ValidationError(source, type(gains).__name__, "must be a table of controller tables")
    out: GainsTable = {}
    for name, table in gains.items():
        if name not in controller_names():
            raise ValidationError(f"{source}: {name}", table, f"unknown controller; known: {', '.join(controller_names())}")
        if not isinstance(table, Mapping):
            raise ValidationError(f"{source}: {name}", table, "must be a table of parameter = value")
        ptype = controller_class(name).params_type
        known = {p["name"] for p in ptype.describe()}
        values = {}
        for key, value in table.items():
            where = f"{source}: {name}.{key}"
            if key not in known:
                raise ValidationError(where, value, f"unknown parameter; known: {', '.join(sorted(known))}")
            values[key] = _check_value(where, value)
        try:
            ptype().replace(**values)
        except ValidationError as exc:  # re-raised naming the file, e.g. "gains.toml: sta-rate.k1"
            raise ValidationError(f"{source}: {exc.field}", exc.value, exc.allowed) from None
        out[name] = values
    return out


def load_gains_file(path: str | Path) -> GainsTable:
    """Read and validate a gains file (``.toml`` or ``.json``)."""
    from pathfollow.io import check_input_file

    p = check_input_file("--gains", path)
    text = p.read_text(encoding="utf-8-sig")
    try:
        data = json.loads(text) if p.suffix.lower() == ".json" else tomllib.loads(text)
    except (ValueError, RecursionError, tomllib.TOMLDecodeError) as exc:  # RecursionError: nested thousands deep
        raise ValidationError("--gains", str(path), f"not valid {'JSON' if p.suffix.lower() == '.json' else 'TOML'}: {exc}") from None
    return check_gains(data, p.name)


def gains_for(table: GainsTable, controllers: Sequence[str], source: str = "--gains") -> GainsTable:
    """The tables of ``controllers``; an error if the file has none of them."""
    hit = {c: dict(table[c]) for c in controllers if c in table}
    if not hit:
        raise ValidationError(source, ", ".join(table), f"the file has no table for {', '.join(controllers)}")
    return hit


def option_gains(path: str | None, controllers: Sequence[str]) -> GainsTable | None:
    """``--gains FILE`` of a command that runs ``controllers``: their tables, or None without the option."""
    if not path:
        return None
    return gains_for(load_gains_file(path), controllers)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # shortest round-trip form
    return str(value)


def gains_toml(gains: Mapping[str, Mapping[str, Any]], header: Sequence[str] = ()) -> str:
    """TOML text of a gains table (validated first), with ``header`` as comment lines."""
    checked = check_gains(gains)
    lines = [f"# {h}" for h in header]
    for name, table in checked.items():
        lines += ["", f"[{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines).lstrip("\n") + "\n"


def write_gains_file(path: str | Path, gains: Mapping[str, Mapping[str, Any]], header: Sequence[str] = ()) -> Path:
    from pathfollow.io import write_text

    p = Path(path)
    if p.suffix.lower() == ".json":
        write_text(p, json.dumps(check_gains(gains), indent=2) + "\n")
    else:
        write_text(p, gains_toml(gains, header))
    return p
