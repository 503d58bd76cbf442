"""The warm-up compiles what a run needs, so that the first run after installing compiles nothing (issue 25.5)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tenseg_sim import cli

SRC = Path(cli.__file__).parents[2]
#: In a fresh process: the warm-up (as ``make`` runs it), then ``make run``'s run; which kernels did the run call
#: with argument types the warm-up had not (loaded from the cache or compiled, either way not warmed)?
SCRIPT = """
import importlib, json, pkgutil, sys
import tenseg_sim
from numba.core.registry import CPUDispatcher
from tenseg_sim.cli import main

def signatures():
    out = {}
    for info in pkgutil.walk_packages(tenseg_sim.__path__, "tenseg_sim."):
        if not info.name.endswith("__main__"):
            for name, value in vars(importlib.import_module(info.name)).items():
                if isinstance(value, CPUDispatcher):
                    out[f"{info.name}.{name}"] = {str(s) for s in value.signatures}
    return out

assert main(["warmup"]) == 0
before = signatures()
from tenseg_sim.sim import simulation
from tenseg_sim.sim.resolve import resolve
result = simulation.run(*resolve("default", "global"))
after = signatures()
print(json.dumps({"success": result.metrics["success"], "warmed": sum(map(len, before.values())),
                  "new": {k: sorted(v - before.get(k, set())) for k, v in after.items() if v - before.get(k, set())}}))
"""


@pytest.mark.xdist_group("warmup")
def test_after_the_warm_up_the_default_run_calls_no_kernel_with_new_argument_types():
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=900,
                          env={**os.environ, "PYTHONPATH": str(SRC)})
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.splitlines()[-1])
    assert out["success"] and out["warmed"] >= 20 and out["new"] == {}
    assert proc.stderr.startswith("tenseg-sim: warm-up took ")  # the one line of the command in a log

