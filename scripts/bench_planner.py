"""Planner benchmark on the default scenario: naive, exact, coarse-to-fine, scipy Dijkstra; visibility.

    python scripts/bench_planner.py [--sizes 20 100 200 500 1000 2000] [--repeats 5] [--json FILE]

Median wall time of the search per method and grid size, path lengths, and
ratios to naive (and to exact) measured in the same run. Naive is skipped once
its previous size took more than --naive-limit seconds (extrapolated x8 per
doubling); Dijkstra (scipy.sparse.csgraph on the explicit edge list of the
same graph) is run while the graph has at most --dijkstra-edges edges.

A second table times the visibility planner (no grid) against exact on the
default 201x201 grid, in the same run, on: the default scenario,
scripts/detour.toml, a cup of circles round the goal with no monotone path
(there exact fails and falls back to visibility, and its time is of both), and
15 random obstacles (the ``random`` generator, seed 0).
"""

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from tenseg_sim.config.scenario import Obstacle, Robot, Scenario
from tenseg_sim.config.settings import PlannerSettings
from tenseg_sim.path import planning
from tenseg_sim.path.grid import inflated_circles, make_grid, occupancy, workspace_radius
from tenseg_sim.robot import geometry, kinematics
from tenseg_sim.studies.generators import GENERATORS


def dijkstra_time(sc, rows, cols):
    """Build the explicit graph (untimed), then time scipy's Dijkstra."""
    grid = make_grid(sc, rows, cols)
    circles = inflated_circles(sc, sc.planner.settings().margin)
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


def cup():
    """Six circles round the goal, open away from the start: every path must pass the goal and come back."""
    goal = np.array([0.3, 0.55])
    p0 = kinematics.forward([0.1] * 10, 0.05)[1]
    towards_start = np.arctan2(*(p0 - goal)[::-1])
    angles = towards_start + np.linspace(-np.pi / 2 - 0.3, np.pi / 2 + 0.3, 6)
    obstacles = tuple(Obstacle(tuple(goal + 0.15 * np.array([np.cos(a), np.sin(a)])), 0.03) for a in angles)
    return Scenario("cup (no monotone path)", Robot(10, 0.03, 0.05), tuple(goal), (0.1,) * 10, obstacles)


def visibility_cases():
    detour = Path(__file__).with_name("detour.toml")
    return [Scenario.load("default"), Scenario.load(str(detour)), cup(),
            GENERATORS["random"].make(0, segments=12, obstacles=15)]


def visibility_table(repeats, rows_out):
    """Visibility against exact (201x201) on each case, timed in the same run."""
    print(f"\n{'scenario':>24} {'obstacles':>9} {'method':>18} {'median [ms]':>12} {'length [m]':>11} {'vs exact':>9}")
    for sc in visibility_cases():
        res = {}
        for method in ("exact", "visibility"):
            paths = [planning.plan(sc, PlannerSettings(method=method)) for _ in range(repeats)]
            label = f"{method} -> visibility" if paths[0].fallback else method
            res[label] = statistics.median(p.time_s for p in paths), paths[0].length
        t_exact = next(iter(res.values()))[0]
        for label, (t, length) in res.items():
            print(f"{sc.name:>24} {len(sc.obstacles):>9} {label:>18} {t * 1e3:12.3f} {length:11.6f} {t_exact / t:9.2f}")
            rows_out.append({"scenario": sc.name, "method": label, "rows": 201, "cols": 201, "median_s": t,
                             "length": length})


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
    visibility_table(args.repeats, rows_out)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows_out, f, indent=1)


if __name__ == "__main__":
    main()
