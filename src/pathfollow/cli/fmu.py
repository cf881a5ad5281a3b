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
    q = fsub.add_parser("export", help="write a co-simulation FMU of a registered controller (standalone C where the law has a C port)",
                        description="The path options are run's (default --scenario iso3888-1): the FMU carries the path they make.")
    q.add_argument("--controller", required=True, help="controller name (see `pathfollow controllers`)")
    q.add_argument("--out", required=True, help="the .fmu file to write")
    q.add_argument("--gain", action="append", default=[], metavar="NAME=VALUE", help="default of a controller parameter in the FMU (repeatable)")
    add_case_options(q, controller=False, required=False, only=PATH_KEYS + FMU_CASE_KEYS)
    q.add_argument("--control-dt", dest="fmu_control_dt", type=number, default=0.01, metavar="S",
                   help="controller sample period (s): the FMU's default step size")
    q.add_argument("--reading", default="eq14", help="reading of the paper's set-up for the nominal car (eq14, no-rate-limit, matched-tyres)")
    q.add_argument("--runtime", choices=("auto", "c", "python"), default="auto",
                   help="c: standalone FMU, C compiled here with the system compiler, no Python at run time (stanley, smc, sta, sta-literal, lqr, sta-rate); "
                        "python: pythonfmu, needs pathfollow in the host Python (every controller: pure pursuit, the MPCs, plugins); auto (default): c where the law has a C port "
                         "and a C compiler is found, else python")
    q.add_argument("--observer", choices=("none", "sto"), default="none",
                   help="with --runtime c, for laws that use beta: build the sto sideslip observer into the FMU (the beta input is then unused)")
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
    from pathfollow.fmi.c_fmu import c_controllers, c_toolchain, export_c_controller_fmu

    runtime = args.runtime
    if runtime == "auto":  # c where the law has a C port and this machine can build it (a compiler, linux64)
        runtime = "c" if case.controller in c_controllers() and c_toolchain() else "python"
    if args.observer != "none" and runtime != "c":
        from pathfollow.errors import ValidationError

        raise ValidationError("--observer", args.observer, f"is built into standalone FMUs only (--runtime c; this export is {runtime})")
    if runtime == "c":
        out = export_c_controller_fmu(case, Path(args.out), observer=args.observer == "sto")
        print(f"wrote {out} ({case.controller}, step {dt:g} s, standalone C: no Python needed to run it)")
        return 0
    out = export_controller_fmu(case, Path(args.out))
    print(f"wrote {out} ({case.controller}, step {dt:g} s); run it where `import pathfollow` works")
    return 0


def _plant_dt(control_dt: float) -> float:
    """A plant step the control period is a whole multiple of (the FMU has no plant; the case must be valid): at most 10 ms."""
    from pathfollow.params.limits import PLANT_DT_RANGE

    return control_dt / max(1, math.ceil(control_dt / PLANT_DT_RANGE[1] - 1e-9))
