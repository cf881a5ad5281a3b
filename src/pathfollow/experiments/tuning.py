"""Equal-budget, seeded tuning of one controller's gains (``pathfollow tune``, issue 12).

Search space: the ``search_space`` declared beside each controller's parameters
(:class:`pathfollow.params.base.Tunable`: name, low, high, log); the defaults lie inside it
and are trial 0, so every controller starts from its hand-tuned gains and the budget
counts them. Sampler: optuna's TPE with the given seed. Trials are asked in batches of
``batch_size`` (fixed, whatever the number of workers) and told in trial order, so the
same seed, budget and batch size give the same trials and the same gains on any
evaluator (tests). Score of a trial: the mean over the training scenarios of
:func:`pathfollow.experiments.tuning_score.run_score` (IWPEI on fixed normalisers, a
failed run the worst case); the best trial is then scored, beside the defaults, on the
held-out test scenarios. Every run is under one reading (eq. 14 on by default).

The evaluator is pluggable: any callable taking a list of cases and returning, in the
same order, a :class:`RunOutput` or an exception per case (default: the process pool of
:func:`pathfollow.experiments.executor.run_cases`; a Dask client can stand in).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from typing import Any, Callable, Sequence

from pathfollow import __version__, interrupts
from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case, RunOutput
from pathfollow.experiments.readings import apply_reading, check_reading
from pathfollow.experiments.tuning_score import FixedNorm, fixed_normalisers, run_score
from pathfollow.params.base import Tunable
from pathfollow.sim.config import SimConfig

Evaluator = Callable[[Sequence[Case]], Sequence["RunOutput | BaseException"]]
DEFAULT_BATCH = 4


def pool_evaluator(workers: int = 1) -> Evaluator:
    """The local process pool (``run_cases``) as an evaluator."""
    from pathfollow.experiments.executor import run_cases

    return functools.partial(run_cases, workers=workers)


def search_space(controller: str) -> tuple[Tunable, ...]:
    """The controller's declared search space, checked: known fields, low < high, log only above 0, defaults inside."""
    from pathfollow.controllers.registry import controller_class

    ptype = controller_class(controller).params_type
    space = tuple(ptype.search_space)
    if not space:
        raise ValidationError("--controller", controller, "declares no search space (params search_space) and cannot be tuned")
    defaults = ptype().to_dict()
    for dim in space:
        where = f"{controller}.search_space.{dim.name}"
        if dim.name not in defaults:
            raise ValidationError(where, dim.name, "is not a parameter of the controller")
        if not (math.isfinite(dim.low) and math.isfinite(dim.high) and dim.low < dim.high) or (dim.log and dim.low <= 0.0):
            raise ValidationError(where, (dim.low, dim.high), "needs finite low < high (low > 0 on a log scale)")
        if not dim.low <= defaults[dim.name] <= dim.high:
            raise ValidationError(where, defaults[dim.name], f"default outside [{dim.low}, {dim.high}]")
    return space


def default_gains(controller: str) -> dict[str, float]:
    from pathfollow.controllers.registry import controller_class

    defaults = controller_class(controller).params_type().to_dict()
    return {d.name: float(defaults[d.name]) for d in search_space(controller)}


def scenario_cases(controller: str, scenarios: Sequence[str], reading: str, gains: dict[str, Any], base: Case | None = None) -> list[Case]:
    # loop "auto": a controller with a compiled law runs compiled (the same scores bit for bit; a trial
    # reads no computation time)
    base = base or Case(sim=SimConfig(loop="auto"))
    return [apply_reading(dataclasses.replace(base, scenario=s, scenario_params={}, path_file=None, controller=controller, gains=dict(gains), label=s), reading)
            for s in scenarios]


