"""Closed-loop benchmark: where an episode's wall time goes, against the step QP of ``bench_qp.py``.

    python scripts/bench_loop.py [--segments 10,20,50] [--obstacles 10] [--seed 0] [--clutter 0]
                                 [--controller global] [--json FILE]

For each n, one episode of the ``random`` generator (n segments, ``--obstacles`` disks, ``--seed``)
is run with the preset and its ``metrics.json`` time split printed: planning, rollout, control,
physics, records and the rest, summing to the wall time. In the same process ``bench_qp.py``'s
whole DAQP step (state, assembly, solve, check; 300 steps of its curl sequence) is timed at the
same n and m, and the ratio of the loop's control step to it is printed, with wall / physics.
With ``--clutter K`` the first K cases of the success benchmark's clutter category are run too,
and the median wall / physics over those the local method finished (the rollout reached the goal)
is printed. The ratios are the figures to compare: a loaded machine slows both sides alike.
"""

import argparse
import json

import numpy as np
from bench_qp import sequence, time_solver  # scripts/ is on the path when run as a script

from tenseg_sim.redundancy import make_solver
from tenseg_sim.sim import simulation
from tenseg_sim.sim.resolve import resolve
from tenseg_sim.studies import benchmark
from tenseg_sim.studies.generators import generate

#: The parts of ``wall_time`` in ``metrics.json``, in the table's order.
PARTS = ("plan_time", "rollout_time", "control_time", "physics_time", "record_time", "other_time")


def qp_step_us(n: int, m: int, steps: int = 300) -> float:
    """Median wall time of ``bench_qp.py``'s whole DAQP step at ``n``, ``m`` [us]."""
    rng = np.random.default_rng(0)
    seq, robot, centers, radii, _ = sequence(n, m, steps, rng)
    solver = make_solver("daqp")
    time_solver(solver, seq[:5], robot, centers, radii)  # load the kernels
    return float(np.median(time_solver(solver, seq, robot, centers, radii)))


def episode(n: int, m: int, seed: int, controller: str) -> dict:
    """The metrics of one episode of the ``random`` generator."""
    return simulation.run(*resolve(generate("random", seed, n, m), controller, [])).metrics


def split(metrics: dict) -> dict:
    """The parts of the wall time; from a revision before the split, the rollout from ``strategy`` and the rest."""
    if "other_time" in metrics:
        return metrics
    parts = {k: metrics.get(k, 0.0) for k in PARTS}
    parts["rollout_time"] = (metrics["strategy"].get("rollout") or {}).get("time_s", 0.0)
    parts["other_time"] = metrics["wall_time"] - sum(v for k, v in parts.items() if k != "other_time")
    return {**metrics, **parts}


def row(label: str, metrics: dict, qp_us: float | None) -> dict:
    """One line of the table, printed; its figures."""
    metrics = split(metrics)
    out = {"case": label, "steps": metrics["steps"], "success": metrics["success"], "wall_time": metrics["wall_time"],
           **{k: metrics[k] for k in PARTS}, "control_step_us": metrics["control_step_us"], "qp_step_us": qp_us}
    out["wall_over_physics"] = metrics["wall_time"] / max(metrics["physics_time"], 1e-9)
    out["control_over_qp"] = None if qp_us is None else metrics["control_step_us"] / qp_us
    parts = " ".join(f"{metrics[k]:7.2f}" for k in PARTS)
    ratio = "" if qp_us is None else f"{qp_us:7.1f} {out['control_over_qp']:6.1f}"
    print(f"{label:>14} {metrics['steps']:>5} {metrics['wall_time']:7.2f} {parts} {metrics['control_step_us']:8.0f} "
          f"{out['wall_over_physics']:6.2f} {ratio}", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", default="10,20,50")
    ap.add_argument("--obstacles", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--clutter", type=int, default=0, help="cases of the clutter category to run too")
    ap.add_argument("--controller", default="global")
    ap.add_argument("--json")
    args = ap.parse_args()
    episode(4, 1, 0, args.controller)  # compile or load every kernel before timing
    print(f"{'case':>14} {'steps':>5} {'wall':>7} {'plan':>7} {'rollout':>7} {'control':>7} {'physics':>7} "
          f"{'record':>7} {'other':>7} {'ctl [us]':>8} {'w/phys':>6} {'qp [us]':>7} {'ctl/qp':>6}")
    rows = []
    for n in (int(v) for v in args.segments.split(",")):
        metrics = episode(n, args.obstacles, args.seed, args.controller)
        rows.append(row(f"random n={n}", metrics, qp_step_us(n, args.obstacles)))
    finished = []
    for i in range(args.clutter):
        case = benchmark.CATEGORIES["clutter"].make(i)
        metrics = simulation.run(case.scenario, args.controller).metrics
        rows.append(row(case.scenario.name, metrics, None))
        if (metrics["strategy"].get("rollout") or {}).get("reached"):
            finished.append(rows[-1]["wall_over_physics"])
    if finished:
        print(f"clutter: median wall / physics {np.median(finished):.2f} over the {len(finished)} of {args.clutter} "
              f"runs the local method finished")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
