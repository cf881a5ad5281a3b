"""Running a sweep so that nothing is lost; its tidy tables are written by :mod:`sweep_tables`.

Each case's record is committed atomically to ``DIR/cases/<key>.json`` the moment it
finishes (in the parent, before the case is reported done), so a kill -9 loses only the
cases still running, and a re-run skips every committed case. A physical failure (off
path, spun, timeout...) is a committed result with its status. An error (the case raised,
or its worker process died on both attempts) is written to ``DIR/cases/<key>.error.json``:
it appears in the tables with status ``error`` but is never a result a re-run skips, so a
re-run tries it again.

With ``pack=True`` (the stability maps: thousands of small cells) a sweep that finished
every case without an error moves its records into one ``DIR/cases.jsonl.gz`` (written
atomically, then the per-case files removed): a re-run reads it as done, as it reads
``cases/``; a kill between the two steps leaves both, with the same records.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import threading
from pathlib import Path
from typing import Any, Callable, Sequence

from pathfollow import interrupts
from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case, RunOutput, config_key, run_record
from pathfollow.experiments.executor import INFRASTRUCTURE_ERRORS, iter_cases
from pathfollow.experiments.sweep_records import record_problem, warn_rejected
from pathfollow.experiments.sweep_tables import SCALAR_METRICS, write_tables

TIMING_METRICS = ("step_time_median_us", "step_time_p99_us")  # wall-clock figures: differ between runs
PACK_NAME = "cases.jsonl.gz"  # a finished sweep's records in one file (pack=True)


def case_record(output: RunOutput, metrics_of: Callable[[RunOutput], dict[str, Any]] | None = None) -> dict[str, Any]:
    """What a sweep keeps of a run (computed in the worker: no trace travels)."""
    m = output.metrics
    record = {"status": m["status"], "verdict": m.get("verdict"), "verdict_reason": m.get("verdict_reason"), **{name: m.get(name) for name in SCALAR_METRICS}}
    if metrics_of is not None:  # figures beyond SCALAR_METRICS, computed from the run (e.g. settling)
        record.update(metrics_of(output))
    return record


@dataclasses.dataclass
class SweepReport:
    rows: list[dict[str, Any]]  # results.csv rows
    arrow: Any  # results.parquet as a pyarrow Table
    n_cases: int
    computed: int  # cases run now
    skipped: int  # cases found done
    errors: int  # cases that ended in an error (retried on the next run)
    out_dir: Path

    @functools.cached_property
    def table(self):
        """results.parquet as a pandas DataFrame (made on first use)."""
        return self.arrow.to_pandas()

    def status_counts(self) -> dict[str, int]:
        per_case = self.table.drop_duplicates("case_id")
        return {str(k): int(v) for k, v in per_case["status"].value_counts().items()}

    def slowest(self, n: int = 5) -> list[tuple[str, float]]:
        per_case = self.table.drop_duplicates("case_id").sort_values("wall_s", ascending=False).head(n)
        return [(str(r.case), float(r.wall_s)) for r in per_case.itertuples()]


def validate_all(cases: Sequence[Case]) -> None:
    """Resolve every case (names, values, scenario, path) before any runs; the first bad one names its case."""
    from pathfollow.experiments.case import validate_case

    for case in cases:
        try:
            validate_case(case)
        except ValidationError as exc:
            raise ValidationError(f"case {case.label}: {exc.field}" if case.label else exc.field, exc.value, exc.allowed) from None


def _remove_stale_temporaries(done_dir: Path) -> None:
    for tmp in done_dir.glob(".*.tmp"):  # left by a kill during a write
        try:
            tmp.unlink()
        except OSError:
            pass


def commit_outcome(done_dir: Path, case: Case, key: str, config: dict[str, Any], outcome: Any, errored: set[str]) -> dict[str, Any]:
    """The record of a finished case, committed at once: ``cases/<key>.json``, or ``<key>.error.json`` for a
    case that raised (an earlier error record of a case that now finished is removed); ``errored`` kept in step.
    Then an interrupt whose KeyboardInterrupt was swallowed (:mod:`pathfollow.interrupts`) stops the sweep,
    with this case kept: for every caller, the CLI's and the API's."""
    record = _commit_record(done_dir, case, key, config, outcome, errored)
    interrupts.check()
    return record


def _commit_record(done_dir: Path, case: Case, key: str, config: dict[str, Any], outcome: Any, errored: set[str]) -> dict[str, Any]:
    result = outcome.result
    base = {"label": case.label, "key": key, "wall_s": outcome.wall_s, "attempts": outcome.attempts, **run_record(case, config)}
    if isinstance(result, BaseException):
        kind = "infrastructure" if isinstance(result, INFRASTRUCTURE_ERRORS) else "case"
        record = {**base, "status": "error", "error": f"{type(result).__name__}: {result}", "error_kind": kind}
        _commit(done_dir / f"{key}.error.json", record)
        errored.add(key)
        return record
    record = {**base, **result}
    _commit(done_dir / f"{key}.json", record)
    if key in errored:
        (done_dir / f"{key}.error.json").unlink(missing_ok=True)
        errored.discard(key)
    return record


def _commit(path: Path, record: dict[str, Any]) -> None:
    """Write ``record`` atomically (temporary file, then rename): a kill leaves the old state or the new one.

    No fsync per case (it costs more than a case on a busy disk): a file that an OS crash leaves
    truncated does not parse, and :func:`_read` treats it as not done, so the case runs again.
    """
    from pathfollow.io import clean_json

    try:  # most records are plain JSON already: skip the recursive copy
        text = json.dumps(record, allow_nan=False) + "\n"  # no indent: the C encoder, 10x faster
    except (TypeError, ValueError):  # numpy integers, NaN or inf somewhere
        text = json.dumps(clean_json(record), allow_nan=False) + "\n"
    # one writer per process and folder (the sweep's parent): a fixed temporary name, created
    # with the usual mode of new files; a leftover of a killed run is replaced
    tmp = path.parent / f".{path.name}.{os.getpid()}.tmp"
    data = text.encode("utf-8")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        try:  # raw writes: a text-mode file object costs as much again as the write
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _read(path: Path) -> Any:
    """What ``path`` holds as JSON (None: absent, or cut short by a crash: not done); verified by the caller."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):  # (nested thousands deep: not a record of ours)
        return None


