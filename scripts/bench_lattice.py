"""3D lattice planner benchmark: the monotone DP, coarse-to-fine, the full-lattice A*, scipy's Dijkstra.

    python scripts/bench_lattice.py [--sizes 20 40 100] [--repeats 3] [--extent 0.4] [--max-slope 2]
        [--coarse-factor 4] [--scipy-max 40] [--json FILE]

One case: a reach-1.2 m workspace, start and goal 1.2 m apart, five spheres and a capsule between them,
margin 0.01 m. For each lattice size N (N x N x N nodes) the median wall time of the exact monotone DP on the
whole lattice (``coarse_factor = 1``), of ``dp`` (the same optimum, searched within the ellipsoid that a
coarse-to-fine length bounds), ``dp-coarse-to-fine`` and ``shortest`` (the A* of the fallback on the full
26-neighbour lattice), and up to ``--scipy-max`` the time of ``scipy.sparse.csgraph.dijkstra`` on the explicit
monotone DAG (the same nodes, moves and exact edge checks; building it is not timed). ``vs whole``: the time of the
whole-lattice DP over the method's, measured in the same run. The numba kernels are loaded first (``warm_up``, not
timed).
"""

import argparse
import dataclasses
import json
import statistics
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from tenseg_sim.path import lattice
from tenseg_sim.path import lattice_kernels as kernels

START, GOAL, REACH = np.array([0.7, -0.6, 0.2]), np.array([0.3, 0.5, 0.6]), 1.2
SPHERES = ([0.55, -0.25, 0.3, 0.08], [0.45, 0.05, 0.45, 0.1], [0.4, 0.3, 0.4, 0.07], [0.6, 0.0, 0.25, 0.06],
           [0.35, 0.2, 0.65, 0.05])
METHOD = "dp-coarse-to-fine"
CAPSULE = ([0.5, -0.1, 0.0], [0.5, -0.1, 0.8], 0.04)


def obstacles():
    starts = np.array([s[:3] for s in SPHERES] + [CAPSULE[0]])
    ends = np.array([s[:3] for s in SPHERES] + [CAPSULE[1]])
    return starts, ends, np.array([s[3] for s in SPHERES] + [CAPSULE[2]])


def point_distances(x, a, b):
    """Distances from points x (..., 3) to the segment a b (3,)."""
    e = b - a
    t = np.clip((x - a) @ e / max(e @ e, 1e-300), 0.0, 1.0)
    return np.linalg.norm(x - a - t[..., None] * e, axis=-1)


