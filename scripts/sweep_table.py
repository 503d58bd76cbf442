"""Tables of a sweep's results: success with 95 % Wilson intervals, contacts, snap-throughs, timeouts, speed.

    python scripts/sweep_table.py RESULTS.csv [MORE.csv ...] [--by controller,robot.damping_ratio]
                                  [--bins 3:12,13:30,31:50] [--plots OUT]

Rows are grouped by the ``--by`` columns (any column of ``results.csv``) and, with ``--bins``, by
bins of the number of segments. Per group: episodes, success ``k/N (p %, CI)``, obstacle
contacts and self-contacts summed, episodes with a snap-through, timeouts (reason starting
``timeout``), episodes proven infeasible (the planner's proof, :mod:`tenseg_sim.motion.feasibility`:
no motion keeping its margin reaches the goal), episodes that raised, and the mean speed to the
goal [m/s] of those that arrived.
Several files are read as one (e.g. sweeps of one scenario set run per controller); ``--plots``
draws the sweep's summary figures of all of them into OUT (:func:`tenseg_sim.studies.sweep_plots.plot_sweep`).
"""

import argparse
import collections
import math
from pathlib import Path

from tenseg_sim.motion.feasibility import INFEASIBLE
from tenseg_sim.studies.stats import rate
from tenseg_sim.studies.sweep import parse_range, read_results
from tenseg_sim.studies.sweep_plots import plot_sweep


def _number(value):
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _order(value):
    """Numbers and bins ``lo-hi`` in numeric order, after them the rest by name."""
    head = value.split("-")[0] if "-" in value[1:] else value
    x = _number(head)
    return (0, x, "") if x is not None else (1, 0.0, value)


def _bin(n, bins):
    for lo, hi in bins:
        if lo <= n <= hi:
            return f"{lo}-{hi}"
    return "other"


def table(rows, by, bins):
    """Print one line per group of ``rows``."""
    groups = collections.defaultdict(list)
    for r in rows:
        key = tuple(str(r.get(k, "")) for k in by)
        if bins:
            key += (_bin(int(r["segments"]), bins),)
        groups[key].append(r)
    head = [*by, *(["n"] if bins else [])]
    print(" ".join(f"{h:>12}" for h in head) + f" {'N':>5} {'success (95 % Wilson CI)':>34} {'contacts':>8} "
          f"{'self':>6} {'snaps':>5} {'timeouts':>8} {'infeasible':>10} {'errors':>6} {'speed [m/s]':>11}")
    for key in sorted(groups, key=lambda k: [_order(v) for v in k]):
        g = groups[key]
        ok = sum(str(r["success"]) == "True" for r in g)
        speeds = [s for s in (_number(r.get("speed")) for r in g) if s is not None]
        print(" ".join(f"{v:>12}" for v in key)
              + f" {len(g):>5} {rate(ok, len(g)):>34} {sum(int(_number(r.get('contacts')) or 0) for r in g):>8} "
              f"{sum(int(_number(r.get('self_contacts')) or 0) for r in g):>6} "
              f"{sum((_number(r.get('snap_throughs')) or 0) > 0 for r in g):>5} "
              f"{sum(str(r.get('reason', '')).startswith('timeout') for r in g):>8} "
              f"{sum(INFEASIBLE in str(r.get('reason', '')) for r in g):>10} "
              f"{sum(bool(r.get('error')) for r in g):>6} "
              f"{(sum(speeds) / len(speeds) if speeds else float('nan')):>11.4f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="+")
    ap.add_argument("--by", default="controller", help="comma-separated columns to group by")
    ap.add_argument("--bins", default="", help="bins of n, e.g. 3:12,13:30,31:50")
    ap.add_argument("--plots", help="folder for the summary figures of all the rows")
    args = ap.parse_args()
    bins = [tuple(parse_range(b, "bins", integer=True)[i] for i in (0, -1)) for b in args.bins.split(",") if b]
    rows = [r for path in args.results for r in read_results(path)]
    table(rows, [c for c in args.by.split(",") if c], bins)
    if args.plots:
        Path(args.plots).mkdir(parents=True, exist_ok=True)
        print("wrote", ", ".join(str(p) for p in plot_sweep(rows, args.plots)))


if __name__ == "__main__":
    main()