def _read_pack(out_dir: Path) -> dict[str, dict[str, Any]]:
    """The records of ``DIR/cases.jsonl.gz`` by key ({} if there is none or it does not read whole)."""
    import gzip

    try:
        with gzip.open(out_dir / PACK_NAME, "rt", encoding="utf-8") as fh:
            records = [json.loads(line) for line in fh if line.strip()]
    except (OSError, ValueError, EOFError, RecursionError):
        return {}
    return {r["key"]: r for r in records if isinstance(r, dict) and isinstance(r.get("key"), str)}  # verified by the caller


def pack_records(out_dir: Path, records: dict[str, dict[str, Any]]) -> None:
    """Every record in ``DIR/cases.jsonl.gz`` (atomically), then the per-case files removed."""
    import gzip
    import io as _io

    from pathfollow.io import clean_json, write_bytes

    buf = _io.BytesIO()
    with gzip.GzipFile(fileobj=buf, mode="wb", mtime=0) as gz:  # mtime 0: the same records give the same bytes
        for key in sorted(records):
            gz.write((json.dumps(clean_json(records[key]), allow_nan=False) + "\n").encode("utf-8"))
    write_bytes(out_dir / PACK_NAME, buf.getvalue())
    done_dir = out_dir / "cases"
    for key in records:
        (done_dir / f"{key}.json").unlink(missing_ok=True)
    try:
        done_dir.rmdir()
    except OSError:  # other files left (another sweep's cases): keep the folder
        pass


def _import_table_libraries() -> None:
    try:
        import pyarrow.parquet  # noqa: F401
    except ImportError:  # pragma: no cover - write_tables reports it
        pass


