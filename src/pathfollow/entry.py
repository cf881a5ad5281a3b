"""The ``pathfollow`` console script (pyproject ``[project.scripts]``).

Only the import of the CLI and the call, inside one guard: a Ctrl-C at any moment, also while
the CLI's modules load and its parser is built (the first second of a command, before
:func:`pathfollow.cli.main` has its own handler), ends in one line and exit 130, never a
traceback and exit -2. SIGTERM is the same stop request (:mod:`pathfollow.interrupts`): one line,
exit 143, with the cleanup of Ctrl-C. A crash of native code (a segfault) prints the Python stack it
happened under (:mod:`faulthandler`) before the process dies, so a report says where.
"""

from __future__ import annotations

import faulthandler
import os

INTERRUPTED = b"pathfollow: interrupted\n"
TERMINATED = b"pathfollow: terminated\n"


def main() -> int:
    if not faulthandler.is_enabled():
        try:
            faulthandler.enable()
        except (RuntimeError, ValueError, OSError):  # no usable stderr: nothing to print to
            pass
    try:
        from pathfollow import interrupts

        interrupts.install_sigterm()
        from pathfollow.cli import main as cli_main

        code = cli_main()
    except KeyboardInterrupt as exc:
        terminated = type(exc).__name__ == "Terminated"  # (Terminated itself may not be imported yet)
        os.write(2, TERMINATED if terminated else INTERRUPTED)  # straight to fd 2: sys.stderr may be half set up, or closed
        return 143 if terminated else 130
    interrupts.finished()
    return code
