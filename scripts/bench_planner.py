"""Planner benchmark on the default scenario: naive, exact, coarse-to-fine, scipy Dijkstra.

    python scripts/bench_planner.py [--sizes 20 100 200 500 1000 2000] [--repeats 5] [--json FILE]

Median wall time of the search per method and grid size, path lengths, and
ratios to naive (and to exact) measured in the same run. Naive is skipped once
its previous size took more than --naive-limit seconds (extrapolated x8 per
doubling); Dijkstra (scipy.sparse.csgraph on the explicit edge list of the
same graph) is run while the graph has at most --dijkstra-edges edges.
"""

import argparse
import json
import statistics
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from tenseg_sim import geometry, planning
from tenseg_sim.grid import inflated_circles, make_grid, occupancy, workspace_radius
from tenseg_sim.scenario import Scenario
from tenseg_sim.settings import PlannerSettings


def dijkstra_time(sc, rows, cols):
    """Build the explicit graph (untimed), then time scipy's Dijkstra."""
    grid = make_grid(sc, rows, cols)
    circles = inflated_circles(sc, sc.planner.margin)
    blocked = occupancy(grid, circles, workspace_radius(sc))
    pts = grid.nodes()
    ii, tt = np.meshgrid(np.arange(rows), np.arange(rows), indexing="ij")
    src, dst, cost = [], [], []
    for j in range(cols - 1):
        ok = ~blocked[ii, j] & ~blocked[tt, j + 1]
        ok &= geometry.segment_circle_clear(pts[ii, j], pts[tt, j + 1], circles.centers, circles.radii)
        src.append((j * rows + ii)[ok])
        dst.append(((j + 1) * rows + tt)[ok])
        cost.append(np.sqrt(((tt - ii) * grid.dv) ** 2 + grid.du**2)[ok])
    n = rows * cols
    g = sp.csr_matrix((np.concatenate(cost), (np.concatenate(src), np.concatenate(dst))), shape=(n, n))
    t = time.perf_counter()
    d = dijkstra(g, indices=grid.start_row)
    return time.perf_counter() - t, float(d[(cols - 1) * rows + grid.start_row])


def median_plan(sc, rows, cols, method, repeats):
    times, length = [], None
    for _ in range(repeats):
        p = planning.plan(sc, PlannerSettings((rows, cols), method))
        times.append(p.time_s)
        length = p.length
    return statistics.median(times), length


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 100, 200, 500, 1000, 2000])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--naive-limit", type=float, default=30.0, help="skip naive when predicted above [s]")
    ap.add_argument("--dijkstra-edges", type=float, default=3e7)
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--json")
    args = ap.parse_args()
    sc = Scenario.load(args.scenario)
    planning.warm_up()
    rows_out, naive_pred = [], 0.0
    print(f"{'grid':>11} {'method':>15} {'median [ms]':>12} {'length [m]':>14} {'vs naive':>9} {'vs exact':>9}")
    for size in args.sizes:
        res = {}
        for method in ("exact", "coarse-to-fine"):
            res[method] = median_plan(sc, size, size, method, args.repeats)
        if naive_pred <= args.naive_limit:
            res["naive"] = median_plan(sc, size, size, "naive", 1 if size >= 500 else args.repeats)
            naive_pred = res["naive"][0] * 8.0  # O(rows^3) per doubling
        if size**3 <= args.dijkstra_edges:
            res["dijkstra"] = dijkstra_time(sc, size, size)
        for method, (t, length) in res.items():
            vs_naive = f"{res['naive'][0] / t:9.1f}" if "naive" in res else f"{'-':>9}"
            vs_exact = f"{res['exact'][0] / t:9.2f}"
            print(f"{size:>5}x{size:<5} {method:>15} {t * 1e3:12.3f} {length:14.10f} {vs_naive} {vs_exact}")
            rows_out.append({"method": method, "rows": size, "cols": size, "median_s": t, "length": length})
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows_out, f, indent=1)


if __name__ == "__main__":
    main()
