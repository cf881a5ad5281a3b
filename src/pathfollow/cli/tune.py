"""CLI command ``tune``: equal-budget, seeded tuning of a controller's gains (argument parsing only)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Callable

from pathfollow.cli.args import print_table, workers_option as workers
from pathfollow import interrupts
from pathfollow.errors import ValidationError
from pathfollow.numeric_text import integer


def scenario_list(option: str, text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ValidationError(option, text, "give a comma-separated list of scenario names")
    return names


def add_commands(sub) -> None:
    from pathfollow.experiments.tuned_table import DEFAULT_BUDGET, TUNE_TEST, TUNE_TRAIN
    from pathfollow.experiments.tuning import DEFAULT_BATCH

    def cmd_tune(args: argparse.Namespace) -> int:
        from pathfollow.experiments.tuning import check_tune_args, pool_evaluator, search_space
        from pathfollow.experiments.tuning_storage import claim_tuning, default_storage, default_study_name

        train, test = scenario_list("--train", args.train), scenario_list("--test", args.test)
        check_tune_args(args.controller, train, test, args.budget, args.seed, args.reading, args.batch_size)
        if args.scheduler is not None or args.dask_local is not None:
            from pathfollow.experiments.tuning_dask import check_dask_options

            check_dask_options(args.scheduler, args.dask_local)
        storage = args.storage or default_storage(args.out)
        study_name = args.study_name or default_study_name(args.controller)
        # one tuning per folder and study: another plan, or a tuning running there now, is exit 2 before any work
        with claim_tuning(args.out, storage, study_name, args.controller, train, args.reading, args.seed, args.batch_size, args.budget,
                          search_space(args.controller)):
            if args.scheduler is not None or args.dask_local is not None:
                from pathfollow.experiments.tuning_dask import dask_evaluator

                with dask_evaluator(args.scheduler, args.dask_local) as evaluate:
                    return _tune(args, train, test, evaluate, storage, study_name)
            return _tune(args, train, test, pool_evaluator(workers(args.workers)), storage, study_name)

    def _tune(args, train, test, evaluate, storage, study_name) -> int:
        t0 = time.perf_counter()

        def on_trial(row, best):
            print(f"[{time.perf_counter() - t0:6.1f} s] trial {row['trial'] + 1}/{args.budget} score {row['score']:.4g} best {best:.4g}", file=sys.stderr, flush=True)

        from pathfollow.experiments.executor_dask import SchedulerLost
        from pathfollow.experiments.tuning import tune, write_tune

        try:
            res = tune(args.controller, train, test, budget=args.budget, seed=args.seed, reading=args.reading, batch_size=args.batch_size,
                       evaluate=evaluate, on_trial=on_trial, storage=storage, study_name=study_name)
        except KeyboardInterrupt as exc:
            print(f"pathfollow: {interrupts.word(exc)}: the finished trials are kept in {storage}; the same command resumes (same trials, same gains)",
                  file=sys.stderr)
            return interrupts.exit_code(exc)
        except SchedulerLost as exc:  # no trial of the lost batch was stored
            print(f"pathfollow: {exc}; the finished trials are kept in {storage}; the same command resumes", file=sys.stderr)
            return 1
        if res.resumed_trials:
            print(f"resumed: {res.resumed_trials} trial(s) read from {storage}, {res.budget - res.resumed_trials} run now", file=sys.stderr)
        files = write_tune(Path(args.out), res)
        rows = [{"scenario": s, "split": split, **{f"{g}_{k}": next(r[k] for r in res.scores if r["scenario"] == s and r["gains"] == g) for g in ("default", "tuned") for k in ("score", "status")}}
                for split, names in (("train", res.train), ("test", res.test)) for s in names]
        print_table(rows, ["scenario", "split", "default_score", "tuned_score", "default_status", "tuned_status"])
        print(f"mean score (IWPEI on fixed normalisers, failed run = worst case): train {res.summary('train', 'default'):.4g} -> {res.summary('train', 'tuned'):.4g}, "
              f"test {res.summary('test', 'default'):.4g} -> {res.summary('test', 'tuned'):.4g}")
        print(f"tuned {args.controller}: " + ", ".join(f"{k}={v:.4g}" for k, v in res.tuned.items()))
        print(f"wrote {', '.join(str(f) for f in files)} in {res.wall_time_s:.1f} s")
        return 0

    p = sub.add_parser("tune", help="tune a controller's gains with optuna (equal budget, seeded) on training scenarios, score them on held-out ones")
    p.add_argument("--controller", required=True, help="controller to tune (the search space declared beside its parameters; tune.json lists it)")
    p.add_argument("--train", default=",".join(TUNE_TRAIN), help=f"comma-separated training scenarios (default {','.join(TUNE_TRAIN)})")
    p.add_argument("--test", default=",".join(TUNE_TEST), help=f"comma-separated held-out scenarios (default {','.join(TUNE_TEST)})")
    p.add_argument("--budget", type=integer, default=DEFAULT_BUDGET, help=f"number of trials, the defaults included (default {DEFAULT_BUDGET})")
    p.add_argument("--seed", type=integer, default=0, help="seed of the TPE sampler (same seed, budget and batch size: same gains)")
    p.add_argument("--reading", default="eq14", help="reading of the set-up: eq14 (default, both limits of eq. 14), no-rate-limit or matched-tyres")
    p.add_argument("--batch-size", type=integer, default=DEFAULT_BATCH, help=f"trials asked at once and run in parallel (part of the result, unlike --workers; default {DEFAULT_BATCH})")
    p.add_argument("--workers", type=integer, help="worker processes of the local pool (default: up to 2)")
    dask = p.add_mutually_exclusive_group()
    dask.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="evaluate the trials on this Dask distributed scheduler instead of the local pool")
    dask.add_argument("--dask-local", type=integer, metavar="N", help="evaluate the trials on a Dask LocalCluster of N worker processes")
    p.add_argument("--out", required=True, help="output directory: gains.toml, trials.csv, trials.parquet, scores.csv, tune.json, study.db")
    p.add_argument("--storage", metavar="URL", help="optuna storage holding every finished trial, read back on a re-run to resume "
                   "(default sqlite:///OUT/study.db; optuna-dashboard opens it)")
    p.add_argument("--study-name", help="study name in the storage (default pathfollow-tune-CONTROLLER)")
    p.set_defaults(func=cmd_tune)


def add_reproduce_options(p: argparse.ArgumentParser) -> None:
    """``reproduce --tuned [--budget N] [--seed S]``: the fair table (issue 12)."""
    from pathfollow.experiments.tuned_table import DEFAULT_BUDGET, QUICK_BUDGET

    p.add_argument("--tuned", action="store_true", help="add the fair table: every controller tuned with the same budget on curvy and slalom, "
                   "scored on handling and dlc-120, in each reading (tuned gains cached)")
    p.add_argument("--budget", type=integer, help=f"trials per controller and reading for --tuned (default {DEFAULT_BUDGET}, {QUICK_BUDGET} with --quick)")
    p.add_argument("--seed", type=integer, default=0, help="seed of the tuning for --tuned (default 0)")


def reproduce_tuned(args: argparse.Namespace) -> Callable:
    """Check the --tuned options now; return ``run(stage, workers)`` that builds the table, writes its files and returns the report section."""
    import functools

    from pathfollow.experiments.readings import READINGS
    from pathfollow.experiments.reproduce import REPRODUCE_CONTROLLERS
    from pathfollow.experiments.tuned_table import DEFAULT_BUDGET, QUICK_BUDGET, TUNE_TEST, TUNE_TRAIN
    from pathfollow.experiments.tuning import DEFAULT_BATCH, check_tune_args

    budget = args.budget if args.budget is not None else (QUICK_BUDGET if args.quick else DEFAULT_BUDGET)
    for reading in READINGS:
        for name in REPRODUCE_CONTROLLERS:
            check_tune_args(name, TUNE_TRAIN, TUNE_TEST, budget, args.seed, reading, DEFAULT_BATCH)

    def run(stage: Callable[[str], None], workers: int) -> Callable:
        from pathfollow.experiments.tuned_table import tuned_table
        from pathfollow.experiments.tuning import pool_evaluator
        from pathfollow.reports.tuned_report import tuned_section, wide_rows, write_tuned

        table = tuned_table(budget=budget, seed=args.seed, evaluate=pool_evaluator(workers), on_stage=stage)
        write_tuned(Path(args.out), table)
        rows = wide_rows(table)
        print("\nFair table (--tuned): score % on the held-out scenarios, defaults vs tuned (IWPEI on fixed normalisers, failed = worst case)")
        if rows:
            print_table(rows, list(rows[0]))
        return functools.partial(tuned_section, table=table)

    return run
