"""CLI commands `sweep` and `sweep-plot` (argument parsing and display only)."""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from pathfollow.cli.args import workers_option
from pathfollow.cli.case import add_case_options, case_from_args, given_options
from pathfollow import interrupts
from pathfollow.errors import ValidationError
from pathfollow.numeric_text import integer


class SweepProgress:
    """Cases done, rate and ETA on stderr: a rich bar on a terminal, one line per case otherwise."""

    def __init__(self, total: int, *, bar: bool | None = None) -> None:
        self.total, self.done, self.todo = total, 0, total
        self.t0 = time.perf_counter()
        self.bar = sys.stderr.isatty() if bar is None else bar
        self._progress: Any = None

    def start(self, todo: int, done: int) -> None:
        self.todo = todo
        print(f"sweep: {self.total} cases, {done} done before, {todo} to run", file=sys.stderr, flush=True)
        self.t0 = time.perf_counter()
        if self.bar and todo:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

            self._progress = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[rate]}"),
                                      TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=Console(stderr=True), transient=False)
            self._progress.start()
            self._task = self._progress.add_task("sweep", total=todo, rate="")

    def __call__(self, i: int, case, result) -> None:
        self.done += 1
        elapsed = time.perf_counter() - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.todo - self.done) / rate if rate > 0 else float("nan")
        if self._progress is not None:
            self._progress.update(self._task, advance=1, rate=f"{rate:.1f} cases/s")
            return
        status = f"error: {result}" if isinstance(result, BaseException) else result.get("status", "?")
        print(f"[{elapsed:6.1f} s] {self.done}/{self.todo} done ({rate:.1f}/s, ETA {eta:.0f} s) {case.label}: {status}", file=sys.stderr, flush=True)

    def stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


def _points(args: argparse.Namespace):
    from pathfollow.experiments.sweep import axes_from_params
    from pathfollow.experiments.sweep_plan import load_plan

    if args.plan is not None:
        given = [(f.flag, value) for f, value in given_options(args)] + ([("--param", args.param)] if args.param else []) + ([("--zip", args.zip)] if args.zip else [])
        if given:
            raise ValidationError(str(given[0][0]), given[0][1], "a plan file holds the base case and the axes: put it in the plan's [base] or [axes]")
        plan = load_plan(args.plan)
        return _small_or_streamed(plan)
    if not (args.scenario or args.path_file or args.spec):
        raise ValidationError("PLAN", None, "give a plan file, or --scenario/--path/--spec with --param axes")
    base = case_from_args(args)
    axes = axes_from_params(args.param)
    if not axes:
        raise ValidationError("--param", None, "give at least one axis NAME=values")
    mode = "zip" if args.zip else "grid"
    from pathfollow.experiments.sweep_plan import SweepPlan

    return _small_or_streamed(SweepPlan(base, axes, mode), {"base": base.to_dict(), "axes": axes, "mode": mode})


def _small_or_streamed(plan, described=None):
    """(every case built and checked, the plan's description); a plan of more than STREAM_ABOVE cases: (the plan itself, streamed)."""
    from pathfollow.experiments.sweep_plan import validated_points
    from pathfollow.experiments.sweep_stream import STREAM_ABOVE

    described = plan.to_dict() if described is None else described
    if plan.n_cases() > STREAM_ABOVE:
        return plan, described
    return validated_points(plan.points()), described


def _backend(args: argparse.Namespace) -> dict[str, Any]:
    if args.scheduler is not None and args.dask_local is not None:
        raise ValidationError("--scheduler", args.scheduler, "give --scheduler or --dask-local, not both")
    if args.workers is not None and (args.scheduler is not None or args.dask_local is not None):
        raise ValidationError("--workers", args.workers, "local pool size: not with --scheduler or --dask-local (the cluster has its workers)")
    if args.scheduler is not None:
        from pathfollow.experiments.executor_dask import probe_scheduler

        return {"scheduler": probe_scheduler(args.scheduler)}
    if args.dask_local is not None:
        if not 1 <= args.dask_local <= 256:
            raise ValidationError("--dask-local", args.dask_local, "must be in [1, 256]")
        return {"dask_local": args.dask_local}
    return {"workers": workers_option(args.workers)}


