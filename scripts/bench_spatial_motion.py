"""Planning time of the spatial joint-space planner (``motion.spatial_motion``) on ACROSS and random sphere clutter.

    python scripts/bench_spatial_motion.py [--sizes 6 12 24] [--scenes 3] [--spheres 6] [--seed 0]

Scenes: ACROSS (``tests/test_spatial_simulation.py``: 12 modules, a capsule across the body's sweep, where the
local method stalls), then for each size ``--scenes`` random clutter scenes: the chain straight along ``+x``, a
goal at 0.5-0.85 of the reach in the half space ``x > 0``, and ``--spheres`` balls (radius 4-8 cm, spread 5 % of
the reach) about the segment from the start's end effector to the goal; a scene is drawn again until it is valid,
its goal reachable clear (``check_reachable``) and its start pose keeps the plan's margin. Each plan starts from
the start pose with the default ``[motion]`` settings (RRT-Connect, margin 15 mm) and seed 0; time is the plan's
wall time (goal configurations, search, shortcutting), the numba kernels compiled first (not timed);
``dense [mm]`` is the smallest exact clearance (``spatial_body``, obstacles and itself) at 200 states per edge of
the plan, not timed. Prints one row per scene and the median per size.
"""

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

from tenseg_sim.config.settings import MotionPlannerSettings
from tenseg_sim.config.spatial_scenario import SpatialScenario
from tenseg_sim.errors import PlanningError, ScenarioError
from tenseg_sim.motion import spatial_motion
from tenseg_sim.robot import spatial_body

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_spatial_simulation import ACROSS  # noqa: E402

SETTINGS = MotionPlannerSettings(planners=("rrtconnect",))


def clutter(n: int, spheres: int, rng: np.random.Generator) -> SpatialScenario:
    """A random valid clutter scene of ``n`` modules whose goal is reachable clear."""
    reach = 0.1 * n
    while True:
        direction = rng.normal(size=3)
        direction[0] = abs(direction[0])
        goal = rng.uniform(0.5, 0.85) * reach * direction / np.linalg.norm(direction)
        tip = np.array([reach, 0.0, 0.0])
        balls = [{"center": (tip + t * (goal - tip) + rng.normal(0.0, 0.05 * reach, 3)).tolist(),
                  "radius": float(rng.uniform(0.04, 0.08))} for t in rng.uniform(0.1, 0.9, spheres)]
        data = {"name": f"clutter{n}", "robot": {"kind": "spatial", "segments": n, "a": 0.03, "b": 0.05},
                "goal": {"position": goal.tolist()}, "obstacles": balls}
        try:
            sc = SpatialScenario.from_dict(data).check_reachable()
        except ScenarioError:
            continue
        obstacle, itself = sc.clearance(np.asarray(sc.start))
        if min(obstacle.min(), itself) >= SETTINGS.margin:
            return sc


def dense(sc: SpatialScenario, waypoints: np.ndarray) -> float:
    """Smallest exact clearance at 200 states per edge [m]."""
    r = sc.robot
    states = [q1 + t * (q2 - q1) for q1, q2 in zip(waypoints[:-1], waypoints[1:], strict=True)
              for t in np.linspace(0.0, 1.0, 200)]
    return min(min(spatial_body.clearance(q, r.a, r.b, *sc.arrays()), spatial_body.self_clearance(q, r.a, r.b))
               for q in states)


def plan(sc: SpatialScenario) -> tuple[str, float, dict, float]:
    stats = {}
    try:
        path = spatial_motion.plan_spatial_motion(sc, np.asarray(sc.start), SETTINGS, 0, stats)
        return f"ok ({len(path.waypoints)} waypoints)", path.time_s, stats, dense(sc, path.waypoints)
    except PlanningError as exc:
        return f"failed: {str(exc)[:60]}", float("nan"), stats, float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[6, 12, 24])
    parser.add_argument("--scenes", type=int, default=3)
    parser.add_argument("--spheres", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    across = SpatialScenario.from_dict(ACROSS)
    plan(across)  # compile the kernels
    scenes = [("across", across)] + [(f"clutter-{n}-{k}", clutter(n, args.spheres, rng))
                                     for n in args.sizes for k in range(args.scenes)]
    print(f"{'scene':<14} {'n':>3} {'time [s]':>9} {'goals [s]':>9} {'search [s]':>10} {'motions':>8} "
          f"{'dense [mm]':>10}  outcome")
    times: dict[int, list[float]] = {}
    for name, sc in scenes:
        outcome, seconds, stats, worst = plan(sc)
        n = sc.robot.segments
        times.setdefault(n, []).append(seconds)
        print(f"{name:<14} {n:>3} {seconds:>9.2f} {stats.get('goal_search_s', 0.0):>9.2f} "
              f"{stats.get('search_s', 0.0):>10.2f} {stats.get('motions_checked', 0):>8d} {1e3 * worst:>10.1f}  "
              f"{outcome}")
    for n, values in sorted(times.items()):
        print(f"median n = {n:>2}: {statistics.median(values):.2f} s over {len(values)} scenes")


if __name__ == "__main__":
    main()
