"""Regenerate every file under models/ (run by `make models`).

Each file's header records the exact `tenseg-sim model ...` command that wrote
it; tests/test_model.py fails when a file differs from what that command
writes now.
"""

import sys

from tenseg_sim import cli
from tenseg_sim.config.scenario_file import shipped

COMMANDS = [["model", "--scenario", name, "--out", f"models/{name}/scene.xml"] for name in shipped()] + [
    ["model", "--segments", str(n), "--out", f"models/tenseg_{n}/scene.xml"] for n in (4, 8, 16)
]

if __name__ == "__main__":
    sys.exit(max(cli.main(argv) for argv in COMMANDS))
