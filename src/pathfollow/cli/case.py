"""The case options of run, compare, robustness and sweep, generated from the case fields' declaration.

:data:`pathfollow.experiments.case_fields.FIELDS` holds each option's spelling, dest, default,
help and check, and the cross-field rules; here the options are added to a parser
(:func:`add_case_options`) and read back into a case (:func:`case_from_args`): what only the
command line does (NAME=VALUE lists, ``none`` for no observer, degrees, ``cones.csv`` beside
the path, a gains file) is read here, the rest goes through the declaration's checks and rules.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from pathfollow.cli.args import assignments, lanelet_ids
from pathfollow.errors import ValidationError
from pathfollow.experiments import case_fields as cf
from pathfollow.numeric_text import number, integer

_REPEATABLE = (cf.TEXTS, cf.NUMBERS, cf.SPECS)  # NAME=VALUE or fault options, given once per value


def _argparse_keywords(f: cf.CaseField) -> dict[str, Any]:
    keywords: dict[str, Any] = {"dest": f.option_dest, "help": f.help, **f.cli}
    if f.kind == cf.SWITCH:
        keywords["action"] = "store_true"
    elif f.kind in _REPEATABLE:
        keywords.update(action="append", default=[])
    else:
        keywords["type"] = {cf.NUMBER: number, cf.INTEGER: integer}.get(f.kind)
        if f.default is not None:
            keywords["default"] = f.default
    return {k: v for k, v in keywords.items() if v is not None}


# the options that make the reference path (run's, for commands that carry a path: fmu export)
PATH_KEYS = ("scenario", "path_file", "path_smoothing", "speed_profile", "profile_lat_accel", "profile_accel", "profile_decel", "speed_kmh", "lanelets")


def add_case_options(p: argparse.ArgumentParser, *, controller: bool = True, required: bool = True, only: tuple[str, ...] | None = None) -> None:
    """Every case option on ``p``; ``controller=False`` leaves out --controller and --gain (compare takes
    --controllers), ``required=False`` lets the case come from elsewhere (a sweep's plan file), ``only``
    (case-field keys, e.g. :data:`PATH_KEYS`) adds just those, spelt and checked as run's."""
    source = p.add_mutually_exclusive_group(required=required)  # the declaration's rule: scenario, path file or spec
    members = {*cf.SOURCE_RULE.fields, "spec"}
    for f in cf.cli_fields(controller=controller):
        if only is None or f.key in only:
            (source if f.key in members else p).add_argument(str(f.flag), **_argparse_keywords(f))


def _cli_default(f: cf.CaseField) -> Any:
    return [] if f.kind in _REPEATABLE else False if f.kind == cf.SWITCH else f.default


def given_options(args: argparse.Namespace) -> list[tuple[cf.CaseField, Any]]:
    """The case options given on the command line (a value other than the option's default), in ``--help`` order."""
    return [(f, getattr(args, f.option_dest)) for f in cf.cli_fields() if hasattr(args, f.option_dest)
            and getattr(args, f.option_dest) != _cli_default(f)]


def case_from_args(args: argparse.Namespace, controller: str | None = None):
    """The case the options spell, in spec names and units (km/h) like a TOML spec, under ``--reading``."""
    case = _plain_case_from_args(args, controller)
    reading = getattr(args, "reading", None)
    if reading is not None:
        from pathfollow.experiments.readings import apply_reading

        changed = apply_reading(case, reading)
        for what, before, after in (("--vehicle", case.vehicle, changed.vehicle), ("--nominal", case.nominal_vehicle, changed.nominal_vehicle)):
            given = assignments(what, getattr(args, what[2:], []))
            clash = [n for n in given if getattr(before, n, None) != getattr(after, n, None)]
            if clash:
                raise ValidationError("--reading", reading, f"sets {clash[0]}, also given by {what}: give one")
        case = changed
    return case


def _plain_case_from_args(args: argparse.Namespace, controller: str | None = None):
    from pathfollow.experiments.case import case_from_user

    given = {f.key: value for f, value in given_options(args) if f.key != "reading"}
    if getattr(args, "spec", None):
        from pathfollow.experiments.spec import load_spec

        cf.check_spec_alone(given, cf.CLI)
        return load_spec(args.spec)
    given.pop("spec", None)
    if controller is None and not getattr(args, "controller", None):
        raise ValidationError("--controller", None, "required (or give --spec)")
    cf.check_rules(given, cf.CLI)
    cf.check_values(given, cf.CLI)
    values = {key: _read(cf.BY_KEY[key], value, given) for key, value in given.items()}
    gains = {**_file_gains(args, controller), **values.get("gains", {})}
    values.update(controller=controller or args.controller, gains=gains)
    cones = _cones_beside(args) if "cones_file" not in given else None
    if cones is not None:
        values["cones_file"] = cones
    return case_from_user(cf.user_data(values, cf.CLI))


def _read(f: cf.CaseField, value: Any, given: dict[str, Any]) -> Any:
    """One given option's value as a spec spells it."""
    flag = str(f.flag)  # a CLI field: its flag is set
    if f.kind == cf.FILE and f.spec:
        from pathfollow.io import check_input_file

        check_input_file(flag, value)
        if f.key == "path_file" and "lanelets" in given:  # a road network is read again by export: absolute, so the run exports from any directory
            return str(Path(value).resolve())
    if f.kind in (cf.TEXTS, cf.NUMBERS):
        return assignments(flag, value, numbers=f.kind == cf.NUMBERS)
    if f.kind == cf.IDS:
        return lanelet_ids(value)
    return f.cli_read(value) if f.cli_read is not None else value


def _cones_beside(args: argparse.Namespace) -> str | None:
    """``cones.csv`` beside ``--path`` where --cones is not given (said in a line on stderr); none for a command without --cones."""
    if hasattr(args, "cones_file") and args.path_file is not None:
        beside = Path(args.path_file).parent / "cones.csv"
        if beside.is_file() and beside.resolve() != Path(args.path_file).resolve():
            print(f"pathfollow: cones from {beside} (beside the path; --cones FILE for others)", file=sys.stderr)
            return str(beside)
    return None


def _file_gains(args: argparse.Namespace, controller: str | None) -> dict[str, Any]:
    """--gains FILE for run and sweep: the table of the case's controller (compare and the like pass per-controller tables themselves)."""
    if not getattr(args, "gains", None) or controller is not None:
        return {}
    from pathfollow.experiments.gains_file import gains_for, load_gains_file

    return gains_for(load_gains_file(args.gains), [args.controller])[args.controller]
