"""CLI commands ``plants`` (every name ``--plant`` takes) and ``plant-fmu`` (our dual-track as an FMU)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from pathfollow.errors import ValidationError
from pathfollow.numeric_text import number


def cmd_plants(args: argparse.Namespace) -> int:
    from pathfollow.models.registry import EXTERNAL_MODELS, FMU_PREFIX, MODELS

    rows = [{"name": n, "kind": "native", "description": MODELS[n].description} for n in MODELS.names()]
    rows += [{"name": n, "kind": "external", "description": EXTERNAL_MODELS[n].description} for n in EXTERNAL_MODELS.names()]
    rows.append({"name": FMU_PREFIX + "FILE.fmu", "kind": "external", "description": "an FMI 2.0 co-simulation vehicle FMU, driven with fmpy (mapping: FILE.toml or FILE.json beside it)"})
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        print(f"{r['name']:<{width}}  {r['kind']:<8}  {r['description']}")
    return 0


def cmd_plant_fmu(args: argparse.Namespace) -> int:
    import dataclasses

    from pathfollow.fmi.c_fmu import c_toolchain
    from pathfollow.fmi.plant_fmu import build_dual_track_fmu
    from pathfollow.params.tyres import tire_preset
    from pathfollow.params.vehicle import C_CLASS

    changes = {}
    for option, field, value in (("--mass", "mass", args.mass), ("--mu", "friction", args.mu)):
        if value is not None:
            if not math.isfinite(value) or value <= 0:
                raise ValidationError(option, value, "must be a positive number")
            changes[field] = value
    vehicle = dataclasses.replace(C_CLASS, **changes)
    runtime, note = args.runtime, ""
    if runtime == "auto":
        runtime = "c" if c_toolchain() else "python"
        note = "" if runtime == "c" else "; no C compiler for linux64 here, so the Python-hosted one"
    build = build_dual_track_fmu
    if runtime == "c":
        from pathfollow.fmi.c_plant_fmu import build_dual_track_c_fmu as build
    try:
        out = build(Path(args.out), vehicle, tire_preset(str(args.tire).upper()), internal_step=args.internal_step)
    except ValidationError as exc:
        if exc.field != "internal_step":
            raise
        raise ValidationError("--internal-step", exc.value, exc.allowed) from None  # the option's name, not the builder's argument
    kind = "standalone C: no Python needed to run it" if runtime == "c" else "pythonfmu: run it where `import pathfollow` works"
    print(f"wrote {out} (dual-track, c-class{''.join(f', {k}={v:g}' for k, v in changes.items())}, tyre {str(args.tire).upper()}, "
          f"RK4 step {args.internal_step:g} s, {kind}{note})")
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("plants", help="list every plant --plant takes: native models, external plants, fmu:FILE.fmu")
    p.add_argument("--json", action="store_true", help="print the list as JSON")
    p.set_defaults(func=cmd_plants)

    p = sub.add_parser("plant-fmu", help="build a co-simulation FMU of our dual-track plant (standalone C or pythonfmu), for --plant fmu:FILE.fmu or other tools")
    p.add_argument("--out", required=True, help="FMU file to write (FILE.fmu)")
    p.add_argument("--mass", type=number, help="vehicle mass (kg; default the c-class preset's 1270)")
    p.add_argument("--mu", type=number, help="road friction coefficient (default 0.85)")
    p.add_argument("--tire", default="A", help="tyre preset A (default) or B")
    p.add_argument("--internal-step", type=number, default=0.001, help="the FMU's RK4 step (s); the run's --plant-dt reproduces the native plant")
    p.add_argument("--runtime", choices=("auto", "c", "python"), default="auto",
                   help="c: a standalone FMU compiled here (no Python at run time); python: pythonfmu, needs pathfollow in the host; "
                        "auto (default): c where a C compiler is found, else python")
    p.set_defaults(func=cmd_plant_fmu, out_kind="file", out_suffixes=(".fmu",))
