"""Spatial step benchmark: the whole spatial step at 40 hinges against the planar step at 20 (issue 27).

    python scripts/bench_spatial_qp.py [--steps 300] [--passes 3] [--seed 0]

The planar step is ``bench_qp.py``'s (the paper's tasks and limits, state + assembly + DAQP + the
check of ``Solver.solve``) on its sequence at n = 20, m = 10. The spatial step is the same tasks
and limits at n = 40 among 10 obstacles (spheres and capsules placed 0-4 cm beyond the margin of
random triangles of a gentle 3D curl), the end effector circling 1 mm per step: the state
(kinematics, triangles, gap bounds), the assembly with exact distances where a row is possible,
DAQP, and the exact check of ``SpatialStep.solve``; then the same with the self rows of the default
step. The cases are timed interleaved, step by step, each with its own warm-started solver, so
that a machine whose speed drifts during the run slows them alike; each case reports the pass
with the smallest median. Prints a table with the ratio of each median to the planar one, by the
wall clock and by the process's CPU time (which leaves out the time other jobs hold the cores).
"""

import argparse
import time

import numpy as np
from bench_qp import STEP, sequence  # scripts/ is on the path when run as a script

from tenseg_sim.redundancy import StepState, make_solver
from tenseg_sim.redundancy.assembly import DEFAULT_TASKS, PAPER_LIMITS
from tenseg_sim.redundancy.spatial_state import SpatialStepState
from tenseg_sim.redundancy.spatial_step import SpatialStep
from tenseg_sim.robot import spatial_body

A, B = 0.03, 0.05
PAPER = SpatialStep(DEFAULT_TASKS, PAPER_LIMITS)
WITH_SELF = SpatialStep()


def spatial_scene(n, m, rng):
    """A gentle 3D curl and ``m`` obstacles (every third a capsule) 0-4 cm beyond the margin of random triangles."""
    q = np.where(np.arange(n) % 2 == 0, 1.2 / n, -0.6 / n)
    tris = spatial_body.triangles(q, A, B)
    starts, ends, radii = [], [], []
    while len(radii) < m:
        t, r = rng.integers(4, tris.shape[0]), rng.uniform(0.01, 0.04)
        u = rng.normal(size=3)
        c = tris[t].mean(axis=0) + (r + rng.uniform(0.02, 0.1)) * u / np.linalg.norm(u)
        e = c + (rng.normal(size=3) * 0.05 if len(radii) % 3 == 2 else 0.0)
        gap = spatial_body.obstacle_distances(tris, c[None], np.atleast_2d(e), np.array([r]))[0].min()
        if PAPER.margin < gap < PAPER.margin + 0.04:
            starts.append(c)
            ends.append(e)
            radii.append(r)
    return q, np.array(starts), np.array(ends), np.array(radii)


def spatial_sequence(n, m, steps, rng):
    """Problem inputs (q, dp): the end effector circles 1 mm per step in the yz plane, driven by daqp."""
    q, starts, ends, radii = spatial_scene(n, m, rng)
    solver, out = make_solver("daqp"), []
    for k in range(steps):
        angle = 2 * np.pi * k / steps
        dp = 0.001 * np.array([0.0, np.cos(angle), np.sin(angle)])
        out.append((q.copy(), dp))
        q = q + PAPER.solve(solver, SpatialStepState.evaluate(q, A, B, starts, ends, radii, dp)).dq
    return out, (starts, ends, radii)


def timed(cases, steps, passes, clock):
    """Per case, the step times [us] by ``clock`` of the pass with the smallest median (cases interleaved)."""
    best = dict.fromkeys(cases)
    for _ in range(passes):
        runs = {name: (make_solver("daqp"), []) for name in cases}
        for i in range(steps):
            for name, take in cases.items():
                solver, times = runs[name]
                t = clock()
                take(solver, i)
                times.append(clock() - t)
        for name, (_, times) in runs.items():
            t = np.array(times) * 1e6
            best[name] = t if best[name] is None or np.median(t) < np.median(best[name]) else best[name]
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--passes", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    planar, robot, centers, radii, _ = sequence(20, 10, args.steps, rng)
    spatial, scene = spatial_sequence(40, 10, args.steps, rng)

    def planar_step(solver, i):
        q, dp = planar[i]
        solver.solve(STEP.build(StepState.evaluate(q, robot, centers, radii, dp)))

    def spatial_step(step, check):
        def take(solver, i):
            state = SpatialStepState.evaluate(spatial[i][0], A, B, *scene, spatial[i][1])
            return step.solve(solver, state) if check else solver.solve(step.build(state))
        return take

    cases = {"planar n=20 m=10 (bench_qp.py)": planar_step,
             "spatial n=40 m=10, no exact check": spatial_step(PAPER, False),
             "spatial n=40 m=10": spatial_step(PAPER, True),
             "spatial n=40 m=10 + self rows": spatial_step(WITH_SELF, True)}
    timed(cases, 5, 1, time.perf_counter)  # load the compiled kernels
    for clock, label in ((time.perf_counter, "wall"), (time.process_time, "process CPU")):
        times = timed(cases, args.steps, args.passes, clock)
        base = np.median(times["planar n=20 m=10 (bench_qp.py)"])
        print(f"\nwhole step, daqp, {args.steps} steps, best of {args.passes} interleaved passes, {label} time")
        print(f"{'case':36s} {'median [us]':>12} {'p95 [us]':>10} {'/ planar':>9}")
        for name, t in times.items():
            print(f"{name:36s} {np.median(t):12.1f} {np.percentile(t, 95):10.1f} {np.median(t) / base:9.2f}")


if __name__ == "__main__":
    main()
