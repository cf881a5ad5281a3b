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

    def __reduce__(self):
        # ValueError pickles as cls(*self.args) with args = (message,); rebuild from the
        # three fields instead, so the error crosses a process pool intact.
        return (type(self), (self.field, self.value, self.allowed))


class OutputError(Exception):
    """A result could not be written (disk full, quota, I/O error): one line, exit 1, no traceback.

    Only the message is stored, so it pickles as any exception with one argument.
    """

    def __init__(self, message: str) -> None:
        super().__init__(message)