@dataclasses.dataclass
class TuneResult:
    controller: str
    reading: str
    budget: int
    seed: int
    batch_size: int
    train: tuple[str, ...]
    test: tuple[str, ...]
    space: tuple[Tunable, ...]
    normalisers: dict[str, FixedNorm]
    trials: list[dict[str, Any]]  # one row per trial: its gains, score, per-scenario score and status
    best_trial: int
    defaults: dict[str, float]
    tuned: dict[str, float]
    scores: list[dict[str, Any]]  # defaults and tuned on every train and test scenario
    wall_time_s: float
    version: str = __version__
    storage: str | None = None  # the optuna storage URL holding the trials, if any
    resumed_trials: int = 0  # trials found there and replayed, not run again

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["space"] = [t._asdict() for t in self.space]
        d["normalisers"] = {k: v.to_dict() for k, v in self.normalisers.items()}
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "TuneResult":
        d = dict(d)
        d["space"] = tuple(Tunable(**t) for t in d["space"])
        d["normalisers"] = {k: FixedNorm(**v) for k, v in d["normalisers"].items()}
        d["train"], d["test"] = tuple(d["train"]), tuple(d["test"])
        return cls(**d)

    def summary(self, split: str, which: str) -> float:
        """Mean score of ``which`` ("default" or "tuned") over the ``split`` ("train" or "test") scenarios."""
        vals = [r["score"] for r in self.scores if r["split"] == split and r["gains"] == which]
        return sum(vals) / len(vals)


MAX_BUDGET = 100_000  # trials: far beyond any useful TPE study, far below "until killed"


def check_tune_args(controller: str, train: Sequence[str], test: Sequence[str], budget: int, seed: int, reading: str, batch_size: int) -> None:
    from pathfollow.experiments.case import validate_case

    check_reading(reading)
    search_space(controller)
    if not train:
        raise ValidationError("--train", train, "give at least one training scenario")
    if not test:
        raise ValidationError("--test", test, "give at least one test scenario")
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ValidationError("--budget", budget, "must be an integer >= 1")
    if budget > MAX_BUDGET:  # 1e9 was accepted and ran until killed
        raise ValidationError("--budget", budget, f"must be at most {MAX_BUDGET:,} trials (the fair table uses 32; a resumed study can be extended)")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise ValidationError("--seed", seed, "must be an integer in [0, 2^32)")
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise ValidationError("--batch-size", batch_size, "must be an integer >= 1")
    for case in scenario_cases(controller, [*train, *test], reading, {}):
        validate_case(case)  # unknown scenario names fail here, before any run


def _score_batch(results, cases, norms) -> list[tuple[float, float | None, str]]:
    out = []
    for case, res in zip(cases, results):
        metrics = res.metrics if isinstance(res, RunOutput) else None
        score, value = run_score(metrics, norms[case.scenario])
        out.append((score, value, metrics.get("status", "error") if metrics else "error"))
    return out


def tune(controller: str, train: Sequence[str], test: Sequence[str], *, budget: int, seed: int = 0, reading: str = "eq14",
         batch_size: int = DEFAULT_BATCH, evaluate: Evaluator | None = None, on_trial: Callable[[dict[str, Any], float], None] | None = None,
         storage: str | None = None, study_name: str | None = None) -> TuneResult:
    """Tune ``controller`` on ``train`` with ``budget`` trials (defaults first) and score defaults and best on ``test``.

    ``storage`` (an optuna database URL): every trial is committed there as it ends, and the trials
    found there are replayed, not run again (:mod:`pathfollow.experiments.tuning_storage`).
    """
    import optuna

    t0 = time.perf_counter()
    train, test = tuple(train), tuple(test)
    check_tune_args(controller, train, test, budget, seed, reading, batch_size)
    evaluate = evaluate or pool_evaluator(1)
    space = search_space(controller)
    dists: dict[str, optuna.distributions.BaseDistribution] = {d.name: optuna.distributions.FloatDistribution(d.low, d.high, log=d.log) for d in space}
    norms = {s: fixed_normalisers(c) for s, c in zip([*train, *test], scenario_cases(controller, [*train, *test], reading, {}))}
    defaults = default_gains(controller)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    store, resumed = None, 0
    if storage is not None:
        from pathfollow.experiments import tuning_storage as ts

        store = ts.TrialStore(storage, study_name or ts.default_study_name(controller), ts.settings(controller, train, reading, seed, batch_size, space))
        resumed = min(len(store.rows), budget)
    # the seeded in-memory study decides every trial, resumed or not (a stored study's sampler would start afresh)
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial(defaults)
    rows: list[dict[str, Any]] = []
    while len(rows) < budget:
        trials = [study.ask(dists) for _ in range(min(batch_size, budget - len(rows)))]
        stored = [store.check(t.number, t.params) if store is not None and t.number < len(store.rows) else None for t in trials]
        new = [t for t, row in zip(trials, stored) if row is None]
        cases = [c for t in new for c in scenario_cases(controller, train, reading, t.params)]
        scored = iter(_score_batch(evaluate(cases), cases, norms) if cases else [])
        for trial, row in zip(trials, stored):
            if row is None:
                per = [next(scored) for _ in train]
                row = {"trial": trial.number, **trial.params, "score": sum(p[0] for p in per) / len(per)}
                for name, (s, value, status) in zip(train, per):
                    row.update({f"score_{name}": s, f"iwpei_{name}": value, f"status_{name}": status})
                if store is not None:
                    store.commit(row, trial.params, dists)
            study.tell(trial, row["score"])  # in trial order: the history, hence the next batch, never depends on timing
            rows.append(row)
            if on_trial:
                on_trial(row, study.best_value)
            interrupts.check()  # a swallowed Ctrl-C or SIGTERM stops the tuning here, this trial kept (the kill matrix found one)
    best = min(rows, key=lambda r: (r["score"], r["trial"]))
    tuned = {d.name: float(best[d.name]) for d in space}
    scores = final_scores(controller, train, test, reading, defaults, tuned, norms, evaluate)
    return TuneResult(controller, reading, budget, seed, batch_size, train, test, space, norms, rows, int(best["trial"]), defaults, tuned, scores,
                      time.perf_counter() - t0, storage=storage, resumed_trials=resumed)