def execute_sweep(out_dir: Path, cases: Sequence[Case], *, values: Sequence[dict[str, Any]] | None = None, workers: int = 1,
                  scheduler: str | None = None, dask_local: int | None = None, on_done: Callable | None = None,
                  on_start: Callable[[int, int], None] | None = None, metrics_of: Callable[[RunOutput], dict[str, Any]] | None = None,
                  extra_metrics: Sequence[str] = (), pack: bool = False, csv: bool = True, validated: bool = False) -> SweepReport:
    """Run what is not done yet of ``cases`` (``values[i]``: case i's axis values), then write the tables.

    ``on_start(n_todo, n_done)`` before the first case; ``on_done(i, case, record)`` after each
    is committed (record: the metrics and status, or an exception). Ctrl-C stops the workers
    at once and raises KeyboardInterrupt: what finished is kept. ``pack``: see the module
    docstring; ``csv=False`` writes results.parquet only. ``validated=True``: the caller has
    resolved every case already (:func:`pathfollow.experiments.sweep_plan.validated_points`), so
    they are not resolved a second time.
    """
    cases = list(cases)
    configs = [c.to_dict() for c in cases]  # once per case: its key hashes it, its record keeps it
    keys = [config_key(c) for c in configs]
    config_of = dict(zip(keys, configs))
    unique = dict(zip(keys, cases))
    out_dir = Path(out_dir)
    done_dir = out_dir / "cases"
    records: dict[str, dict[str, Any]] = {}
    packed = _read_pack(out_dir)
    metrics = tuple(SCALAR_METRICS)
    rejected: list[tuple[str, str]] = []  # records that parse but are not their case's result: run again
    for key in unique:
        for where in (out_dir / PACK_NAME, done_dir / f"{key}.json"):
            record = packed.get(key) if where.name == PACK_NAME else _read(where)
            if record is None:
                continue
            problem = record_problem(record, key, metrics, extra_metrics)
            if problem is None:
                records[key] = record
                break
            rejected.append((str(where), problem))
    warn_rejected(rejected)
    todo_keys = [k for k in unique if k not in records]
    todo = [unique[k] for k in todo_keys]
    if not validated:
        validate_all(todo)  # nothing is dispatched (or written) unless every case to run is valid
    if done_dir.exists() and not done_dir.is_dir():  # mkdir's FileExistsError was a traceback
        raise ValidationError("--out", str(out_dir), f"holds a file named {done_dir.name}, where a sweep keeps its case records: not a sweep folder")
    done_dir.mkdir(parents=True, exist_ok=True)
    _remove_stale_temporaries(done_dir)
    # error records left by earlier runs (one listing, not a failed unlink per finished case)
    errored = {name[: -len(".error.json")] for name in os.listdir(done_dir) if name.endswith(".error.json")}
    if on_start:
        on_start(len(todo), len(unique) - len(todo))
    reduce = functools.partial(case_record, metrics_of=metrics_of)
    errors = 0
    # the tables' libraries load while the workers simulate, not after the last case; started
    # at the first finished case, once the pool has forked its workers (a fork during an
    # import would hand a worker a half-imported module)
    preload = threading.Thread(target=_import_table_libraries, daemon=True)
    for outcome in iter_cases(todo, workers=workers, reduce=reduce, scheduler=scheduler, dask_local=dask_local):
        case, key, result = todo[outcome.index], todo_keys[outcome.index], outcome.result
        records[key] = commit_outcome(done_dir, case, key, config_of[key], outcome, errored)
        errors += isinstance(result, BaseException)
        if not preload.is_alive() and preload.ident is None:
            preload.start()
        if on_done:
            on_done(outcome.index, case, result)
    for key in unique:  # errors of earlier runs that were not run again now (cannot happen unless interrupted)
        if key not in records and key in errored:
            record = _read(done_dir / f"{key}.error.json")
            if isinstance(record, dict) and "status" in record:
                records[key] = record
    if preload.ident is not None:
        preload.join()
    rows, table = write_tables(out_dir, cases, values, extra_metrics, records=records, keys=keys, csv=csv)
    if pack and all(records.get(k, {}).get("status", "error") != "error" for k in unique):
        pack_records(out_dir, {**packed, **{k: records[k] for k in unique}})
    return SweepReport(rows, table, len(unique), len(todo), len(unique) - len(todo), errors, out_dir)


def run_sweep(out_dir: Path, cases: Sequence[Case], *, workers: int = 1, on_done: Callable | None = None,
              metrics_of: Callable[[RunOutput], dict[str, Any]] | None = None, extra_metrics: Sequence[str] = (),
              pack: bool = False, csv: bool = True) -> list[dict[str, Any]]:
    """Run what is not done yet; ``metrics_of(output)`` adds figures named in ``extra_metrics`` to each record.
    Returns the rows of ``results.csv``."""
    return execute_sweep(out_dir, cases, workers=workers, on_done=on_done, metrics_of=metrics_of, extra_metrics=extra_metrics,
                         pack=pack, csv=csv).rows
