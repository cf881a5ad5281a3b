"""``python -m pathfollow.cli``: the ``pathfollow`` command, with the console script's signal handling
(:mod:`pathfollow.entry`; here the CLI is imported already, so only SIGTERM and the shutdown remain)."""

import sys

from pathfollow import interrupts

interrupts.install_sigterm()
from pathfollow.cli import main  # noqa: E402

code = main()
interrupts.finished()
sys.exit(code)
