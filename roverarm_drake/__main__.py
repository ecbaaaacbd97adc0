"""``python -m roverarm_drake``: the command line."""

import sys

from roverarm_drake.cli import main

sys.exit(main())
