"""CLI command ``certify``: run a declared battery and write one scorecard per controller (argument parsing only)."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from pathfollow import interrupts
from pathfollow.errors import ValidationError
from pathfollow.numeric_text import integer


def cmd_certify(args: argparse.Namespace) -> int:
    from pathfollow.cli.args import print_table
    from pathfollow.cli.progress import finished
    from pathfollow.cli.sweep import SweepProgress, _backend
    from pathfollow.experiments.certify import prepare, run_certify
    from pathfollow.experiments.executor_dask import SchedulerLost
    from pathfollow.experiments.certify_battery import load_battery
    from pathfollow.experiments.gains_file import option_gains
    from pathfollow.experiments.readings import check_reading
    from pathfollow.experiments.stability import check_controllers
    from pathfollow.reports.scorecard import summary_rows, write_scorecard

    if (args.controller is None) == (args.controllers is None):
        raise ValidationError("--controller", args.controller or args.controllers, "give one of --controller NAME or --controllers a,b,c")
    names = check_controllers([args.controller] if args.controller is not None else args.controllers.split(","))
    check_reading(args.reading)
    if args.plant is not None:
        from pathfollow.models.registry import model_names

        if args.plant not in model_names() and not args.plant.startswith("fmu:"):
            from pathfollow.errors import unknown_name

            raise unknown_name("--plant", args.plant, "plant model", model_names())
    battery = load_battery(args.battery)
    if args.quick:
        battery = battery.quick()
    gains = option_gains(args.gains, names)
    backend = _backend(args)
    out = Path(args.out)
    cells = prepare(out, battery, names, reading=args.reading, plant=args.plant, gains=gains)  # every cell valid before the first runs
    prog = SweepProgress(len({c.case.key() for c in cells[0]}))
    try:
        result = run_certify(out, battery, names, reading=args.reading, plant=args.plant, gains=gains, on_done=prog, on_start=prog.start,
                             quick=args.quick, cells=cells, **backend)
    except KeyboardInterrupt as exc:
        prog.stop()
        print(f"pathfollow: {interrupts.word(exc)}: {prog.done} cell(s) finished in this run, kept in {out / 'cases'}; resume with the same command",
              file=sys.stderr)
        return interrupts.exit_code(exc)
    except SchedulerLost as exc:  # what finished is committed, as in `sweep`
        prog.stop()
        print(f"pathfollow: {exc}: {prog.done} cell(s) finished in this run, kept in {out / 'cases'}; start a scheduler and resume with the same command",
              file=sys.stderr)
        return 1
    prog.stop()
    card = result.scorecard()
    card["command"] = "pathfollow " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == ["certify"] else f"pathfollow certify --out {out}"
    paths = write_scorecard(out, card)
    print_table(summary_rows(card), ["figure", *names])
    if result.dropped:
        print(f"{len(result.dropped)} cell(s) left out by a group's rule (listed in the scorecard)")
    finished(f"{len(result.rows)} cells ({result.n_computed} run now); wrote {', '.join(str(p) for p in paths)}")
    return 0


def add_command(sub) -> None:
    p = sub.add_parser("certify", help="run a declared battery (latency, lag, ISO 3888-1, plants, an unknown car, low speed, map paths, recovery, noise) "
                                       "and write a scorecard per controller (resumable)")
    who = p.add_mutually_exclusive_group()
    who.add_argument("--controller", help="controller name (see `pathfollow controllers`; --plugin FILE before the command for your own)")
    who.add_argument("--controllers", metavar="A,B,...", help="several controllers: their scorecards side by side")
    p.add_argument("--gains", metavar="FILE", help="gains file (one table per controller); controllers without a table keep their defaults")
    p.add_argument("--reading", default="eq14", help="eq14 (default: both limits of eq. 14), no-rate-limit or matched-tyres, as in `reproduce`")
    p.add_argument("--battery", metavar="FILE.toml", help="your own battery (default: the packaged certify-v1.toml; unknown keys and impossible values are errors)")
    p.add_argument("--plant", help="plant model for every cell (default: the battery's, dual-track)")
    p.add_argument("--out", required=True, help="output directory: scorecard.md, scorecard.html, scorecard.json, results.parquet, cases/, paths/")
    p.add_argument("--quick", action="store_true", help="the battery's quick subset (each group's `quick` lists)")
    p.add_argument("--workers", type=integer, help="local worker processes (default: up to 2)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed scheduler")
    p.add_argument("--dask-local", type=integer, metavar="N", help="start a Dask LocalCluster of N worker processes and run on it")
    p.set_defaults(func=cmd_certify)
