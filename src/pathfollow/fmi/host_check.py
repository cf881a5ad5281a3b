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

:func:`guard_wrapper_exit` works around a use-after-free at process exit in pythonfmu 0.7's linux64
wrapper (the cause of the issue-26 "one run in a few ends in a heap-corruption abort, rc 134, after correct
results"; valgrind: an invalid read in the wrapper's ``finalizePythonInterpreter``, called from ``_dl_fini``,
of the 128-byte block of its global ``std::shared_ptr<PyState>`` that the C++ static destructors had freed
just before, in ``__run_exit_handlers``; glibc then aborts on a later ``free``). The wrapper's library is still
mapped at exit although the master unloaded it, so the static destructor and the library destructor both
release that pointer. The guard resets it first, from a Python ``atexit`` handler (the interpreter's
finalisation runs before the C exit handlers), through the wrapper's exported ``finalizePythonInterpreter``;
the handle it opens keeps the library mapped until then. It acts only in a Python that was started as a
program (``sys.orig_argv`` not empty: not an interpreter the wrapper itself started and will finalise).

This file imports nothing of pathfollow's, nor anything outside the standard library.
"""

import atexit
import ctypes
import glob
import importlib
import os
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


def guard_wrapper_exit(resources):
    """Reset pythonfmu's interpreter guard at Python exit (module docstring); returns how many wrapper libraries it guards."""
    if not sys.platform.startswith("linux") or not getattr(sys, "orig_argv", None):
        return 0
    guarded = 0
    for path in sorted(glob.glob(os.path.join(os.path.dirname(os.path.abspath(resources)), "binaries", "linux64", "*.so"))):
        try:
            release = ctypes.CDLL(path, mode=os.RTLD_NOW | os.RTLD_NOLOAD).finalizePythonInterpreter
        except (OSError, AttributeError):  # not loaded (another copy runs us), or not pythonfmu 0.7's wrapper
            continue
        release.restype = None
        release.argtypes = []
        atexit.register(release)
        guarded += 1
    return guarded
