"""Output locations: checked before any work, run files replaced as a set, stale temporaries removed.

* :func:`check_output_dir` / :func:`check_output_file` refuse an unusable ``--out``
  (empty, a file where a directory is needed, a path under a file, a name over
  255 bytes, a place nothing can be created in: ``/proc``, a read-only mount) with a
  :class:`ValidationError` naming the option, before a run is computed.
* :class:`RunStaging` is a temporary directory inside the run directory where a
  run's files are written (the trace streams there during the simulation); its
  ``commit`` removes the old ``metrics.json``, renames the new files in and renames
  ``metrics.json`` last, so a directory never holds a trace of one run beside the
  metrics of another: either the old pair, the new pair, or a trace without
  metrics (an unfinished run). A failed write leaves the old pair untouched.
* :func:`clean_stale` removes temporaries a killed run left in the same output
  (``.trace.csv.*.tmp``, ``.run-*.tmp``) unless their process is still alive.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from pathlib import Path

from pathfollow.errors import OutputError, ValidationError

NAME_MAX = 255  # bytes per path component on the usual file systems (ext4, xfs, tmpfs, btrfs)
STAGING_PREFIX = ".run-"
RUN_FILES = ("trace.csv", "trace.parquet", "metrics.json")  # the files of one run, replaced as a set
_PID_IN_TEMP = re.compile(r"^\.(?:run-|.+?\.)(\d+)[.-]")


def _check_text(option: str, path) -> Path:
    if path is None or (isinstance(path, (str, os.PathLike)) and os.fspath(path) == ""):
        raise ValidationError(option, "" if path is None else os.fspath(path), "must be a path (an empty path would write into the current directory)")
    if not isinstance(path, (str, os.PathLike)):
        raise ValidationError(option, path, "must be a path (str or os.PathLike)")
    text = os.fspath(path)
    if "\x00" in text:
        raise ValidationError(option, text, "must not contain a NUL character")
    for part in Path(text).parts:
        if len(os.fsencode(part)) > NAME_MAX:
            raise ValidationError(option, text, f"has a name of {len(os.fsencode(part))} bytes; names are at most {NAME_MAX} bytes")
    return Path(text)


def _kind(path: Path) -> str:
    if path.is_dir():
        return "a directory"
    if path.is_file():
        return "a regular file"
    if path.is_char_device() or path.is_block_device():
        return "a device"
    if path.is_fifo():
        return "a pipe"
    if path.is_socket():
        return "a socket"
    return "not a regular file or directory"


def _nearest_existing(path: Path) -> Path:
    probe = path.absolute()
    while not probe.exists() and not probe.is_symlink():
        if probe.parent == probe:
            break
        probe = probe.parent
    return probe


def _check_creatable(option: str, text: str, directory: Path) -> None:
    """Something can be created in ``directory`` (tried: permission bits do not bind root, a mount can be read-only)."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".pathfollow-probe-", dir=directory)
    except OSError as exc:
        raise ValidationError(option, text, f"cannot be written: nothing can be created in {directory} ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)


# the figure formats matplotlib writes, by suffix (plot --out, RunResult.plot)
IMAGE_SUFFIXES = (".png", ".svg", ".pdf", ".svgz", ".jpg", ".jpeg", ".tif", ".tiff", ".webp", ".eps", ".ps", ".pgf", ".raw", ".rgba")


# system trees where no results belong (a run as root wrote /etc/trace.csv): refused, and everything under them
SYSTEM_DIRS = ("/bin", "/boot", "/dev", "/etc", "/lib", "/lib32", "/lib64", "/libx32", "/proc", "/sbin", "/sys", "/usr", "/System", "/private/etc")
SYSTEM_TOP = ("/var", "/run")  # refused themselves; /var/tmp and the like below them are ordinary places


def _refuse_system(option: str, text: str, directory: Path) -> None:
    """``directory`` (where files would be written) is neither the filesystem root nor a system folder."""
    real = Path(os.path.realpath(os.path.abspath(directory)))  # /tmp/../etc and /lib -> /usr/lib alike
    if real == Path(real.anchor):
        raise ValidationError(option, text, "would write into the filesystem root; give a folder of your own")
    for d in SYSTEM_DIRS + SYSTEM_TOP:
        if real == Path(d) or (d in SYSTEM_DIRS and Path(d) in real.parents):
            raise ValidationError(option, text, f"is in the system folder {d}; give a folder of your own")


def check_output_dir(option: str, path) -> Path:
    """``path`` as a directory the command can write its files into (created later, by the writer)."""
    out = _check_text(option, path)
    text = os.fspath(path)
    if out.exists():
        if not out.is_dir():
            raise ValidationError(option, text, f"is {_kind(out)}; give a directory (existing or to be created)")
        _check_creatable(option, text, out)
        _refuse_system(option, text, out)
        return out
    base = _nearest_existing(out)
    if not base.is_dir():
        raise ValidationError(option, text, f"lies under {base}, which is {_kind(base)}, not a directory")
    _check_creatable(option, text, base)
    _refuse_system(option, text, out)
    return out


def check_output_file(option: str, path, suffixes: tuple[str, ...] | None = None) -> Path:
    """``path`` as a file the command can (re)write atomically. An existing file is replaced only if
    it is of the command's kind (its suffix in ``suffixes``, when given): an earlier output, not
    someone's trace.csv."""
    out = _check_text(option, path)
    text = os.fspath(path)
    if out.exists() and not out.is_file():
        raise ValidationError(option, text, f"is {_kind(out)}; give a file name")
    if suffixes and out.is_file() and out.suffix.lower() not in suffixes:
        raise ValidationError(option, text, f"is a regular file of another kind ({out.suffix or 'no suffix'}); give a {', '.join(suffixes[:3])} file "
                                            "(an earlier output of this command is replaced)")
    if suffixes and out.suffix and out.suffix.lower() not in suffixes:  # before any work: plot --out x.bmpx was matplotlib's ValueError at the end
        raise ValidationError(option, text, f"has the suffix {out.suffix}, not a format this command writes ({', '.join(suffixes)})")
    base = _nearest_existing(out.parent if out.parent != Path("") else Path("."))
    if not base.is_dir():
        raise ValidationError(option, text, f"lies under {base}, which is {_kind(base)}, not a directory")
    _check_creatable(option, text, base)
    _refuse_system(option, text, out.parent if out.parent != Path("") else Path("."))
    return out


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale(directory: Path, names: tuple[str, ...] = RUN_FILES) -> list[str]:
    """Remove temporaries of ``names`` (and run staging directories) left by a killed run; returns what went."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    removed = []
    for entry in directory.iterdir():
        n = entry.name
        ours = n.startswith(STAGING_PREFIX) or any(n.startswith(f".{name}.") for name in names)
        if not ours or not n.endswith(".tmp"):
            continue
        match = _PID_IN_TEMP.match(n)
        if match and _alive(int(match.group(1))):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            try:
                entry.unlink()
            except FileNotFoundError:
                pass
        removed.append(n)
    return removed


class RunStaging:
    """A temporary directory inside ``out_dir`` for one run's files, committed as a set."""

    def __init__(self, out_dir: Path) -> None:
        self.out_dir = Path(out_dir)
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            clean_stale(self.out_dir)
            self.path = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{os.getpid()}-", suffix=".tmp", dir=self.out_dir))
        except OSError as exc:
            raise OutputError(f"cannot write {self.out_dir}: {exc.strerror or exc}") from None

    def __enter__(self) -> "RunStaging":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.discard()
        if isinstance(exc, OSError):  # disk full, quota, I/O error: one line, not a traceback
            raise OutputError(f"cannot write {self.out_dir}: {exc.strerror or exc}") from None

    def file(self, name: str) -> Path:
        return self.path / name

    def commit(self, names: tuple[str, ...], last: str = "metrics.json", run_files: tuple[str, ...] = RUN_FILES) -> None:
        """Old ``last`` out first (and old run files this run does not write), then the new files,
        ``last`` last (renames only: no space needed)."""
        target = self.out_dir / last
        for old in (last, *(n for n in run_files if n not in names)):
            if (self.out_dir / old).is_file():
                (self.out_dir / old).unlink()
        for name in names:
            if name != last:
                os.replace(self.path / name, self.out_dir / name)
        os.replace(self.path / last, target)

    def discard(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)
