"""The fair table of ``pathfollow reproduce --tuned`` (issue 12): every controller tuned alike.

The paper compares hand-tuned controllers. Here each of the paper's four controllers and
``sta-rate`` is tuned by :func:`pathfollow.experiments.tuning.tune` with the same budget and
seed on ``curvy`` and ``slalom`` (training) and scored, beside its defaults, on ``handling``
and ``dlc-120`` (held out), in each reading. Tuned gains are cached on disk
(``<cache>/tuned/``, see :mod:`pathfollow.cache`) keyed by controller, budget, seed, batch size,
reading, the scenarios and the code version (package version and a digest of every source
file), so a rerun does not retune and any code change does.

Default budget: 32 trials per controller and reading (8 with ``--quick``). Measured by
``benchmarks/bench_tune_trial.py`` on the 2-core machine: a trial (curvy + slalom) costs 8.5 s
of CPU for the compiled MPC and 0.4-0.5 s for Stanley and sta-rate (SMC and STA with their
paper gains leave the road within 0.02 s; their completing trials cost like Stanley's), so the
table (5 controllers x 3 readings) is about 1000-1100 CPU s, 85 % of it the MPC: at least
9 minutes on 2 idle cores the first time, seconds from the cache.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Callable, Sequence

from pathfollow import __version__
from pathfollow.experiments.readings import READINGS
from pathfollow.experiments.reproduce import REPRODUCE_CONTROLLERS
from pathfollow.experiments.tuning import DEFAULT_BATCH, Evaluator, TuneResult, tune

TUNE_TRAIN = ("curvy", "slalom")
TUNE_TEST = ("handling", "dlc-120")
DEFAULT_BUDGET = 32
QUICK_BUDGET = 8
TABLE_COLUMNS = ("reading", "controller", "scenario", "split", "budget", "seed", "score_default", "score_tuned", "status_default", "status_tuned",
                 "iwpei_fixed_default", "iwpei_fixed_tuned", "cone_hits_default", "cone_hits_tuned", "worst")


def code_version() -> str:
    """Package version and a digest of every source file of the package."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256(__version__.encode())
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode())
        h.update(f.read_bytes())
    return f"{__version__}+{h.hexdigest()[:12]}"


def tune_key(controller: str, *, budget: int, seed: int, reading: str, batch_size: int, train: Sequence[str], test: Sequence[str]) -> dict[str, Any]:
    return {"controller": controller, "budget": budget, "seed": seed, "reading": reading, "batch_size": batch_size,
            "train": list(train), "test": list(test), "code": code_version()}


def _cache_path(key: dict[str, Any]) -> Path:
    from pathfollow.cache import cache_dir

    name = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:24]
    return cache_dir() / "tuned" / f"{key['controller']}-{key['reading']}-b{key['budget']}-s{key['seed']}-{name}.json"


def cached_tune(controller: str, *, budget: int, seed: int, reading: str, batch_size: int = DEFAULT_BATCH, train: Sequence[str] = TUNE_TRAIN,
                test: Sequence[str] = TUNE_TEST, evaluate: Evaluator | None = None, on_trial: Callable | None = None) -> tuple[TuneResult, bool]:
    """(result, from_cache): the cached tuning of this key, or a new one (then cached atomically)."""
    import tempfile

    key = tune_key(controller, budget=budget, seed=seed, reading=reading, batch_size=batch_size, train=train, test=test)
    path = _cache_path(key)
    try:
        data = json.loads(path.read_text())
        if data.get("key") == key:
            return TuneResult.from_dict(data["result"]), True
    except (OSError, ValueError, KeyError, TypeError):
        pass
    res = tune(controller, train, test, budget=budget, seed=seed, reading=reading, batch_size=batch_size, evaluate=evaluate, on_trial=on_trial)
    from pathfollow.io import clean_json

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            json.dump({"key": key, "result": clean_json(res.to_dict())}, fh)
        os.replace(tmp, path)
    except OSError:
        pass  # an unwritable cache only costs the tuning next time
    return res, False


@dataclasses.dataclass
class TunedTable:
    rows: list[dict[str, Any]]  # TABLE_COLUMNS, one row per reading, controller and scenario
    results: dict[str, TuneResult]  # "<reading>/<controller>"
    budget: int
    seed: int
    from_cache: dict[str, bool]


def table_rows(res: TuneResult) -> list[dict[str, Any]]:
    rows = []
    for scen in (*res.train, *res.test):
        d = next(r for r in res.scores if r["scenario"] == scen and r["gains"] == "default")
        t = next(r for r in res.scores if r["scenario"] == scen and r["gains"] == "tuned")
        rows.append({"reading": res.reading, "controller": res.controller, "scenario": scen, "split": d["split"], "budget": res.budget, "seed": res.seed,
                     "score_default": d["score"], "score_tuned": t["score"], "status_default": d["status"], "status_tuned": t["status"],
                     "iwpei_fixed_default": d["iwpei_fixed"], "iwpei_fixed_tuned": t["iwpei_fixed"],
                     "cone_hits_default": d["cone_hits"], "cone_hits_tuned": t["cone_hits"], "worst": d["worst"]})
    return rows


def tuned_table(*, budget: int = DEFAULT_BUDGET, seed: int = 0, controllers: Sequence[str] = REPRODUCE_CONTROLLERS, readings: Sequence[str] = tuple(READINGS),
                batch_size: int = DEFAULT_BATCH, evaluate: Evaluator | None = None, on_stage: Callable[[str], None] | None = None) -> TunedTable:
    """Tune (or load from the cache) every controller in every reading and tabulate defaults vs tuned."""
    from pathfollow.experiments.tuning import check_tune_args

    for reading in readings:  # every name and setting checked before the first trial
        for name in controllers:
            check_tune_args(name, TUNE_TRAIN, TUNE_TEST, budget, seed, reading, batch_size)
    results, cached, rows = {}, {}, []
    for reading in readings:
        for name in controllers:
            if on_stage:
                on_stage(f"[{reading}] tune {name}: budget {budget}, seed {seed}, train {','.join(TUNE_TRAIN)}, test {','.join(TUNE_TEST)}")
            res, hit = cached_tune(name, budget=budget, seed=seed, reading=reading, batch_size=batch_size, evaluate=evaluate)
            results[f"{reading}/{name}"], cached[f"{reading}/{name}"] = res, hit
            rows += table_rows(res)
    return TunedTable(rows, results, budget, seed, cached)
