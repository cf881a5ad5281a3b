"""Ctrl-C that a C extension swallows is still Ctrl-C.

CasADi's IPOPT interface calls ``PyErr_CheckSignals`` during a solve, catches the
KeyboardInterrupt it raises, and returns a failed solve: without this the run went on to a
``completed`` result (issue 29 item 1). :func:`guard` installs a SIGINT handler that records
the interrupt before raising as Python's default does; the simulator checks :data:`PENDING`
after every controller call and raises KeyboardInterrupt itself.

Only in the main thread and only over Python's default handler: pool workers ignore SIGINT
(their parent decides) and a caller's own handler is left alone.

SIGTERM (a service manager, ``kill``, a batch system's time limit) is a stop request handled as
Ctrl-C: :func:`install_sigterm` (the console script calls it first) turns it into
:class:`Terminated`, a KeyboardInterrupt, so the same paths run: finished cases stay committed,
a run's staging folder is removed, pools and clusters are taken down; the command exits 143.
Without it the process died at once and left the staging folder with a partial trace.

Not inside an import, nor inside LLVM's bindings. An interrupt raised while a module imports leaves
it half made (``module 'numba' has no attribute 'core'`` later), and one raised inside a C
extension's import comes out as that extension's ImportError (``numba._devicearray failed to
import``: exit 1 and a traceback, not 130). One raised while the handler runs in llvmlite's binding
layer, or in numba's code generator that drives it (a cache load's object-cache callback, a module
handed to the JIT engine), can leave a C object half handed over, owned by two sides or filled half
(a buffer's pointer set, its length not yet): the process then segfaulted (exit -11 before any
message; CI, a sweep interrupted while its parent loaded the compiled kernels). There the handler
records the interrupt and has it delivered again :data:`REDELIVER_S` later, until it lands outside
(the import done, the library loaded); :func:`check` raises it as well.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

PENDING: list[type[KeyboardInterrupt]] = []  # what arrived under guard() (or SIGTERM); a list so the hot loop tests it cheaply


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: stop as for Ctrl-C, exit 143."""


def exit_code(exc: BaseException) -> int:
    """130 for Ctrl-C, 143 for SIGTERM (128 + the signal's number, as a shell reports it)."""
    return 128 + (signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)


def word(exc: BaseException) -> str:
    return "terminated" if isinstance(exc, Terminated) else "interrupted"


REDELIVER_S = 0.01  # a deferred interrupt is delivered again this often
_UNSAFE_PARTS = (os.path.join(f"{os.sep}llvmlite", "binding", ""), os.path.join(f"{os.sep}numba", "core", "codegen.py"), "<frozen importlib._bootstrap")
_DEFERRED: list[type[KeyboardInterrupt]] = []  # recorded where raising was unsafe, not raised yet
_REDELIVERED = [0]  # deliveries the timer has sent and the handler has not seen


def unsafe_to_raise(frame) -> bool:
    """Whether ``frame`` or a frame that called it is an import, llvmlite's code or numba's code generator."""
    while frame is not None:
        name = frame.f_code.co_filename
        if any(part in name for part in _UNSAFE_PARTS):
            return True
        frame = frame.f_back
    return False


def _redeliver(signum: int) -> None:
    if signal.getsignal(signum) in (_on_sigint, _on_sigterm):  # (else, a guard ended: the default handler takes it)
        _REDELIVERED[0] += 1
    os.kill(os.getpid(), signum)


def _interrupt(kind: type[KeyboardInterrupt], signum: int, frame) -> None:
    """Record ``kind``; raise it (or a deferred Terminated) unless ``frame`` is where raising is unsafe."""
    redelivery = _REDELIVERED[0] > 0
    if redelivery:
        _REDELIVERED[0] -= 1
        if not _DEFERRED:  # check() has raised it meanwhile
            return
    else:
        PENDING.append(kind)  # also seen after a C extension swallowed it (CasADi checks signals during a solve)
    if unsafe_to_raise(frame):
        if kind not in _DEFERRED:
            _DEFERRED.append(kind)
        timer = threading.Timer(REDELIVER_S, _redeliver, (signum,))
        timer.daemon = True
        timer.start()
        return
    kinds = [*_DEFERRED, kind]
    _DEFERRED.clear()
    raise Terminated if Terminated in kinds else KeyboardInterrupt


def _on_sigint(signum, frame):
    _interrupt(KeyboardInterrupt, signum, frame)


def _on_sigterm(signum, frame):
    _interrupt(Terminated, signum, frame)


def check() -> None:
    """Raise the KeyboardInterrupt (or Terminated) that arrived, and was swallowed, since the guard began."""
    if PENDING:
        kind = Terminated if Terminated in PENDING or Terminated in _DEFERRED else KeyboardInterrupt
        PENDING.clear()
        _DEFERRED.clear()
        raise kind


def forget() -> None:
    """Drop what was recorded (a forked worker's copy of its parent's, or a command that handled it)."""
    PENDING.clear()
    _DEFERRED.clear()
    _REDELIVERED[0] = 0


def _unraisable(unraisable) -> None:
    """A KeyboardInterrupt raised where Python cannot propagate it (a ctypes callback, e.g. numba's object
    cache, an importlib callback) is printed by Python as 'Exception ignored ... Traceback ...': under the
    recording handlers it is already in PENDING and the next check() raises it, so nothing is printed;
    anything else goes to the hook that was there."""
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        PENDING.append(type(unraisable.exc_value) if isinstance(unraisable.exc_value, Terminated) else KeyboardInterrupt)
        return
    _PREVIOUS_HOOK[0](unraisable)


_PREVIOUS_HOOK = [sys.unraisablehook]


def install_sigterm() -> None:
    """SIGTERM raises :class:`Terminated` in the main thread (over the default action only), and SIGINT is
    recorded as it raises (over Python's default handler only): a KeyboardInterrupt that lands where it is
    swallowed (an ``Exception ignored in ...`` callback, a library's broad except) is raised again by the
    next :func:`check` (the CLI checks before its command runs, a sweep after each case, a run every sample)."""
    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _on_sigterm)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_sigint)
    if sys.unraisablehook is not _unraisable:
        _PREVIOUS_HOOK[0] = sys.unraisablehook
        sys.unraisablehook = _unraisable


def default_sigterm() -> None:
    """A child process (a pool worker forked from the CLI) dies on SIGTERM again, as its parent expects."""
    if signal.getsignal(signal.SIGTERM) is _on_sigterm:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def guard():
    """Record SIGINT while the block runs (nested guards share the outer one)."""
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield  # (under install_sigterm's recording handler: the outer rule holds)
        return
    PENDING.clear()
    signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        forget()


def finished() -> None:
    """The command is done and its files are written: a Ctrl-C or SIGTERM now, while the interpreter shuts
    down (worker pools joined, atexit handlers), would only turn a finished command into exit -2 or -15."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
