"""``pathfollow fmu export``: argument parsing only (the work is in pathfollow.fmi)."""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

from pathfollow.numeric_text import number

# run's options for what the FMU carries: the reference path (PATH_KEYS) and the nominal (design) car
FMU_CASE_KEYS = ("nominal_vehicle",)


def add_commands(sub) -> None:
    from pathfollow.cli.case import PATH_KEYS, add_case_options

    p = sub.add_parser("fmu", help="FMI 2.0 co-simulation: export a controller as an FMU")
    fsub = p.add_subparsers(dest="fmu_command", required=True, parser_class=type(p))
    q = fsub.add_parser("export", help="write a co-simulation FMU of a registered controller (needs pathfollow in the host Python)",
                        description="The path options are run's (default --scenario iso3888-1): the FMU carries the path they make.")
    q.add_argument("--controller", required=True, help="controller name (see `pathfollow controllers`)")
    q.add_argument("--out", required=True, help="the .fmu file to write")
    q.add_argument("--gain", action="append", default=[], metavar="NAME=VALUE", help="default of a controller parameter in the FMU (repeatable)")
    add_case_options(q, controller=False, required=False, only=PATH_KEYS + FMU_CASE_KEYS)
    q.add_argument("--control-dt", dest="fmu_control_dt", type=number, default=0.01, metavar="S",
                   help="controller sample period (s): the FMU's default step size")
    q.add_argument("--reading", default="eq14", help="reading of the paper's set-up for the nominal car (eq14, no-rate-limit, matched-tyres)")
    q.set_defaults(func=cmd_fmu_export, out_kind="file", out_suffixes=(".fmu",))


def cmd_fmu_export(args: argparse.Namespace) -> int:
    from pathfollow.cli.case import case_from_args
    from pathfollow.fmi.controller_fmu import export_controller_fmu
    from pathfollow.params import base as checks

    dt = checks.positive("--control-dt", args.fmu_control_dt)
    if args.scenario is None and args.path_file is None:
        args.scenario = "iso3888-1"
    case = case_from_args(args)
    case = dataclasses.replace(case, sim=case.sim.replace(control_dt=dt, plant_dt=_plant_dt(dt)))
    out = export_controller_fmu(case, Path(args.out))
    print(f"wrote {out} ({case.controller}, step {dt:g} s); run it where `import pathfollow` works")
    return 0



def _plant_dt(control_dt: float) -> float:
    """A plant step the control period is a whole multiple of (the FMU has no plant; the case must be valid): at most 10 ms."""
    from pathfollow.params.limits import PLANT_DT_RANGE

    return control_dt / max(1, math.ceil(control_dt / PLANT_DT_RANGE[1] - 1e-9))
