"""A tuning's trials in an optuna storage (``tune --storage URL``), so that a killed tuning resumes.

Each finished trial is added to the stored study at once (one transaction, in trial order), with
its whole row (per-scenario scores and statuses) as the user attribute ``row``; the study's
settings (controller, training scenarios, reading, seed, batch size, search space) are its user
attribute ``pathfollow``. ``optuna.load_study(study_name=..., storage=URL)`` and optuna-dashboard
open it as any study.

Resuming by replay: a TPE sampler's random state lives in memory only, so a sampler seeded
afresh and asked for trial 29 would not draw what the killed run would have drawn. The tuning
therefore always runs its own seeded in-memory study and replays the stored trials through it:
it asks each batch as an uninterrupted run would, checks that every asked trial has the stored
trial's gains bit for bit (else the storage holds another tuning: an error), tells the stored
score instead of running it, and runs only what the storage lacks. The sampler sees the same
asks and tells in the same order, so a resumed tuning gives the same trials and gains as an
uninterrupted one (tests: a SIGKILLed ``pathfollow tune`` re-run, and a stop inside a batch).
A trial's gains depend only on the seed, the batch size and the trials before its batch, not on
the budget: a re-run with a larger ``--budget`` extends a finished tuning as a longer one would.

One writer per folder and study (:func:`claim_tuning`, the sweep's mechanism of
:mod:`pathfollow.experiments.folder_claim`): ``tune`` claims ``--out`` for its study's identity (the
settings above, the storage and the study name), so another tuning into the folder is exit 2 naming
it and the same one resumes; the folder's ``.lock`` and, for an SQLite storage, ``DB.lock`` beside the
database are held while it runs, so a second tuning of the folder or of the database is exit 2 at once.
A server storage (PostgreSQL, MySQL) is not locked: two tunings of one study there must not run at once.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import Any, Iterator, Sequence

from pathfollow.errors import ValidationError

ATTR = "pathfollow"


def default_storage(out_dir) -> str:
    """``sqlite:///DIR/study.db`` with DIR absolute (the URL means the same file from any folder)."""
    from pathlib import Path

    return f"sqlite:///{(Path(out_dir).resolve() / 'study.db').as_posix()}"


def check_storage_url(storage: Any) -> None:
    if not isinstance(storage, str) or "://" not in storage:
        raise ValidationError("--storage", storage, "must be a database URL such as sqlite:///DIR/study.db")


def sqlite_file(storage: str) -> Path | None:
    """The database file of an ``sqlite:///`` URL (absolute), None for another storage."""
    if not storage.startswith("sqlite:///") or storage[len("sqlite:///"):] in ("", ":memory:"):
        return None
    return Path(storage[len("sqlite:///"):]).resolve()


@contextlib.contextmanager
def claim_tuning(out_dir, storage: str, study_name: str, controller: str, train: Sequence[str], reading: str, seed: int,
                 batch_size: int, budget: int, space: Sequence[Any]) -> Iterator[None]:
    """Hold ``out_dir`` (and an SQLite storage's ``DB.lock``) for this tuning while the block runs (see the module docstring);
    ``space``: the controller's search space (:func:`pathfollow.experiments.tuning.search_space`), part of the study's identity.

    A database outside the folder is locked first, so a refused second tuning leaves no claim on its own folder."""
    from pathfollow.experiments.folder_claim import claim_folder, hold_lock

    check_storage_url(storage)
    out = Path(out_dir).resolve()
    db = sqlite_file(storage)
    identity = json.dumps({"settings": settings(controller, train, reading, seed, batch_size, space),
                           "storage": str(db) if db is not None else storage, "study_name": study_name}, sort_keys=True)
    folder = claim_folder(out, "tune", [identity], n_cases=budget, unit="trials")
    with contextlib.ExitStack() as held:
        if db is not None and db.parent != out:
            held.enter_context(hold_lock(db.with_name(db.name + ".lock"), "--storage", storage))
        held.enter_context(folder)
        if db is not None and db.parent == out:
            held.enter_context(hold_lock(db.with_name(db.name + ".lock"), "--storage", storage))
        yield


def default_study_name(controller: str) -> str:
    return f"pathfollow-tune-{controller}"


def settings(controller: str, train: Sequence[str], reading: str, seed: int, batch_size: int, space) -> dict[str, Any]:
    """What fixes the trials (the budget does not; the test scenarios are scored after the trials)."""
    return {"controller": controller, "train": list(train), "reading": reading, "seed": seed, "batch_size": batch_size,
            "space": [list(t) for t in space]}


class TrialStore:
    """The stored study: its completed rows in trial order, and ``commit(row, params, dists)`` for a new one."""

    def __init__(self, storage: str, study_name: str, expected: dict[str, Any]) -> None:
        import optuna

        check_storage_url(storage)
        if storage.startswith("sqlite:///"):  # the folder of a new database file must exist
            from pathlib import Path

            Path(storage[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
        self.url, self.name = storage, study_name
        try:
            self.study = optuna.create_study(storage=storage, study_name=study_name, direction="minimize", load_if_exists=True)
        except Exception as exc:  # a bad URL, a missing driver, a file that is not a database
            raise ValidationError("--storage", storage, f"cannot open it as an optuna storage: {type(exc).__name__}: {exc}") from None
        found = self.study.user_attrs.get(ATTR)
        trials = self.study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
        if found is None and trials:
            raise ValidationError("--storage", f"{storage} study {study_name}", "holds trials that pathfollow tune did not make; give another --storage or --study-name")
        if found is not None and found != expected:
            diff = ", ".join(f"{k} {found.get(k)!r} there, {v!r} now" for k, v in expected.items() if found.get(k) != v)
            raise ValidationError("--storage", f"{storage} study {study_name}", f"holds another tuning ({diff}); give another --out, --storage or --study-name")
        if found is None:
            self.study.set_user_attr(ATTR, expected)
        self.rows: list[dict[str, Any]] = []
        for t in sorted(trials, key=lambda t: t.number):
            row = t.user_attrs.get("row")
            if not isinstance(row, dict) or row.get("trial") != len(self.rows):
                raise ValidationError("--storage", f"{storage} study {study_name}", f"trial {t.number} is not a pathfollow tune trial in order")
            self.rows.append(row)

    def check(self, number: int, params: dict[str, float]) -> dict[str, Any]:
        """The stored row of trial ``number``, whose gains must be those the replay asked."""
        row = self.rows[number]
        stored = {k: row[k] for k in params}
        if stored != params:
            raise ValidationError("--storage", f"{self.url} study {self.name}", f"trial {number} has gains {stored}, this tuning asks {params}: "
                                  "another sampler or pathfollow version made it; give another --out or --storage")
        return row

    def commit(self, row: dict[str, Any], params: dict[str, float], dists: dict[str, Any]) -> None:
        import optuna

        row = json.loads(json.dumps(row))  # plain JSON (floats round-trip exactly)
        self.study.add_trial(optuna.trial.create_trial(params=params, distributions=dists, value=row["score"], user_attrs={"row": row}))
        self.rows.append(row)
