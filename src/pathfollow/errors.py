"""Errors raised for bad input, before any work starts.

The checks that raise them (finite, positive, non_negative, in_range) are in
:mod:`pathfollow.params.base`.
"""

from __future__ import annotations

from typing import Any


class ValidationError(ValueError):
    """Bad user input. The message names the field, the value and what is allowed."""

    def __init__(self, field: str, value: Any, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"invalid {field}={value!r}: {allowed}")

    def __reduce__(self):  # picklable (process pools, Dask): rebuilt from its three fields
        return (type(self), (self.field, self.value, self.allowed))

class DeprecatedNameWarning(FutureWarning):
    """A case field given under its old name (issue 26: one name per field at the API, the spec and the CLI).

    A FutureWarning, so that it is shown by default: the people who write specs and API calls read it.
    """


# old name -> the one name the API, the spec and the CLI share (the CLI's --path, --cones, --smooth-path, --nominal)
RENAMED_FIELDS = {"path_file": "path", "cones_file": "cones", "path_smoothing": "smooth_path", "nominal_vehicle": "nominal"}


def renamed(old: str, where: str, stacklevel: int = 4) -> None:
    """Warn that ``old`` is the old name of a field (``where``: the door, e.g. ``case.toml`` or ``pf.run``)."""
    import warnings

    warnings.warn(DeprecatedNameWarning(f"{where}: {old!r} is the old name of {RENAMED_FIELDS[old]!r}; it still works, "
                                        f"and will be removed in a later version"), stacklevel=stacklevel)


def did_you_mean(value: Any, known) -> str:
    """``"did you mean 'x'? "`` for the closest known name (difflib), or ``""``."""
    import difflib

    if not isinstance(value, str):
        return ""
    close = difflib.get_close_matches(value, [str(k) for k in known], n=1, cutoff=0.6)
    if not close:
        close = difflib.get_close_matches(value.lower(), [str(k).lower() for k in known], n=1, cutoff=0.6)
        close = [k for k in known if str(k).lower() == close[0]] if close else []
    return f"did you mean {close[0]!r}? " if close else ""


def unknown_name(field: str, value: Any, what: str, known, *, sort: bool = False, name: str | None = None) -> ValidationError:
    """The one error for a name not in a table: the closest to ``name`` (default ``value``), then every known one."""
    names = [str(k) for k in known]
    listed = ", ".join(sorted(names) if sort else names) or "(none)"
    return ValidationError(field, value, f"unknown {what}; {did_you_mean(value if name is None else name, names)}known: {listed}")


class OutputError(Exception):
    """A result could not be written (disk full, quota, I/O error): one line, exit 1, no traceback.

    Only the message is stored, so it pickles as any exception with one argument.
    """

    def __init__(self, message: str) -> None:
        super().__init__(message)


class ControllerError(RuntimeError):
    """A controller left ``compute`` by SystemExit (or another BaseException but KeyboardInterrupt):
    the run's error, naming the controller, never a silent exit. ``run``: one line, exit 1; a batch:
    that case's error row. Only the message is stored, so it pickles as any one-argument exception."""

    def __init__(self, message: str) -> None:
        super().__init__(message)

    @classmethod
    def raised(cls, controller: str, exc: BaseException) -> "ControllerError":
        where = ""
        if exc.__traceback__ is not None:
            import traceback

            last = traceback.extract_tb(exc.__traceback__)[-1]
            where = f" at {last.filename}:{last.lineno}"
        return cls(f"controller {controller!r} raised {type(exc).__name__}({', '.join(map(repr, exc.args))}) in compute{where}; "
                   "a controller must return a steer command")


def steer_command(value: Any, controller: str) -> float:
    """``compute``'s return as the steer command (rad): a real number (int, numpy scalar, 0-d array), else the
    run's ControllerError naming the controller and what it returned (a string, list, None, complex, array, bool)."""
    import numbers

    real = value.item() if getattr(value, "shape", None) == () and hasattr(value, "item") else value
    if isinstance(real, numbers.Real) and not isinstance(real, bool):
        return float(real)
    shown = repr(value)
    shown = shown if len(shown) <= 80 else shown[:77] + "..."
    raise ControllerError(f"controller {controller!r} returned {shown} ({type(value).__name__}) from compute; "
                          "a controller must return the steer command in rad, a real number")
