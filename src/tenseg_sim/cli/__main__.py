"""``python -m tenseg_sim.cli``: the command line."""

import sys

from tenseg_sim.cli import main

sys.exit(main())
