"""Freeze 1,000 step problems and every solver's cold-started answer (issue 10's reference).

    python tests/data/make_step_reference.py      # writes tests/data/step_reference.npz

Run once at commit "Freeze a reference of 1,000 steps", immediately before the step QP became
tasks and limits; ``tests/test_step_reference.py`` proves that every solver still reproduces it.
Problems: n 3-50, m 0-20, the three link shapes, and four kinds in turn: feasible (``dp = J_e dq0``
for a ``dq0`` that keeps every row), random ``dp`` (often infeasible: relaxed steps), rows already
violated at ``q`` (recovery), and poses near the working limit.
"""

from pathlib import Path

import numpy as np

from tenseg_sim import kinematics
from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy import build, make_solver
from tenseg_sim.redundancy.problem import step_bounds
from tenseg_sim.segment import working_limit
from tenseg_sim.settings import StepSettings

SHAPES = ((0.03, 0.05), (0.02, 0.04), (0.025, 0.05))
SOLVERS = ("daqp", "paper", "osqp", "pinv")
STEP = StepSettings()


def problem(rng, k):
    a, b = SHAPES[k % 3]
    rb, qmax = np.hypot(a, b), working_limit(a, b)
    n, m = int(rng.integers(3, 51)), int(rng.integers(0, 21))
    kind = k % 4
    q = rng.uniform(-0.6, 0.6, n) * qmax if kind != 3 else rng.choice([-1, 1], n) * rng.uniform(0.9, 1.0, n) * qmax
    joints, ee = kinematics.forward(q, b)
    pts = np.vstack((joints[1:], ee))
    centers, radii = [], []
    while len(centers) < m:
        p = pts[rng.integers(len(pts))]
        r = rng.uniform(0.01, 0.05)
        ang = rng.uniform(0, 2 * np.pi)
        inside = kind == 2 and len(centers) < 3
        reach = r + rb + STEP.margin + (rng.uniform(-0.02, -0.001) if inside else rng.uniform(0.0, 0.03))
        c = p + reach * np.array([np.cos(ang), np.sin(ang)])
        if inside or np.all(np.linalg.norm(pts - c, axis=1) >= r + rb + STEP.margin):
            centers.append(c)
            radii.append(r)
    centers, radii = np.array(centers).reshape(-1, 2), np.array(radii)
    args = (a, b, rb, centers, radii, qmax, STEP)
    if kind == 0:
        probe = build(q, np.zeros(2), *args)
        dq0 = rng.uniform(-0.5, 0.5, n) * step_bounds(n, a, b, STEP)
        slope = probe.G @ dq0
        dq0 *= min(1.0, float(np.min(probe.h[slope < 0] / slope[slope < 0], initial=1.0)))
        dp = probe.ee_jacobian @ dq0
    else:
        dp = rng.normal(size=2) * rng.choice([1e-4, 1e-3, 1e-2])
    return a, b, q, dp, centers, radii


def main():
    rng = np.random.default_rng(20261213)
    rec = {k: [] for k in ("a", "b", "n", "m", "q", "dp", "centers", "radii")}
    out = {s: {"dq": [], "status": [], "active": [], "active_n": []} for s in SOLVERS}
    for k in range(1000):
        a, b, q, dp, centers, radii = problem(rng, k)
        for key, v in (("a", a), ("b", b), ("n", q.size), ("m", len(radii))):
            rec[key].append(v)
        rec["q"].append(q)
        rec["dp"].append(dp)
        rec["centers"].append(centers.reshape(-1))
        rec["radii"].append(radii)
        p = build(q, dp, a, b, np.hypot(a, b), centers, radii, working_limit(a, b), STEP)
        for s in SOLVERS:
            try:
                r = make_solver(s).solve(p)
                dq, status, active = r.dq, r.status, r.active
            except SolverError:
                dq, status, active = np.full(q.size, np.nan), "error", np.zeros(0, np.int64)
            out[s]["dq"].append(dq)
            out[s]["status"].append(status)
            out[s]["active"].append(np.asarray(active, np.int64))
            out[s]["active_n"].append(len(active))
    data = {k: np.concatenate(v) if k in ("q", "centers", "radii") else np.asarray(v) for k, v in rec.items()}
    for s in SOLVERS:
        data[f"{s}_dq"] = np.concatenate(out[s]["dq"])
        data[f"{s}_status"] = np.asarray(out[s]["status"])
        data[f"{s}_active"] = np.concatenate(out[s]["active"])
        data[f"{s}_active_n"] = np.asarray(out[s]["active_n"])
    np.savez_compressed(Path(__file__).with_name("step_reference.npz"), **data)
    for s in SOLVERS:
        print(s, dict(zip(*np.unique(data[f"{s}_status"], return_counts=True), strict=True)))


if __name__ == "__main__":
    main()