def final_scores(controller, train, test, reading, defaults, tuned, norms, evaluate) -> list[dict[str, Any]]:
    """Defaults and tuned gains on every train and test scenario: score, IWPEI on the fixed normalisers, status and a few metrics."""
    labels = [(which, split) for which in ("default", "tuned") for split in ["train"] * len(train) + ["test"] * len(test)]
    cases = [c for g in (defaults, tuned) for c in scenario_cases(controller, [*train, *test], reading, g)]
    results = evaluate(cases)
    scored = _score_batch(results, cases, norms)
    rows = []
    for (which, split), case, res, (score, value, status) in zip(labels, cases, results, scored):
        m = res.metrics if isinstance(res, RunOutput) else {}
        rows.append({
            "controller": controller, "reading": reading, "gains": which, "split": split, "scenario": case.scenario,
            "score": score, "iwpei_fixed": value, "status": status, "worst": norms[case.scenario].worst,
            "max_abs_lateral_error_m": m.get("max_abs_lateral_error_m"), "cone_hits": m.get("cone_hits"), "oscillation": m.get("oscillation"),
            "message": m.get("message") if m else f"{type(res).__name__}: {res}",
        })
    return rows


def write_tune(out_dir, res: TuneResult) -> list:
    """``gains.toml`` (the tuned gains), ``trials.csv``/``.parquet``, ``scores.csv`` and ``tune.json`` in ``out_dir``."""
    from pathlib import Path

    import pandas as pd

    from pathfollow.experiments.gains_file import write_gains_file
    from pathfollow.io import write_frame_csv, write_frame_parquet, write_json

    out = Path(out_dir)
    summary = {f"{split}_{which}": res.summary(split, which) for split in ("train", "test") for which in ("default", "tuned")}
    header = [f"pathfollow tune --controller {res.controller} --train {','.join(res.train)} --test {','.join(res.test)} --budget {res.budget} "
              f"--seed {res.seed} --reading {res.reading} --batch-size {res.batch_size} (pathfollow {res.version}); best trial {res.best_trial}",
              "score = mean IWPEI on fixed normalisers (failed run = worst case): " + ", ".join(f"{k} {v:.4g}" for k, v in summary.items())]
    gains = write_gains_file(out / "gains.toml", {res.controller: res.tuned}, header)
    trials = pd.DataFrame(res.trials)
    write_frame_csv(out / "trials.csv", trials)
    write_frame_parquet(out / "trials.parquet", trials)
    write_frame_csv(out / "scores.csv", pd.DataFrame(res.scores))
    write_json(out / "tune.json", {**res.to_dict(), "summary": summary})
    return [gains, out / "trials.csv", out / "trials.parquet", out / "scores.csv", out / "tune.json"]
