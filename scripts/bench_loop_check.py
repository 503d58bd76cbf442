"""Behaviour check for speed work: the same runs, bit for bit, at two revisions.

    PYTHONPATH=OLD/src python scripts/bench_loop_check.py snapshot before.pkl [CASE ...]
    PYTHONPATH=NEW/src python scripts/bench_loop_check.py snapshot after.pkl [CASE ...]
    python scripts/bench_loop_check.py compare before.pkl after.pkl

A case is a shipped scenario (``default``, ``narrow-gap``), a success-benchmark case
(``clutter:0``, ``long:1``) or a ``random`` generator scene (``random:N,SEED,M``), each run with the
``global`` preset. ``snapshot`` stores every run's metrics and trajectory; ``compare`` prints, per
case, the metrics that differ (every field but the wall times and the revision; the strategy's
``*_s`` entries, its plans' seconds, likewise) and the trajectory columns that are not equal bit for bit.
"""

import argparse
import pickle
import time

import numpy as np

#: Fields that measure the machine, not the run.
TIMES = {"wall_time", "plan_time", "motion_plan_time", "rollout_time", "control_time", "physics_time", "record_time",
         "other_time", "control_step_us", "git_revision"}
#: The cases of docs/performance.md.
CASES = ("default", "narrow-gap", "clutter:0", "random:50,0,12")


def case(name: str):
    """The scenario and preset of a case name."""
    from tenseg_sim.sim.resolve import resolve
    from tenseg_sim.studies import benchmark
    from tenseg_sim.studies.generators import generate

    kind, _, arg = name.partition(":")
    if kind in benchmark.CATEGORIES:
        return benchmark.CATEGORIES[kind].make(int(arg)).scenario, "global"
    if kind == "random":
        n, seed, m = (int(x) for x in arg.split(","))
        return resolve(generate("random", seed, n, m), "global", [])
    return resolve(kind, "global", [])


def snapshot(out: str, names: list[str]) -> None:
    """Run the cases; store their metrics and trajectories in ``out``."""
    from tenseg_sim.sim import simulation

    runs = {}
    for name in names:
        t = time.perf_counter()
        result = simulation.run(*case(name))
        runs[name] = {"metrics": result.metrics, "traj": result.trajectory.arrays(), "wall": time.perf_counter() - t}
        print(f"{name}: {result.metrics['reason']}, {result.metrics['steps']} steps, {runs[name]['wall']:.1f} s",
              flush=True)
    with open(out, "wb") as f:
        pickle.dump(runs, f)


def _untimed(value):
    """``value`` without its wall times: the entries named ``*_s`` (the strategy's and the plans' seconds)."""
    if isinstance(value, dict):
        return {k: _untimed(v) for k, v in value.items() if not k.endswith("_s")}
    if isinstance(value, list):
        return [_untimed(v) for v in value]
    return value


def compare(before: str, after: str) -> None:
    """Print what differs between two snapshots."""
    with open(before, "rb") as f, open(after, "rb") as g:
        a, b = pickle.load(f), pickle.load(g)
    for name in a.keys() & b.keys():
        ma, mb = a[name]["metrics"], b[name]["metrics"]
        metrics = [k for k in ma if k not in TIMES and k in mb and _untimed(ma[k]) != _untimed(mb[k])]
        ta, tb = a[name]["traj"], b[name]["traj"]
        columns = [k for k in ta if ta[k].shape != tb[k].shape or not np.array_equal(
            ta[k], tb[k], equal_nan=ta[k].dtype.kind == "f")]
        print(f"{name}: metrics differing: {metrics or 'none'}; trajectory columns differing: {columns or 'none'} "
              f"({len(ta['t'])} rows); wall {a[name]['wall']:.1f} -> {b[name]['wall']:.1f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    snap = sub.add_parser("snapshot")
    snap.add_argument("out")
    snap.add_argument("cases", nargs="*", default=list(CASES))
    cmp = sub.add_parser("compare")
    cmp.add_argument("before")
    cmp.add_argument("after")
    args = ap.parse_args()
    if args.command == "snapshot":
        snapshot(args.out, args.cases)
    else:
        compare(args.before, args.after)


if __name__ == "__main__":
    main()
