"""CLI command ``stability``: the stability maps of issue 10 (argument parsing only)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from pathfollow.cli.args import assignments, print_table, workers_option as workers
from pathfollow.cli.progress import Progress as progress, finished
from pathfollow.errors import ValidationError, unknown_name
from pathfollow.models.registry import DEFAULT_PLANT
from pathfollow.numeric_text import number, integer

SUMMARY_PRINT = ["controller", "grid", "road", "n_cells", "n_completed", "n_green", "green_share", "n_target", "green_share_target"]


def _float_list(option: str, text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    values = []
    for raw in text.split(","):
        raw = raw.strip()
        try:
            v = number(raw)
        except ValueError:
            raise ValidationError(option, raw, "must be a comma-separated list of numbers") from None
        if not math.isfinite(v):
            raise ValidationError(option, raw, "must be finite")
        values.append(v)
    return tuple(values)


def grid_from_args(args: argparse.Namespace):
    from pathfollow.experiments.stability import StabilityGrid

    grid = StabilityGrid.quick() if args.quick else StabilityGrid()
    changes = {}
    for option, field in (("--offsets", "offsets_m"), ("--headings", "headings_deg"), ("--speeds-kmh", "speeds_kmh")):
        values = _float_list(option, getattr(args, field))
        if values is not None:
            changes[field] = values
    for field in ("radius_m", "duration_s", "band_m", "green_within_s", "friction_margin"):
        if getattr(args, field) is not None:
            changes[field] = getattr(args, field)
    grid = grid.replace(**changes)
    grid.validate()
    return grid


def add_command(sub) -> None:
    def cmd_stability(args: argparse.Namespace) -> int:
        from pathfollow.experiments.readings import check_reading
        from pathfollow.experiments.stability import check_controllers, run_stability, stability_cells
        from pathfollow.models.registry import model_names
        from pathfollow.params.vehicle import C_CLASS
        from pathfollow.reports.stability_figures import write_stability_figures

        names = check_controllers(args.controllers.split(","))
        if args.plant not in model_names():
            raise unknown_name("--plant", args.plant, "plant model", model_names())
        check_reading(args.reading)
        if args.mu is not None and not (math.isfinite(args.mu) and 0.0 < args.mu <= 1.5):
            raise ValidationError("--mu", args.mu, "must be in (0, 1.5]")
        changes = assignments("--vehicle", args.vehicle, numbers=True)
        if args.mu is not None:
            if "friction" in changes:
                raise ValidationError("--mu", args.mu, "also given as --vehicle friction=...: give one")
            changes["friction"] = args.mu
        vehicle = C_CLASS.replace(**changes)
        grid = grid_from_args(args)
        if args.jobs is not None and args.jobs < 1:
            raise ValidationError("--jobs", args.jobs, "must be >= 1")
        jobs = workers(args.jobs)
        from pathfollow.experiments.gains_file import option_gains

        gains = option_gains(args.gains, names)
        from pathfollow.experiments.folder_claim import claim_folder

        keys = {c.case.key() for c in stability_cells(names, grid, plant=args.plant, reading=args.reading, vehicle=vehicle, gains=gains,
                                                      plant_kernel=args.plant_kernel)}
        with claim_folder(Path(args.out), "stability", keys):  # one plan per folder, one writer at a time
            prog = progress(len(keys), "cells")
            try:
                res = run_stability(Path(args.out), names, grid, plant=args.plant, reading=args.reading, vehicle=vehicle, workers=jobs, on_done=prog,
                                    gains=gains, plant_kernel=args.plant_kernel)
                prog.stage(f"writing the heat maps to {Path(args.out) / 'figures'}")
            finally:
                prog.close()
            figures = write_stability_figures(Path(args.out), res)
        print_table(res.summary, SUMMARY_PRINT)
        if res.dropped_circle_speeds_kmh:
            print(f"circle R = {grid.radius_m:g} m: speeds above {res.circle_speed_limit_kmh:.1f} km/h ({', '.join(f'{v:g}' for v in res.dropped_circle_speeds_kmh)}) "
                  f"exceed {grid.friction_margin:g}*mu*g and are not run")
        print(f"green = completed and |e| <= {100 * grid.band_m:g} cm from t <= {grid.green_within_s:g} s to the end ({grid.duration_s:g} s); "
              f"target = |offset| <= 1 m or |heading| <= 5 deg at 30-120 km/h")
        print(f"{res.n_computed} cells computed in {res.wall_time_s:.1f} s (finished cells are kept in cases/ and skipped on a re-run)")
        finished(f"wrote {Path(args.out) / 'stability.csv'} ({len(res.table)} cells), summary.csv and {len(figures)} heat maps in figures/")
        return 0

    p = sub.add_parser("stability", help="stability maps: initial offset / heading x speed, straight and circle, per controller (resumable)")
    p.add_argument("--controllers", required=True, help="comma-separated controller names (see `pathfollow controllers`)")
    p.add_argument("--plant", default=DEFAULT_PLANT, help=f"plant model (default {DEFAULT_PLANT})")
    p.add_argument("--reading", default="eq14", help="as in `reproduce`: eq14 (default: both limits of eq. 14), no-rate-limit (angle limit only) "
                   "or matched-tyres (eq14, tyres matched per axle to the design model's mu*Cf, mu*Cr)")
    p.add_argument("--out", required=True, help="output directory: stability.csv, summary.csv, config.json, figures/, cases/")
    p.add_argument("--quick", action="store_true", help="coarse grid: offsets 0,0.5,1,2 m; headings 0,2.5,5,10 deg; speeds 30,60,90,120 km/h")
    p.add_argument("--offsets", dest="offsets_m", metavar="M,M,...", help="initial lateral offsets (m, positive left; default 0:2 step 0.25)")
    p.add_argument("--headings", dest="headings_deg", metavar="DEG,...", help="initial heading errors (deg, positive left; default 0:10 step 1)")
    p.add_argument("--speeds-kmh", dest="speeds_kmh", metavar="KMH,...", help="speeds (km/h; default 10:130 step 10)")
    p.add_argument("--radius-m", type=number, help="circle radius (m, default 150)")
    p.add_argument("--duration-s", type=number, help="run length per cell (s, default 10)")
    p.add_argument("--band-m", type=number, help="settling band on |e| (m, default 0.05)")
    p.add_argument("--green-within-s", type=number, help="a cell is green if settled by this time (s, default 5)")
    p.add_argument("--friction-margin", type=number, help="circle speeds kept where V^2/R <= this * mu * g (default 0.7)")
    p.add_argument("--mu", type=number, help="road friction coefficient (default 0.85)")
    p.add_argument("--vehicle", action="append", default=[], metavar="NAME=VALUE", help="change a true (plant) vehicle parameter, SI units (repeatable)")
    p.add_argument("--gains", metavar="FILE", help="gains file (one table per controller); controllers without a table keep their defaults")
    p.add_argument("--jobs", "--workers", dest="jobs", type=integer, help="worker processes (default: up to 2)")
    p.add_argument("--plant-kernel", choices=["scalar", "lanes", "auto"], default="scalar",
                   help="sim.plant_kernel of every cell: lanes computes the dual-track plant in vectorised blocks of 8 cells "
                        "(equal to scalar to rounding; docs/cli.md, Sweeps)")
    p.set_defaults(func=cmd_stability)