def cmd_sweep(args: argparse.Namespace) -> int:
    from pathfollow import __version__
    from pathfollow.experiments.executor_dask import SchedulerLost
    from pathfollow.experiments.folder_claim import claim_folder
    from pathfollow.experiments.sweep import execute_sweep
    from pathfollow.io import write_json

    from pathfollow.experiments.sweep_stream import execute_streamed, plan_identity

    points, plan = _points(args)  # every case is valid before the first one runs (a streamed plan: its axes, then each case)
    backend = _backend(args)
    out = Path(args.out)
    streamed = not isinstance(points, list)
    n_cases = points.n_cases() if streamed else len(points)
    prog = SweepProgress(n_cases)
    resume = f"pathfollow {shlex.join(sys.argv[1:])}" if sys.argv[1:2] == ["sweep"] else f"the same sweep command with --out {out}"
    claim = claim_folder(out, "sweep", [plan_identity(points)], n_cases=n_cases) if streamed else claim_folder(out, "sweep", (p.case.key() for p in points))
    try:
        with claim:  # one plan per folder, one writer at a time
            write_json(out / "sweep.json", {**plan, "n_cases": n_cases, "version": __version__})
            if streamed:
                report = execute_streamed(out, points, on_done=prog, on_start=prog.start, **backend)
            else:
                report = execute_sweep(out, [p.case for p in points], values=[p.values for p in points], on_done=prog, on_start=prog.start,
                                       validated=True, **backend)
    except KeyboardInterrupt as exc:
        prog.stop()
        print(f"pathfollow: {interrupts.word(exc)}: {prog.done} case(s) finished in this run, kept with the earlier ones in {out / 'cases'}; resume with: {resume}", file=sys.stderr)
        return interrupts.exit_code(exc)
    except SchedulerLost as exc:  # what finished is committed
        prog.stop()
        print(f"pathfollow: {exc}: {prog.done} case(s) finished in this run, kept with the earlier ones in {out / 'cases'}; "
              f"start a scheduler and resume with: {resume}", file=sys.stderr)
        return 1
    prog.stop()
    _summary(report)
    return 0


def _summary(report) -> None:
    counts = ", ".join(f"{n} {s}" for s, n in sorted(report.status_counts().items()))
    print(f"{report.n_cases} cases ({report.computed} run now, {report.skipped} done before): {counts}")
    slow = report.slowest(3)
    if slow:
        print("slowest: " + "; ".join(f"{label} {wall:.2f} s" for label, wall in slow))
    if report.errors:
        print(f"{report.errors} case(s) ended in an error (see the error column; a re-run tries them again)")
    print(f"wrote {report.out_dir / 'results.parquet'} and results.csv (finished cases are kept in cases/ and skipped on a re-run)")


def cmd_sweep_plot(args: argparse.Namespace) -> int:
    from pathfollow.reports.sweep_plot import plot_sweep

    written = plot_sweep(Path(args.dir), args.metric, x=args.x, y=args.y, out_dir=Path(args.out) if args.out else None)
    print("wrote " + ", ".join(str(w) for w in written))
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("sweep", help="run a case over axes of parameters by dotted name, from a plan file or --param (resumable)")
    p.add_argument("plan", nargs="?", metavar="PLAN.toml", help="sweep plan: [base] case, [axes], [sweep] mode (see README)")
    add_case_options(p, required=False)  # the base case may come from the plan instead
    p.add_argument("--param", action="append", default=[], metavar="NAME=v1,v2|start:stop:count", help="axis by dotted name: plant.mass, controller.k1, sim.seed, scenario.speed_kmh, reading (repeatable)")
    p.add_argument("--zip", action="store_true", help="zip the axes instead of taking their product")
    p.add_argument("--out", required=True, help="output directory (results.parquet, results.csv, cases/)")
    p.add_argument("--workers", type=integer, help="local worker processes (default: up to 2)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed scheduler")
    p.add_argument("--dask-local", type=integer, metavar="N", help="start a Dask LocalCluster of N worker processes and run on it")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("sweep-plot", help="figures of a sweep: a metric against each axis per controller, a heat map over two axes")
    p.add_argument("dir", metavar="DIR", help="a sweep's output directory (holding results.parquet)")
    p.add_argument("--metric", required=True, help="metric to plot (see `pathfollow metrics`)")
    p.add_argument("--x", help="axis along x (default: every axis, one figure each)")
    p.add_argument("--y", help="second axis: a heat map of the metric over --x and --y")
    p.add_argument("--out", help="folder for the figures (default DIR/figures)")
    p.set_defaults(func=cmd_sweep_plot)