def segment_distances(p, q, a, b):
    """Distances between segments p q (n, 3) and a b (3,) (the clamped closest points, vectorised)."""
    d1, d2, r = q - p, b - a, p - a
    aa, e, f = np.sum(d1 * d1, axis=1), d2 @ d2, r @ d2
    if e <= 1e-24:
        s = np.clip(-np.sum(d1 * r, axis=1) / aa, 0.0, 1.0)
        return np.linalg.norm(r + s[:, None] * d1, axis=1)
    c, bb = np.sum(d1 * r, axis=1), d1 @ d2
    denom = aa * e - bb * bb
    s = np.where(denom > 0, np.clip((bb * f - c * e) / np.where(denom > 0, denom, 1.0), 0.0, 1.0), 0.0)
    t = (bb * s + f) / e
    s = np.where(t < 0, np.clip(-c / aa, 0.0, 1.0), np.where(t > 1, np.clip((bb - c) / aa, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(r + s[:, None] * d1 - t[:, None] * d2, axis=1)


def monotone_dag(lat, caps, reach):
    """The DP's graph as an explicit sparse matrix: free nodes, moves within ``reach`` cells, clear edges."""
    cols, nv, nw = lat.shape
    idx = np.arange(cols * nv * nw).reshape(lat.shape)
    pts = lat.points(*np.meshgrid(np.arange(cols), np.arange(nv), np.arange(nw), indexing="ij"))
    clear = np.linalg.norm(pts, axis=-1) <= lat.rmax
    for k in range(len(caps)):
        clear &= point_distances(pts, caps[k, :3], caps[k, 3:6]) > caps[k, 6]
    src, dst, cost = [], [], []
    for di in range(-reach, reach + 1):
        for dj in range(-reach, reach + 1):
            i = np.arange(max(0, -di), min(nv, nv - di))
            j = np.arange(max(0, -dj), min(nw, nw - dj))
            s = idx[:-1, i[:, None], j[None, :]].ravel()
            t = idx[1:, (i + di)[:, None], (j + dj)[None, :]].ravel()
            keep = clear.ravel()[s] & clear.ravel()[t]
            s, t = s[keep], t[keep]
            p, q = pts.reshape(-1, 3)[s], pts.reshape(-1, 3)[t]
            for k in range(len(caps)):
                near = segment_distances(p, q, caps[k, :3], caps[k, 3:6]) > caps[k, 6]
                p, q, s, t = p[near], q[near], s[near], t[near]
            src.append(s)
            dst.append(t)
            cost.append(np.linalg.norm(q - p, axis=1))
    n = idx.size
    return sp.csr_matrix((np.concatenate(cost), (np.concatenate(src), np.concatenate(dst))), shape=(n, n))


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def run_size(n, args):
    base = lattice.LatticeSettings((n, n, n), extent=args.extent, max_slope=args.max_slope,
                                   coarse_factor=args.coarse_factor)
    starts, ends, radii = obstacles()
    res = {}
    for label, settings in (("dp, whole lattice", dataclasses.replace(base, coarse_factor=1)), ("dp", base),
                            (f"dp-coarse-to-fine/{args.coarse_factor}", dataclasses.replace(base, method=METHOD))):
        t, path = timed(lambda st=settings: lattice.plan_path(START, GOAL, starts, ends, radii, REACH, st),
                        args.repeats)
        res[label] = t, path.length
    lat, caps = lattice.prepare(START, GOAL, starts, ends, radii, REACH, base)
    t, (length, _) = timed(lambda: kernels.shortest(lat.geo(), caps, n, n, n), args.repeats)
    res["shortest (A*, 26-nbr)"] = t, length
    reach = lattice.transverse_reach(lat, args.max_slope)
    if n <= args.scipy_max:
        graph = monotone_dag(lat, caps, reach)
        i0, j0 = lat.centre
        start, goal = np.ravel_multi_index((0, i0, j0), lat.shape), np.ravel_multi_index((n - 1, i0, j0), lat.shape)
        t, d = timed(lambda: dijkstra(graph, indices=start), args.repeats)
        res["scipy dijkstra (DAG)"] = t, float(d[goal])
    return res, reach


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 40, 100])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--extent", type=float, default=0.4, help="half-width of the transverse box [m]")
    ap.add_argument("--max-slope", type=float, default=2.0)
    ap.add_argument("--coarse-factor", type=int, default=4)
    ap.add_argument("--scipy-max", type=int, default=40, help="largest N for the explicit-DAG scipy reference")
    ap.add_argument("--json")
    args = ap.parse_args()
    t = time.perf_counter()
    lattice.warm_up()
    print(f"kernels loaded in {time.perf_counter() - t:.2f} s (not timed below)")
    rows = []
    print(f"{'lattice':>13} {'cells/step':>10} {'method':>24} {'median [ms]':>12} {'length [m]':>12} {'vs whole':>8}")
    for n in args.sizes:
        res, reach = run_size(n, args)
        t_dp = res["dp, whole lattice"][0]
        for method, (t, length) in res.items():
            print(f"{f'{n}x{n}x{n}':>13} {reach:>10} {method:>24} {t * 1e3:12.2f} {length:12.6f} {t_dp / t:8.2f}")
            rows.append({"size": n, "transverse_reach": reach, "method": method, "median_s": t, "length": length})
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
