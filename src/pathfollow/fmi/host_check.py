"""Copied into each Python-hosted FMU (``resources/pathfollow_host_check.py``): a clear failure where the host's
Python cannot import pathfollow.

The FMU's script runs in the host's Python (pythonfmu embeds it, or runs in the Python that runs fmpy);
when ``pathfollow`` (or a package it needs) is missing there, the import raised inside the slave's
constructor and the host saw only "Failed to instantiate model". :func:`require` imports the modules
the FMU needs; on an ImportError it raises an ImportError whose text is one line, ``pathfollow is not
importable in the host Python (...): pip install pathfollow ...``, and writes that line to the host
process's standard error first. The wrapper of pythonfmu 0.7 turns the exception into a fatal
``fmi2Instantiate`` message on the FMI logger that quotes that line; it passes log messages on only
while the master has debug logging on (``loggingOn`` / fmpy ``debug_logging=True``: a message queued with
``Fmi2Slave.log`` is not delivered either when the constructor fails), hence the line on stderr, which a
host shows without it.

This file imports nothing of pathfollow's, nor anything outside the standard library.
"""

import importlib
import platform
import sys

MESSAGE = "pathfollow is not importable in the host Python ({where}: {error}): pip install pathfollow into that interpreter " \
          "(or put pathfollow's folder on its PYTHONPATH); {what} runs pathfollow's code in the Python that loads it"


def require(modules, what="this FMU"):
    """Import each of ``modules``; on an ImportError print the message above to stderr and raise ImportError with it."""
    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError as exc:
            where = f"{sys.executable or 'embedded'}, Python {platform.python_version()}, prefix {sys.prefix}"
            message = MESSAGE.format(where=where, error=exc, what=what)
            print(f"[FATAL] {message}", file=sys.stderr, flush=True)
            raise ImportError(message) from exc
