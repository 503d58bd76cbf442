"""Redundancy-step benchmark: the whole step (FK, Jacobians, rows, solve) per solver.

    python scripts/bench_qp.py [--steps 300] [--json FILE]

For each n in {5, 10, 20, 50} and m in {1, 5, 10, 20}, a sequence of steps
is generated once (a chain curling towards obstacles placed along its body,
followed with the daqp solver) and every solver then runs the same sequence,
warm-starting from its own previous step. Prints median and p95 time per
step and the ratio of medians to OSQP set up from scratch every step
("osqp-cold"), measured in the same run.
"""

import argparse
import json
import time

import numpy as np

from tenseg_sim import kinematics
from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy import OsqpSolver, build, make_solver
from tenseg_sim.segment import working_limit
from tenseg_sim.settings import StepSettings

A, B = 0.03, 0.05
RB = np.hypot(A, B)
QMAX = working_limit(A, B)
STEP = StepSettings()


def scene(n, m, rng):
    """A gentle curl with obstacles 0-4 cm beyond the safety distance of random joints, outside the curl."""
    q = np.full(n, 0.8 / n)
    joints, ee = kinematics.forward(q, B)
    pts = np.vstack((joints[1:], ee))
    centers, radii = [], []
    while len(centers) < m:
        i = rng.integers(len(pts))
        r = rng.uniform(0.01, 0.04)
        normal = np.array([np.sin(q[: i + 1].sum()), -np.cos(q[: i + 1].sum())])  # outer side of the curl
        c = pts[i] + normal * (r + RB + STEP.margin + rng.uniform(0.0, 0.04))
        if np.all(np.linalg.norm(pts - c, axis=1) > r + RB + STEP.margin):
            centers.append(c)
            radii.append(r)
    return q, np.array(centers), np.array(radii)


def sequence(n, m, steps, rng):
    """Problem inputs (q, dp): the end effector circles 1 mm per step, driven by daqp."""
    q, centers, radii = scene(n, m, rng)
    solver = make_solver("daqp")
    out, statuses = [], []
    for k in range(steps):
        angle = 2 * np.pi * k / steps
        dp = 0.001 * np.array([np.cos(angle), np.sin(angle)])
        out.append((q.copy(), dp))
        result = solver.solve(build(q, dp, B, RB, centers, radii, QMAX, STEP))
        statuses.append(result.status)
        q = q + result.dq
    return out, centers, radii, statuses


def time_solver(solver, seq, centers, radii):
    times = []
    for q, dp in seq:
        t = time.perf_counter()
        p = build(q, dp, B, RB, centers, radii, QMAX, STEP)
        try:
            solver.solve(p)
        except SolverError:
            pass
        times.append(time.perf_counter() - t)
    return np.array(times) * 1e6


def solvers():
    return {"paper": make_solver("paper"), "osqp": make_solver("osqp"), "daqp": make_solver("daqp"),
            "pinv": make_solver("pinv"), "osqp-cold": OsqpSolver(reuse=False, shortcut=False)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--json")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    seq, c, r, _ = sequence(5, 1, 5, rng)
    for s in solvers().values():  # load compiled kernels / libraries
        time_solver(s, seq, c, r)
    print(f"{'n':>3} {'m':>3} {'solver':>10} {'median [us]':>12} {'p95 [us]':>10} {'vs osqp-cold':>13}  steps")
    for n in (5, 10, 20, 50):
        for m in (1, 5, 10, 20):
            seq, c, r, statuses = sequence(n, m, args.steps, rng)
            mix = f"{statuses.count('optimal')}/{len(statuses)} exact, rows kept in " \
                  f"{sum(1 for q, dp in seq if build(q, dp, B, RB, c, r, QMAX, STEP).h.size)}"
            res = {name: time_solver(s, seq, c, r) for name, s in solvers().items()}
            base = np.median(res["osqp-cold"])
            for name, t in res.items():
                med, p95 = float(np.median(t)), float(np.percentile(t, 95))
                note = mix if name == "paper" else ""
                print(f"{n:>3} {m:>3} {name:>10} {med:12.1f} {p95:10.1f} {base / med:13.2f}  {note}")
                rows.append({"solver": name, "n": n, "m": m, "median_us": med, "p95_us": p95})
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
