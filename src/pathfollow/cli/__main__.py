"""``python -m pathfollow.cli``: the ``pathfollow`` command (the console script's guard, :mod:`pathfollow.entry`)."""

import sys

from pathfollow.entry import main

sys.exit(main())
