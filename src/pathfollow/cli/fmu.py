"""``pathfollow fmu export``: argument parsing only (the work is in pathfollow.fmi)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pathfollow.cli.args import parse_assignment
from pathfollow.numeric_text import number


def add_commands(sub) -> None:
    p = sub.add_parser("fmu", help="FMI 2.0 co-simulation: export a controller as an FMU")
    fsub = p.add_subparsers(dest="fmu_command", required=True, parser_class=type(p))
    q = fsub.add_parser("export", help="write a co-simulation FMU of a registered controller (standalone C where the law has a C port)")
    q.add_argument("--controller", required=True, help="controller name (see `pathfollow controllers`)")
    q.add_argument("--out", required=True, help="the .fmu file to write")
    q.add_argument("--gain", action="append", default=[], metavar="NAME=VALUE", help="default of a controller parameter in the FMU (repeatable)")
    src = q.add_mutually_exclusive_group()
    src.add_argument("--scenario", default=None, help="scenario whose reference path the FMU carries (default iso3888-1)")
    src.add_argument("--path", dest="path_file", help="reference path CSV (x, y, optional v in km/h) the FMU carries")
    q.add_argument("--speed-kmh", type=number, help="constant speed of the carried path (km/h)")
    q.add_argument("--control-dt", type=number, default=0.01, help="controller sample period (s): the FMU's default step size")
    q.add_argument("--reading", default="eq14", help="reading of the paper's set-up for the nominal car (eq14, no-rate-limit, matched-tyres)")
    q.add_argument("--runtime", choices=("auto", "c", "python"), default="auto",
                   help="c: standalone FMU, C compiled here with the system compiler, no Python at run time (stanley, smc, sta, sta-literal, lqr, sta-rate); "
                        "python: pythonfmu, needs pathfollow in the host Python (every controller: pure pursuit, the MPCs, plugins); auto (default): c where the law has a C port")
    q.add_argument("--observer", choices=("none", "sto"), default="none",
                   help="with --runtime c, for laws that use beta: build the sto sideslip observer into the FMU (the beta input is then unused)")
    q.set_defaults(func=cmd_fmu_export, out_kind="file", out_suffixes=(".fmu",))


def cmd_fmu_export(args: argparse.Namespace) -> int:
    from pathfollow.experiments.case import case_from_user
    from pathfollow.experiments.readings import apply_reading
    from pathfollow.fmi.controller_fmu import export_controller_fmu
    from pathfollow.params import base as checks

    checks.positive("--control-dt", args.control_dt)
    if args.speed_kmh is not None:
        checks.positive("--speed-kmh", args.speed_kmh)
    if args.path_file is not None:
        from pathfollow.io import check_input_file

        check_input_file("--path", args.path_file)
    data = {"controller": args.controller, "gains": dict(parse_assignment(g, "--gain") for g in args.gain),
            "sim": {"control_dt": args.control_dt, "plant_dt": args.control_dt}, "speed_kmh": args.speed_kmh}
    if args.path_file is not None:
        data["path_file"] = args.path_file
    else:
        data["scenario"] = args.scenario or "iso3888-1"
    case = apply_reading(case_from_user({k: v for k, v in data.items() if v is not None}), args.reading)
    from pathfollow.fmi.c_fmu import c_controllers, export_c_controller_fmu

    runtime = args.runtime if args.runtime != "auto" else ("c" if args.controller in c_controllers() else "python")
    if args.observer != "none" and runtime != "c":
        from pathfollow.errors import ValidationError

        raise ValidationError("--observer", args.observer, f"is built into standalone FMUs only (--runtime c; this export is {runtime})")
    if runtime == "c":
        out = export_c_controller_fmu(case, Path(args.out), observer=args.observer == "sto")
        print(f"wrote {out} ({case.controller}, step {args.control_dt:g} s, standalone C: no Python needed to run it)")
        return 0
    out = export_controller_fmu(case, Path(args.out))
    print(f"wrote {out} ({case.controller}, step {args.control_dt:g} s); run it where `import pathfollow` works")
    return 0
