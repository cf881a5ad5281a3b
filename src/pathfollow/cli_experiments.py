"""CLI commands for experiments: compare, robustness, reproduce (argument parsing only)."""

from __future__ import annotations

import argparse
import dataclasses
import functools
import time
from pathlib import Path
from typing import Callable

from pathfollow.errors import ValidationError


class Progress:
    """A progress display on stderr (rich when it is a terminal, plain lines otherwise)."""

    def __init__(self, total: int | None = None, label: str = "runs") -> None:
        self.total = total
        self.done = 0
        self.label = label
        self.t0 = time.perf_counter()

    def stage(self, text: str) -> None:
        import sys

        print(f"[{time.perf_counter() - self.t0:6.1f} s] {text}", file=sys.stderr, flush=True)

    def __call__(self, i, case, result) -> None:
        import sys

        self.done += 1
        status = getattr(result, "metrics", {}).get("status", "error") if not isinstance(result, BaseException) else f"error: {result}"
        total = f"/{self.total}" if self.total else ""
        name = case.label or case.controller
        print(f"[{time.perf_counter() - self.t0:6.1f} s] {self.done}{total} {name} on {case.scenario or case.path_file}: {status}", file=sys.stderr, flush=True)


def _controllers(text: str) -> list[str]:
    from pathfollow.controllers.registry import controller_class

    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ValidationError("--controllers", text, "give a comma-separated list of controller names")
    for n in names:
        controller_class(n)
    return names


def _workers(n: int | None) -> int:
    from pathfollow.experiments.executor import default_workers

    if n is None:
        return default_workers()
    if n < 1:
        raise ValidationError("--workers", n, "must be >= 1")
    return n


@dataclasses.dataclass(frozen=True)
class CliHelpers:
    """What the experiment commands take from cli.py (passed in, so cli_experiments never imports cli)."""

    case_from_args: Callable
    print_table: Callable


def cmd_compare(args: argparse.Namespace, h: CliHelpers) -> int:
    from pathfollow.experiments.case import validate_case, with_controller
    from pathfollow.experiments.compare import TABLE_COLUMNS, compare
    from pathfollow.experiments.gains_file import option_gains
    from pathfollow.reports.reproduce_report import write_comparison_with_figures

    names = _controllers(args.controllers)
    base = h.case_from_args(args, controller=names[0])
    gains = option_gains(args.gains, names)
    for n in names:  # resolving a case builds its path too: every name and the path are checked here
        validate_case(with_controller(base, n, gains))
    prog = Progress(len(names))
    comp = compare(base, names, workers=_workers(args.workers), on_done=prog, gains=gains)
    write_comparison_with_figures(Path(args.out), comp, base.scenario or Path(base.path_file).stem)
    h.print_table(comp.rows, list(TABLE_COLUMNS))
    print(f"wrote {Path(args.out) / 'table.csv'}, runs/ and figures/")
    return 0

def cmd_robustness(args: argparse.Namespace, h: CliHelpers) -> int:
    import pandas as pd

    from pathfollow.experiments.case import build_path_and_cones
    from pathfollow.experiments.compare import write_comparison
    from pathfollow.experiments.robustness import MASSES_KG, TIRES, robustness
    from pathfollow.io import write_frame_csv
    from pathfollow.experiments.gains_file import option_gains
    from pathfollow.reports.figures import iwpei_bars

    names = _controllers(args.controllers)
    base = h.case_from_args(args, controller=names[0])
    gains = option_gains(args.gains, names)
    build_path_and_cones(base)
    prog = Progress(len(names) * len(MASSES_KG) * len(TIRES))
    comp, per_rows = robustness(base, names, workers=_workers(args.workers), on_done=prog, gains=gains)
    out = Path(args.out)
    write_comparison(out, comp, label=lambda o: o.case.label.replace("/", "_"))
    # Table V: one row per controller
    write_frame_csv(out / "table.csv", pd.DataFrame(per_rows))
    write_frame_csv(out / "variants.csv", pd.DataFrame(comp.rows))
    iwpei_bars(comp.rows, out / "figures" / "iwpei_bars.png")
    h.print_table(per_rows, ["controller", "per", "iwpei_min", "iwpei_max", "n_completed", "n_variants"])
    print(f"wrote {out / 'table.csv'} (Per per controller), variants.csv and figures/iwpei_bars.png")
    return 0

