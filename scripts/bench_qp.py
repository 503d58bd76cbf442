"""Redundancy-step benchmark: the whole step (state, assembly, solve, check) per solver.

    python scripts/bench_qp.py [--steps 300] [--self-only] [--json FILE]

For each n in {5, 10, 20, 50} and m in {1, 5, 10, 20}, a sequence of steps is generated once
(a chain curling towards obstacles placed along its body, followed with the daqp solver) and
every solver then runs the same sequence, warm-starting from its own previous step. Prints
median and p95 time per step and the ratio of medians to OSQP set up from scratch every step
("osqp-cold"), measured in the same run; then where the time of the DAQP step at n = 20,
m = 10 goes; then the self-collision case: the reference steps of a closed-loop run of the
shipped ``curl`` scenario at n = 20 among 10 obstacles, timed with the paper's step plus self rows
whose margin, ``SELF_MARGIN``, exceeds the closest approach of non-adjacent links in that run (so
they bind: since the velocity dampers the run keeps its links 14 mm apart, and rows of the
preset's 10 mm margin were never active), and with the paper's step alone (no self rows).
"""

import argparse
import json
import time

import numpy as np

from tenseg_sim.config.scenario import Obstacle, Robot, Scenario
from tenseg_sim.control import reference
from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy import OsqpSolver, Step, StepState, make_solver
from tenseg_sim.redundancy.assembly import DEFAULT_TASKS, PAPER_LIMITS
from tenseg_sim.redundancy.daqp_solver import _sense
from tenseg_sim.redundancy.limits import SelfDistance
from tenseg_sim.robot import body, kinematics
from tenseg_sim.sim import simulation

A, B = 0.03, 0.05
RB = np.hypot(A, B)
STEP = Step(DEFAULT_TASKS, PAPER_LIMITS)
#: Margin of the self rows in the self-collision case [m]: above the run's closest approach, so they bind.
SELF_MARGIN = 0.03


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
    robot = Robot(n, A, B)
    solver = make_solver("daqp")
    out, statuses = [], []
    for k in range(steps):
        angle = 2 * np.pi * k / steps
        dp = 0.001 * np.array([np.cos(angle), np.sin(angle)])
        out.append((q.copy(), dp))
        result = solver.solve(STEP.build(StepState.evaluate(q, robot, centers, radii, dp)))
        statuses.append(result.status)
        q = q + result.dq
    return out, robot, centers, radii, statuses


def time_solver(solver, seq, robot, centers, radii):
    times = []
    for q, dp in seq:
        t = time.perf_counter()
        try:
            solver.solve(STEP.build(StepState.evaluate(q, robot, centers, radii, dp)))
        except SolverError:
            pass
        times.append(time.perf_counter() - t)
    return np.array(times) * 1e6


def solvers():
    return {"paper": make_solver("paper"), "osqp": make_solver("osqp"), "daqp": make_solver("daqp"),
            "pinv": make_solver("pinv"), "osqp-cold": OsqpSolver(reuse=False, shortcut=False)}


def breakdown(seq, robot, centers, radii, repeats=5):
    """Median time of each part of the DAQP step [us], each part timed over the whole sequence."""
    import daqp

    solver = make_solver("daqp")
    states = [StepState.evaluate(q, robot, centers, radii, dp) for q, dp in seq]
    qps = [STEP.build(s) for s in states]
    senses = [_sense(p.n, p.b.size, p.slots, np.zeros(0, np.bool_)) for p in qps]
    parts = {
        "state (FK + Jacobians)": lambda i: StepState.evaluate(seq[i][0], robot, centers, radii, seq[i][1]),
        "assembly (tasks + limits, one compiled call)": lambda i: STEP.build(states[i]),
        "daqp.solve alone": lambda i: daqp.solve(qps[i].H, qps[i].c, qps[i].rows, qps[i].upper, qps[i].lower,
                                                 senses[i]),
        "Solver.solve (daqp + relaxed when needed + check)": lambda i: solver.solve(qps[i]),
    }
    out = {}
    for name, f in parts.items():
        best = np.inf
        for _ in range(repeats):
            t = time.perf_counter()
            for i in range(len(seq)):
                f(i)
            best = min(best, (time.perf_counter() - t) / len(seq) * 1e6)
        out[name] = best
    return out


def curl_case(rng):
    """Reference steps (q, dp) of a daqp run of curl at n = 20 among 10 obstacles clear of its motion."""
    free = Scenario.load("curl").with_robot(segments=20)
    poses = simulation.run(free, "daqp").trajectory.arrays()["q"]
    placed = []
    while len(placed) < 10:
        c, r = rng.uniform([-1.0, -1.5], [1.5, 1.0]), rng.uniform(0.03, 0.06)
        if min(body.clearance(q, A, B, c[None], [r]) for q in poses[::20]) > 0.05:
            placed.append(Obstacle(tuple(c), r))
    sc = Scenario("curl-20-10", free.robot, free.goal, free.start, tuple(placed))
    steps, advance = [], reference.Reference.advance

    def recording(self, dp, q_target=None, pace=1.0):
        steps.append((self.q.copy(), np.asarray(dp, dtype=float).copy()))
        return advance(self, dp, q_target, pace)

    reference.Reference.advance = recording
    try:
        metrics = simulation.run(sc, "daqp").metrics
    finally:
        reference.Reference.advance = advance
    return steps, sc, metrics


