"""The on-disk cache of pathfollow: compiled MPC libraries and costly deterministic numbers.

One directory, ``$PATHFOLLOW_CACHE_DIR`` or ``~/.cache/pathfollow``. A cached number is
keyed by a hash of its inputs and of the source file that computes it, so editing the
code can never serve a stale value; it is written atomically, and an unreadable or
unwritable cache only costs the computation, never a run.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Callable, Sequence


def cache_dir() -> Path:
    d = os.environ.get("PATHFOLLOW_CACHE_DIR")
    return Path(d) if d else Path.home() / ".cache" / "pathfollow"


@functools.lru_cache(maxsize=None)
def package_version(name: str) -> str:
    """An installed distribution's version, read once per process (importlib.metadata parses the package's
    metadata file on every call: 1.1 ms, more than a cached plan's whole lookup)."""
    from importlib.metadata import version

    return version(name)


def _source_digest(source_file: str) -> str:
    try:
        return hashlib.sha256(Path(source_file).read_bytes()).hexdigest()[:16]
    except OSError:
        return "nosource"


def _key_digest(source_file: str, key: Any):
    """The running SHA-256 of an entry's key: the content of the source file that computes it and ``key`` (JSON)."""
    return hashlib.sha256(json.dumps([_source_digest(source_file), key], sort_keys=True, default=repr).encode())


def _store(path: Path, mode: str, write: Callable[[Any], None]) -> None:
    """``write(file)`` into ``path`` atomically (a temporary file beside it, then renamed); an unwritable cache is
    skipped: the value is computed again next time."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, mode) as fh:
            write(fh)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only home: compute each time


def cached_floats(namespace: str, source_file: str, key: Any, compute: Callable[[], Sequence[float]]) -> tuple[float, ...]:
    """``compute()`` (a few floats), remembered on disk under ``namespace`` for ``key`` (JSON-able)
    and the content of ``source_file``; the values come back bit for bit (JSON keeps 17 digits).
    An exception of ``compute`` is raised as it is and nothing is stored."""
    path = cache_dir() / namespace / f"{_key_digest(source_file, key).hexdigest()[:24]}.json"
    try:
        return tuple(float(v) for v in json.loads(path.read_text())["value"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    value = tuple(float(v) for v in compute())
    _store(path, "w", lambda fh: json.dump({"value": value, "key": key}, fh, default=repr))
    return value


_ARRAYS: dict[str, tuple] = {}  # this process's arrays, by key digest (a sweep resets the same plan many times)
_ARRAYS_MAX = 64


def cached_arrays(namespace: str, source_file: str, key: Any, arrays: Sequence[Any], compute: Callable[[], Sequence[Any]]) -> tuple:
    """``compute()`` (a few float arrays), remembered in this process and on disk (``.npz``) under ``namespace``
    for ``key`` (JSON-able), the bytes of ``arrays`` (the inputs) and the content of ``source_file``; the arrays
    come back bit for bit, read-only. An exception of ``compute`` is raised as it is and nothing is stored."""
    import numpy as np

    h = _key_digest(source_file, key)
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(repr((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    name = h.hexdigest()[:32]
    hit = _ARRAYS.get(name)
    if hit is not None:
        return hit
    path = cache_dir() / namespace / f"{name}.npz"
    value: tuple | None = None
    try:
        with np.load(path) as d:
            value = tuple(d[f"a{i}"] for i in range(len(d.files)))
    except (OSError, ValueError, KeyError, EOFError):
        value = None
    if value is None:
        computed = value = tuple(np.array(v, dtype=float) for v in compute())
        _store(path, "wb", lambda fh: np.savez(fh, **{f"a{i}": v for i, v in enumerate(computed)}))
    for v in value:
        v.setflags(write=False)
    if len(_ARRAYS) >= _ARRAYS_MAX:
        _ARRAYS.pop(next(iter(_ARRAYS)))
    _ARRAYS[name] = value
    return value