def cmd_reproduce(args: argparse.Namespace, h: CliHelpers) -> int:
    from pathfollow.experiments.gains_file import option_gains
    from pathfollow.experiments.reproduce import REPRODUCE_CONTROLLERS, STABILITY_CONTROLLERS, reproduce
    from pathfollow.reports.reproduce_report import write_reproduce

    gains = option_gains(args.gains, list(dict.fromkeys(REPRODUCE_CONTROLLERS + STABILITY_CONTROLLERS)))
    sections, tuned = [], None
    if args.tuned:  # the fair table (issue 12), checked before anything runs
        from pathfollow.cli_tune import reproduce_tuned

        tuned = reproduce_tuned(args, h.print_table)
    prog = Progress()
    prog.stage(f"reproduce ({'quick' if args.quick else 'full'}) -> {args.out}")
    res = reproduce(quick=args.quick, workers=_workers(args.workers), on_done=prog, on_stage=prog.stage, stability_dir=Path(args.out) / "stability", gains=gains)
    if tuned is not None:
        sections.append(tuned(prog.stage, _workers(args.workers)))
    report = write_reproduce(Path(args.out), res, sections=sections)
    print("Table III (handling): IWPEI % ours vs paper")
    h.print_table(res.table3, ["reading", "controller", "status", "iwpei_pct", "iwpei_pct_paper", "compute_time_median_us", "compute_time_paper_ms"])
    print("\nTable IV (dlc-120): IWPEI % ours vs paper")
    h.print_table(res.table4, ["reading", "controller", "status", "iwpei_pct", "iwpei_pct_paper", "cone_hits", "compute_time_median_us", "compute_time_paper_ms"])
    print("\nTable V: Per % ours vs paper")
    h.print_table(res.table5, ["reading", "scenario", "controller", "per_pct", "per_pct_paper"])
    print(f"\nwrote {Path(args.out)}/table3.csv, table4.csv, table5.csv, report.md and {report} in {res.wall_time_s:.1f} s")
    return 0

def cmd_faults(args: argparse.Namespace, h: CliHelpers) -> int:
    from pathfollow.sim.faults import describe_faults

    if args.faults_command == "list":
        for entry in describe_faults():
            params = ", ".join(f"{q['name']}={q['default']!r} {q['unit']}".strip() for q in entry["parameters"])
            print(f"{entry['name']:<13} {params}")
        return 0
    from pathfollow.experiments.fault_matrix import fault_matrix, write_fault_matrix_markdown

    names = _controllers(args.controllers) if args.controllers else None
    faults = [f.strip() for f in args.faults.split(",")] if args.faults else None
    rows = fault_matrix(controllers=names, faults=faults, scenario=args.scenario, workers=_workers(args.workers), on_done=Progress())
    command = f"pathfollow faults matrix --scenario {args.scenario}" + (f" --controllers {args.controllers}" if args.controllers else "") + (f" --faults {args.faults}" if args.faults else "")
    write_fault_matrix_markdown(rows, Path(args.out), scenario=args.scenario, command=command)
    crashed = [r for r in rows if r.get("crashed")]
    print(f"wrote {args.out}: {len(rows)} runs, {len(crashed)} crashed")
    for r in crashed:
        print(f"  crashed: {r['controller']} x {r['fault']}: {r.get('error')}")
    return 1 if crashed else 0

