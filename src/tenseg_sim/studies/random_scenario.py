"""Random scenarios: valid by construction, deterministic per seed.

Documentation: *Sweeps and studies* (``docs/sweeps.md``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.scenario import GOAL_REACH_TOL, Obstacle, Robot, Scenario
from tenseg_sim.errors import ScenarioError
from tenseg_sim.robot import geometry, kinematics

#: Attempts at placing one obstacle before giving up.
MAX_TRIES = 1000
#: Obstacle layouts drawn before giving up on one that leaves the goal reachable clear.
LAYOUTS = 20


def random_scenario(
    segments: int, obstacles: int, seed: int, a: float = 0.03, b: float = 0.05
) -> Scenario:
    """A random task: curled start, reachable clear goal, clear obstacles.

    The start pose is a uniform curl (every joint at the same angle, a total
    turn of 0.8-1.6 rad either way), so the end effector starts well inside
    the workspace. The goal lies at 45-85 % of the reach within +-60 deg of
    the x axis and is redrawn until some pose within the working limit
    reaches it. Each obstacle (radius 3-8 % of the reach, at most 2.5 b) is
    placed uniformly in the box ``[0.1 R, R] x [-0.7 R, 0.7 R]`` and rejected
    unless it clears the start body by 1.5 body radii (so the planner's
    inflated obstacles clear the start end effector), the goal by twice the
    body radius, and the base as :class:`Scenario` demands. A layout after
    which no clear configuration reaches the goal (the validation of
    :class:`Scenario`) is drawn again from the same generator, so every seed
    that gives a valid scenario on the first layout keeps it.

    Args:
        segments: Number of segments ``n`` (>= 1).
        obstacles: Number of obstacles (>= 0).
        seed: Seed of :func:`numpy.random.default_rng`.
        a: Triangle half base width [m].
        b: Triangle height [m].

    Returns:
        A valid :class:`Scenario` named ``random-n<segments>-m<obstacles>-s<seed>``.

    Raises:
        ScenarioError: Bad arguments, no room for the obstacles, or no layout of them in
            :data:`LAYOUTS` that leaves the goal reachable clear.
    """
    if obstacles < 0:
        raise ScenarioError("obstacles", f"must be >= 0, got {obstacles}")
    robot = Robot(segments, a, b)
    rng = np.random.default_rng(seed)
    reach = robot.reach
    for _ in range(MAX_TRIES):
        rho = rng.uniform(0.45, 0.85) * reach
        phi = rng.uniform(-np.pi / 3, np.pi / 3)
        goal = np.array([rho * np.cos(phi), rho * np.sin(phi)])
        if kinematics.closest_reachable(goal, segments, b, robot.working_limit)[0] <= GOAL_REACH_TOL:
            break  # short chains cannot fold far enough to reach every point inside their reach
    curl = min(rng.uniform(0.8, 1.6) / segments, 0.5 * robot.working_limit)
    start = np.full(segments, curl * rng.choice([-1.0, 1.0]))
    name = f"random-n{segments}-m{obstacles}-s{seed}"
    for _ in range(LAYOUTS):
        placed = _obstacles(rng, obstacles, start, goal, robot)
        try:
            scenario = Scenario(name, robot, (float(goal[0]), float(goal[1])), tuple(start), tuple(placed))
            return scenario.check_reachable()
        except ScenarioError as exc:
            if exc.key != "goal.position":
                raise
            refusal = exc  # obstacles round the goal can leave no clear configuration reaching it: redraw them
    raise ScenarioError("obstacles", f"no layout of {obstacles} obstacles in {LAYOUTS} leaves the goal reachable "
                        f"clear ({refusal}); ask for fewer")


def _obstacles(rng: np.random.Generator, count: int, start: NDArray, goal: NDArray, robot: Robot) -> list[Obstacle]:
    """``count`` obstacles drawn as :func:`random_scenario` says, clear of the start body, goal and base."""
    a, b, reach, rb = robot.a, robot.b, robot.reach, robot.body_radius
    placed: list[Obstacle] = []
    for j in range(count):
        for _ in range(MAX_TRIES):
            c = rng.uniform([0.1 * reach, -0.7 * reach], [reach, 0.7 * reach])
            r = min(rng.uniform(0.03, 0.08) * reach, 2.5 * b)
            ok = (
                np.hypot(*(c - (b, 0.0))) > r + 2 * rb
                and np.hypot(*(c - goal)) > r + 2 * rb
                and geometry.body_clearance(start, a, b, [c], [r])[0] > 1.5 * rb
            )
            if ok:
                placed.append(Obstacle((float(c[0]), float(c[1])), float(r)))
                break
        else:
            raise ScenarioError("obstacles", f"could not place obstacle {j + 1} of {count}; ask for fewer")
    return placed
