"""``python -m tenseg_sim.cli``: the command line.

Documentation: *Running* (``docs/running.md``).
"""

import sys

from tenseg_sim.cli import main

sys.exit(main())
