"""``python -m pour_gym.commands.cli``: the ``pour-gym`` command line."""

import sys

from pour_gym.commands.cli import main

sys.exit(main())
