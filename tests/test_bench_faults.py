"""``scripts/bench_faults.py --only``: the settings named, with the fault-free case they are paired against."""

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench_faults.py"


def bench():
    spec = importlib.util.spec_from_file_location("bench_faults", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_only_keeps_the_named_settings_and_the_none_case_they_pair_against():
    b = bench()
    every = list(b.episodes(["global"], range(2), "past"))
    some = list(b.episodes(["global"], range(2), "past", [("sensor_noise", "0.004"), ("delay", None), ("broken", "1")]))
    kinds = {(axis, magnitude) for axis, magnitude, _ in some}
    assert kinds == {("none", 0.0), ("sensor_noise", 0.004), ("delay", 0.04), ("broken", 1)}
    assert len(some) == 6 * 4 and len(every) == 6 * 11  # 4 shipped + 2 random scenarios
    assert {ep.id for _, _, ep in some} <= {ep.id for _, _, ep in every}  # the same episodes: results resume
