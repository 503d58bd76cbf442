"""Safety falsification benchmark: dense random fields, every safe preset, zero contacts required.

    python scripts/bench_safety.py [--seeds 0:999] [--controllers global,paper,osqp,daqp] [--workers 2]
                                   [--set KEY=VALUE ...] [--out runs/bench_safety] [--json FILE]

Each seed is a scenario of the ``dense`` generator (:class:`tenseg_sim.studies.generators.Dense`:
n 4-30, three link shapes, 8-14 obstacles, straight, bent and wavy starts, up to three
obstacles 1-10 mm from the start body, inside the disk rows' margin). Every preset runs every
scenario for at most 10 s simulated (``loop.timeout``). The episodes run through the sweep
machinery, so the benchmark is seeded and resumable: run it again with the same arguments and
it continues where it stopped (``OUT/results.csv``). It prints, per preset: the episodes, the
contacts (required: 0) and the episodes with any, the self-contacts, the episodes with a
snap-through, the smallest clearance MuJoCo measured, the smallest exact clearance of
any commanded (reference) pose, the tracking error, the success rate (not the point of this
benchmark: short episodes in dense fields) and the stop reasons. ``--set`` fixes a field in every
episode as ``tenseg-sim sweep --set`` does, e.g. ``--set motion.attempts=1`` (one joint-space
search of 2,000 motions checked: the global preset's planning budget decides how often it reaches the
goal, not whether it touches anything, and failed series of 26,000 would dominate the benchmark's time).
"""

import argparse
import collections
import json
import re
from pathlib import Path

from tenseg_sim.config.overrides import parse_assignment
from tenseg_sim.studies.stats import rate
from tenseg_sim.studies.sweep import SweepSpec, parse_range, read_results, sweep


def fmt(v):
    return f"{1e3 * v:.2f}" if v is not None else "n/a"


def reason_class(reason):
    return re.sub(r"[\d.]+", "#", str(reason).split(" (")[0].split(":")[0])


def summary(rows, controllers):
    print(f"\n{'preset':8} {'episodes':>8} {'errors':>6} {'contacts':>8} {'with':>5} {'self':>5} {'snaps':>5} "
          f"{'min clear [mm]':>14} "
          f"{'min ref clear [mm]':>18} {'max track [mm]':>14}  success")
    table = []
    for c in controllers:
        mine = [r for r in rows if r.get("controller") == c]
        ran = [r for r in mine if not r.get("error")]
        clear = [r["min_clearance"] for r in ran if r.get("min_clearance") is not None]
        ref = [r["min_reference_clearance"] for r in ran if r.get("min_reference_clearance") is not None]
        track = [r["max_tracking_error"] for r in ran if r.get("max_tracking_error") is not None]
        contacts = sum(int(r["contacts"] or 0) for r in ran)
        touched = sum(1 for r in ran if r["contacts"])
        itself = sum(int(r.get("self_contacts") or 0) for r in ran)
        snapped = sum(1 for r in ran if r.get("snap_throughs"))
        ok = sum(1 for r in ran if r["success"])
        row = {"controller": c, "episodes": len(mine), "errors": len(mine) - len(ran), "contacts": contacts,
               "episodes_with_contacts": touched, "self_contacts": itself,
               "episodes_with_snap_throughs": snapped, "min_clearance": min(clear, default=None),
               "min_reference_clearance": min(ref, default=None), "max_tracking_error": max(track, default=None),
               "successes": ok, "reasons": dict(collections.Counter(reason_class(r["reason"]) for r in mine
                                                                   if not r["success"]))}
        table.append(row)
        print(f"{c:8} {len(mine):>8} {row['errors']:>6} {contacts:>8} {touched:>5} {itself:>5} {snapped:>5} "
              f"{fmt(row['min_clearance']):>14} "
              f"{fmt(row['min_reference_clearance']):>18} {fmt(row['max_tracking_error']):>14}  {rate(ok, len(ran))}")
    for row in table:
        print(f"  {row['controller']}: stops {row['reasons']}")
    return table


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0:999")
    ap.add_argument("--controllers", default="global,paper,osqp,daqp")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--out", default="runs/bench_safety")
    ap.add_argument("--json")
    args = ap.parse_args()
    controllers = tuple(args.controllers.split(","))
    spec = SweepSpec("dense", None, tuple(parse_range(args.seeds, "--seeds", integer=True)),
                     (("controller", controllers), ("loop.timeout", (10.0,)),
                      *((key, (value,)) for key, value in map(parse_assignment, args.set))))
    rows = read_results(sweep(spec, args.out, workers=args.workers))
    table = summary(rows, controllers)
    if args.json:
        Path(args.json).write_text(json.dumps(table, indent=1))


if __name__ == "__main__":
    main()