def time_curl(steps, sc, cases, repeats=5):
    """Per case, the step times [us] of the pass with the smallest median, and the steps with a self row active.

    The cases are timed interleaved, step by step, each with its own warm-started solver, so that a
    machine whose speed drifts during the run slows them alike and their ratio stays fair.
    """
    best = dict.fromkeys(cases)
    for _ in range(repeats):
        solvers = {name: make_solver("daqp") for name in cases}
        times, active = {name: [] for name in cases}, 0
        for q, dp in steps:
            for name, step in cases.items():
                t = time.perf_counter()
                r = solvers[name].solve(step.build(StepState.evaluate(q, sc.robot, sc.centers, sc.radii, dp)))
                times[name].append(time.perf_counter() - t)
                active += any(r.problem.row(s)[0] == "self_distance" for s in r.active)
        for name, t in times.items():
            t = np.array(t) * 1e6
            best[name] = t if best[name] is None or np.median(t) < np.median(best[name]) else best[name]
    return best, active


def solver_table(steps):
    """The per-solver table, printed; its rows and the breakdown of the daqp step at n = 20, m = 10."""
    rng = np.random.default_rng(0)
    rows = []
    seq, robot, c, r, _ = sequence(5, 1, 5, rng)
    for s in solvers().values():  # load compiled kernels / libraries
        time_solver(s, seq, robot, c, r)
    print(f"{'n':>3} {'m':>3} {'solver':>10} {'median [us]':>12} {'p95 [us]':>10} {'vs osqp-cold':>13}  steps")
    for n in (5, 10, 20, 50):
        for m in (1, 5, 10, 20):
            seq, robot, c, r, statuses = sequence(n, m, steps, rng)
            mix = f"{statuses.count('optimal')}/{len(statuses)} exact"
            res = {name: time_solver(s, seq, robot, c, r) for name, s in solvers().items()}
            base = np.median(res["osqp-cold"])
            for name, t in res.items():
                med, p95 = float(np.median(t)), float(np.percentile(t, 95))
                note = mix if name == "paper" else ""
                print(f"{n:>3} {m:>3} {name:>10} {med:12.1f} {p95:10.1f} {base / med:13.2f}  {note}")
                rows.append({"solver": name, "n": n, "m": m, "median_us": med, "p95_us": p95})
            if (n, m) == (20, 10):
                parts = breakdown(seq, robot, c, r)
    print("\nwhere the time of the daqp step goes, n = 20, m = 10 (best of 5 passes, mean per step):")
    for name, us in parts.items():
        print(f"  {name:48s} {us:7.1f} us")
    return rows, parts


def self_case():
    """The self-collision case, printed; its figures."""
    steps, sc, metrics = curl_case(np.random.default_rng(1))
    with_rows = Step(DEFAULT_TASKS, (*PAPER_LIMITS, SelfDistance(margin=SELF_MARGIN)))
    times, active = time_curl(steps, sc, {"with": with_rows, "without": STEP})
    with_self, without = times["with"], times["without"]
    print(f"\nself-collision case: {len(steps)} reference steps of curl, n = 20, m = 10 ({metrics['reason']}, "
          f"min self clearance {1e3 * metrics['min_self_clearance']:.1f} mm); self rows with a "
          f"{1e3 * SELF_MARGIN:g} mm margin active in {active} steps; timed interleaved, best of 5 passes")
    curl = {"with_self_median_us": float(np.median(with_self)), "with_self_p95_us": float(np.percentile(with_self, 95)),
            "without_self_median_us": float(np.median(without)), "steps": len(steps), "self_active_steps": active}
    print(f"  daqp step with self rows    {curl['with_self_median_us']:7.1f} us median, "
          f"{curl['with_self_p95_us']:7.1f} us p95")
    print(f"  daqp step without self rows {curl['without_self_median_us']:7.1f} us median; "
          f"ratio {curl['with_self_median_us'] / curl['without_self_median_us']:.2f}")
    return curl


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--self-only", action="store_true", help="only the self-collision case")
    ap.add_argument("--json")
    args = ap.parse_args()
    rows, parts = ([], {}) if args.self_only else solver_table(args.steps)
    curl = self_case()
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"steps": rows, "daqp_breakdown_us": parts, "curl": curl}, f, indent=1)


if __name__ == "__main__":
    main()
