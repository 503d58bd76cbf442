"""Gate passing: a joint-space path that draws the body through the gap between its base and an obstacle.

A curled body whose goal lies across the line from joint 1 through a nearby obstacle must pass
through the gate between joint 1 and that obstacle where going round the obstacle needs more body
than the chain has (issue 25's ``curled10``: 1.07 m round the disk, 1.0 m of chain). Tip-following
leads with the tip, so the body folds into a tight loop in the gate; uniform sampling meets the
passage too rarely in ``n`` dimensions. This planner moves the body across the line proximal joints
first, as a rope is drawn back through a ring:

1. the gate: the line from joint 1 through an obstacle's centre, for each obstacle whose line has
   the start's end effector on one side and the goal on the other (the :data:`GATES` nearest the
   body, nearest first);
2. keyframe ``k``: the first ``k`` body points (joint centres ``p_2 ..``, the end effector last) lie
   on the goal's side of the line, the others on the start's side, and the link between them
   crosses the line between joint 1 and the obstacle's centre; among those configurations, SLSQP
   (started from keyframe ``k - 1``, then from :data:`RESTARTS` perturbations of it drawn from the
   plan's seed) takes one of largest clearance, capped at :data:`CAP` beyond the margin, near the
   previous keyframe. A keyframe must keep :data:`CUSHION` beyond the margin;
3. (the planner, :class:`tenseg_sim.motion.motion_planning.GatePassing`) every motion between consecutive
   keyframes passes the plan's motion check (:func:`tenseg_sim.robot.body.motion_clear`), or OMPL's
   RRT-Connect joins the two (``motion.attempts`` searches of growing budgets, as for the tail);
4. from the last keyframe, the whole body across the line, RRT-Connect plans to the goal configurations.

Registered in :data:`tenseg_sim.motion.motion_planning.PLANNERS` as ``"gate-passing"``; the ``global``
preset tries it after tip-following and RRT-Connect. Its work is bounded (:data:`GATES` gates of ``n``
keyframes, at most ``1 + RESTARTS`` solves of at most :data:`ITERATIONS` iterations each, then
OMPL's motion budgets).

More: the documentation's *The global layer* page (``docs/global-layer.md``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.errors import PlanningError
from tenseg_sim.motion.budget import WallCap
from tenseg_sim.robot import body

#: Clearance beyond the margin above which a keyframe gains nothing more [m].
CAP = 0.03
#: Clearance every keyframe keeps beyond the margin [m].
CUSHION = 0.003
#: Distance of a body point from the gate line on its side [m].
SIDE = 0.005
#: Weight of the squared distance from the previous keyframe [1/rad^2], against metres of clearance.
PULL = 0.02
#: Perturbed restarts of a keyframe's solve, and their spread [rad].
RESTARTS, SPREAD = 8, 0.3
#: Iterations of one SLSQP solve.
ITERATIONS = 400
#: Gates tried, nearest first.
GATES = 2


def gates(scenario: Scenario, q_from: NDArray) -> list[int]:
    """The obstacles whose line from joint 1 has the end effector of ``q_from`` and the goal on opposite sides.

    The :data:`GATES` nearest: by the distance from the mean of the body's points (joint centres and
    end effector) to the middle of the gate, between joint 1 and the obstacle's centre.
    """
    r = scenario.robot
    origin, points = np.array([r.b, 0.0]), body.joint_positions(q_from, r.b)
    goal = np.asarray(scenario.goal, dtype=float)
    opposite = [j for j, c in enumerate(scenario.centers)
                if np.dot(points[-1] - origin, _normal(c - origin)) * np.dot(goal - origin, _normal(c - origin)) < 0.0]
    middle = points.mean(axis=0)
    nearest = sorted(opposite, key=lambda j: float(np.linalg.norm(0.5 * (origin + scenario.centers[j]) - middle)))
    return nearest[:GATES]


def keyframes(scenario: Scenario, q_from: NDArray, obstacle: int, margin: float, seed: int, cap: WallCap
              ) -> list[NDArray]:
    """``q_from``, then the keyframes up to the whole body across the gate of ``obstacle`` (module docstring).

    Args:
        scenario: Robot and obstacles.
        q_from: The pose to start from [rad].
        obstacle: Index of the gate's obstacle (:func:`gates`).
        margin: The plan's clearance to obstacles and between non-adjacent links [m].
        seed: Seed of the perturbed restarts.
        cap: The plan's wall-time cap, checked before each keyframe.

    Raises:
        PlanningError: A keyframe keeping the cushion was not found, or the cap passed.
    """
    r = scenario.robot
    origin = np.array([r.b, 0.0])
    axis = scenario.centers[obstacle] - origin
    normal, length = _normal(axis), float(np.linalg.norm(axis))
    goal_side = np.sign(np.dot(np.asarray(scenario.goal, dtype=float) - origin, normal))

    def side(q: NDArray) -> NDArray:
        """Distances of the body points from the line, positive on the goal's side [m]."""
        return goal_side * ((body.joint_positions(q, r.b)[1:] - origin) @ normal)

    rng = np.random.default_rng(seed)
    path = [np.asarray(q_from, dtype=float)]
    across = next((i for i, d in enumerate(side(path[0])) if d < SIDE), r.segments)  # leading points already across
    for k in range(max(across, 1), r.segments + 1):
        if cap.passed():
            raise PlanningError(f"gate passing: {cap.end('gate passing')}")
        q = _keyframe(scenario, path[-1], k, side, lambda q, k=k: _crossing(q, k, r.b, origin, axis / length, normal),
                      length, margin, rng)
        if q is None:
            raise PlanningError(f"gate passing between joint 1 and obstacles[{obstacle}]: no configuration with "
                                f"{k} of {r.segments} body points across keeps {1e3 * (margin + CUSHION):g} mm "
                                f"of clearance")
        path.append(q)
    return path


