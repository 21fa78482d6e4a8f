"""``python -m ballbot.cli``: the ``ballbot`` command."""

import sys

from ballbot.cli import main

sys.exit(main())
