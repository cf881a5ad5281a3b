"""A results folder belongs to one plan, written by one process at a time (issue 29 item 3).

Two writers into one ``--out`` mixed their files: two sweeps left the tables of one plan beside
the ``sweep.json`` of the other, ``stability`` over a sweep folder replaced ``results.parquet``
and left ``results.csv``. :func:`claim_folder` is entered before anything is written:

- ``DIR/.lock`` is locked (``fcntl.flock``, exclusive, non-blocking) for the whole command, so a
  second writer fails at once instead of interleaving with the first;
- ``DIR/plan.json`` holds the command kind and a digest of its sorted case keys: a folder
  without it is claimed (an older version's folder too: its records are verified on resume),
  the same plan resumes, another plan is refused, naming what the folder belongs to.

``tune`` claims its ``--out`` the same way (kind ``tune``, the plan its study's identity: the
settings that fix the trials, the storage URL and the study name; the budget left out, since a
larger one extends the same study), and holds :func:`hold_lock` on ``DB.lock`` beside an SQLite
``--storage`` outside the folder, so two tunings never write one study at once.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import time
from pathlib import Path
from typing import Iterable, Iterator

from pathfollow.errors import ValidationError

PLAN_FILE = "plan.json"
LOCK_FILE = ".lock"


def plan_digest(kind: str, keys: Iterable[str]) -> str:
    """The digest of a plan: its command kind and its distinct case keys, sorted (order does not matter)."""
    blob = json.dumps({"kind": kind, "keys": sorted(set(keys))})
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


@contextlib.contextmanager
def hold_lock(lock_file: Path, option: str, value: str) -> Iterator[None]:
    """Hold ``lock_file`` (exclusive, non-blocking: held elsewhere is exit 2 naming ``option`` = ``value``) while the block runs."""
    Path(lock_file).parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(lock_file, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        _lock(fd, value, option)
        yield
    finally:
        os.close(fd)  # releases the lock


def _lock(fd: int, out_dir: Path | str, option: str) -> None:
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock, the plan check still holds
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "?"
        raise ValidationError(option, str(out_dir), f"another pathfollow process (pid {holder}) is writing this folder now; "
                                                    "wait for it to finish (then this resumes it) or give another folder") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)


def _owner(out_dir: Path) -> dict | None:
    try:
        plan = json.loads((out_dir / PLAN_FILE).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError, RecursionError):
        return {}  # unreadable: not this plan's
    return plan if isinstance(plan, dict) else {}


@contextlib.contextmanager
def claim_folder(out_dir: Path, kind: str, keys: Iterable[str], *, option: str = "--out", n_cases: int | None = None,
                 unit: str = "cases") -> Iterator[None]:
    """Hold ``out_dir`` for the plan ``kind`` x ``keys`` while the block writes it (see the module docstring).
    ``n_cases``: the plan's size where ``keys`` is not one per case (a streamed sweep claims by its plan's identity,
    a tuning by its study's), counted in ``unit`` (a tuning's trials)."""
    from pathfollow.io import write_json

    out_dir = Path(out_dir)
    keys = set(keys)
    digest = plan_digest(kind, keys)
    count = len(keys) if n_cases is None else n_cases
    out_dir.mkdir(parents=True, exist_ok=True)
    fd = os.open(out_dir / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        _lock(fd, out_dir, option)
        owner = _owner(out_dir)
        if owner is not None and owner.get("digest") != digest:
            what = (f"a {owner.get('kind', '?')} of {owner.get('n_cases', '?')} {owner.get('unit', 'cases')} (plan {owner.get('digest', '?')})" if owner
                    else f"a plan whose {PLAN_FILE} does not read")
            raise ValidationError(option, str(out_dir), f"belongs to {what}, not to this {kind} of {count} {unit} (plan {digest}); "
                                                        "give another folder, or remove this one to start over")
        if owner is None:
            write_json(out_dir / PLAN_FILE, {"kind": kind, "digest": digest, "n_cases": count, "unit": unit, "created_unix": time.time()})
        yield
    finally:
        os.close(fd)  # releases the lock