def _keyframe(scenario: Scenario, q_prev: NDArray, k: int, side: Callable, crossing: Callable, length: float,
              margin: float, rng: np.random.Generator) -> NDArray | None:
    """Keyframe ``k``: the first ``k`` body points on the goal's side, largest capped clearance, near ``q_prev``."""
    r = scenario.robot
    n = r.segments

    def clearance(q: NDArray) -> float:
        obstacle, itself = body.configuration_clearance(q, r.a, r.b, scenario.centers, scenario.radii, margin + CAP)
        return min(obstacle, itself) - margin

    constraints = [{"type": "ineq", "fun": lambda q: side(q)[:k] - SIDE}]
    if k < n:
        constraints += [{"type": "ineq", "fun": lambda q: -side(q)[k:] - SIDE},
                        {"type": "ineq", "fun": lambda q: np.array([crossing(q), length - crossing(q)])}]
    def objective(q: NDArray) -> float:
        return -min(clearance(q), CAP) + PULL * float(np.sum((q - q_prev) ** 2))

    limit = r.working_limit
    for attempt in range(1 + RESTARTS):
        start = q_prev if attempt == 0 else np.clip(q_prev + rng.normal(0.0, SPREAD, n), -limit, limit)
        q = np.clip(minimize(objective, start, method="SLSQP", bounds=[(-limit, limit)] * n, constraints=constraints,
                             options={"maxiter": ITERATIONS}).x, -limit, limit)
        if all(np.all(c["fun"](q) >= -1e-9) for c in constraints) and clearance(q) >= CUSHION:
            return q
    return None


def _crossing(q: NDArray, k: int, b: float, origin: NDArray, along: NDArray, normal: NDArray) -> float:
    """Where the link from body point ``k`` to ``k + 1`` crosses the gate line, from joint 1 along it [m]."""
    points = body.joint_positions(q, b)
    p, p_next = points[k], points[k + 1]
    s, s_next = np.dot(p - origin, normal), np.dot(p_next - origin, normal)
    t = s / (s - s_next) if s != s_next else 0.5
    return float(np.dot(p + t * (p_next - p) - origin, along))


def _normal(axis: NDArray) -> NDArray:
    """The unit normal of ``axis``, turned a quarter turn anticlockwise."""
    return np.array([-axis[1], axis[0]]) / np.linalg.norm(axis)
