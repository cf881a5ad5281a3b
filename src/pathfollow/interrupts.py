"""Ctrl-C that a C extension swallows is still Ctrl-C.

CasADi's IPOPT interface calls ``PyErr_CheckSignals`` during a solve, catches the
KeyboardInterrupt it raises, and returns a failed solve: without this the run went on to a
``completed`` result (issue 29 item 1). :func:`guard` installs a SIGINT handler that records
the interrupt before raising as Python's default does; the simulator checks :data:`PENDING`
after every controller call and raises KeyboardInterrupt itself.

Only in the main thread and only over Python's default handler: pool workers ignore SIGINT
(their parent decides) and a caller's own handler is left alone.
"""

from __future__ import annotations

import contextlib
import signal
import threading

PENDING: list[bool] = []  # non-empty once SIGINT arrived under guard(); a list so the hot loop tests it cheaply


def _on_sigint(signum, frame):
    PENDING.append(True)
    raise KeyboardInterrupt


def check() -> None:
    """Raise KeyboardInterrupt if SIGINT arrived (and was swallowed) since the guard began."""
    if PENDING:
        PENDING.clear()
        raise KeyboardInterrupt


@contextlib.contextmanager
def guard():
    """Record SIGINT while the block runs (nested guards share the outer one)."""
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    PENDING.clear()
    signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        PENDING.clear()