def cmd_sweep(args: argparse.Namespace, h: CliHelpers) -> int:
    from pathfollow.experiments.case import validate_case
    from pathfollow.experiments.sweep import parse_axis, run_sweep, sweep_cases

    base = h.case_from_args(args)
    axes = dict(parse_axis(a) for a in args.param)
    if not axes:
        raise ValidationError("--param", None, "give at least one axis NAME=values")
    cases = sweep_cases(base, axes, zip_axes=args.zip)
    for c in cases:  # every case is valid before the first one runs
        validate_case(c)
    rows = run_sweep(Path(args.out), cases, workers=_workers(args.workers), on_done=Progress(len(cases)))
    print(f"wrote {Path(args.out) / 'results.csv'}: {len(cases)} cases, {len(rows)} rows (finished cases are kept in cases/ and skipped on a re-run)")
    return 0


def add_commands(sub, add_case_options: Callable, case_from_args: Callable, print_table: Callable) -> None:
    h = CliHelpers(case_from_args, print_table)
    p = sub.add_parser("compare", help="compare controllers on one scenario (table, runs, figures)")
    add_case_options(p, controller=False)
    p.add_argument("--controllers", default="stanley,smc,mpc,sta", help="comma-separated controller names")
    p.add_argument("--out", required=True)
    p.add_argument("--workers", type=int, help="worker processes (default: up to 2)")
    p.set_defaults(func=functools.partial(cmd_compare, h=h))

    p = sub.add_parser("robustness", help="each controller on six plants (mass x tyre): Per (Table V), Fig. 15")
    add_case_options(p, controller=False)
    p.add_argument("--controllers", default="stanley,smc,mpc,sta")
    p.add_argument("--out", required=True)
    p.add_argument("--workers", type=int)
    p.set_defaults(func=functools.partial(cmd_robustness, h=h))

    p = sub.add_parser("sweep", help="run a case over a grid of parameters by dotted name (resumable)")
    add_case_options(p)
    p.add_argument("--param", action="append", default=[], metavar="NAME=v1,v2|start:stop:count", help="axis by dotted name: plant.mass, controller.k1, sim.control_dt, scenario.speed_kmh (repeatable)")
    p.add_argument("--zip", action="store_true", help="zip the axes instead of taking their product")
    p.add_argument("--out", required=True)
    p.add_argument("--workers", type=int)
    p.set_defaults(func=functools.partial(cmd_sweep, h=h))

    p = sub.add_parser("faults", help="list faults, or run every controller x every fault")
    fsub = p.add_subparsers(dest="faults_command", required=True)
    fsub.add_parser("list", help="every fault with its parameters and defaults")
    q = fsub.add_parser("matrix", help="every controller x every fault on a scenario; writes a markdown table")
    q.add_argument("--scenario", default="dlc-120")
    q.add_argument("--controllers", help="comma-separated (default: every registered controller)")
    q.add_argument("--faults", help="comma-separated fault specs (default: every fault with its defaults)")
    q.add_argument("--out", default="docs/fault-matrix.md")
    q.add_argument("--workers", type=int)
    p.set_defaults(func=functools.partial(cmd_faults, h=h))

    p = sub.add_parser("reproduce", help="regenerate Tables III-V and Figures 7-15 beside the paper's numbers")
    p.add_argument("--out", default="results/reproduce", help="output directory (default results/reproduce)")
    p.add_argument("--quick", action="store_true", help="shorter runs and fewer variants (under 2 minutes)")
    p.add_argument("--workers", type=int)
    p.add_argument("--gains", metavar="FILE", help="gains file (one table per controller) for every run; controllers without a table keep their defaults")
    from pathfollow.cli_tune import add_reproduce_options

    add_reproduce_options(p)
    p.set_defaults(func=functools.partial(cmd_reproduce, h=h))

    from pathfollow.cli_stability import add_command as add_stability_command

    add_stability_command(sub, print_table, Progress, _workers)
