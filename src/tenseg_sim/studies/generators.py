"""Seeded scenario generators, registered by name for sweeps and benchmarks.

A generator is one class with a ``name`` and a :meth:`Generator.make` method, registered once
in :data:`GENERATORS`; ``tenseg-sim sweep`` accepts any registered name as its base scenario
(``[base] scenario = "dense"``), and the benchmarks draw their scenario sets from here. Every
generator is deterministic in its seed and returns a validated :class:`Scenario`.

Documentation: *Sweeps and studies* (``docs/sweeps.md``).
"""

from __future__ import annotations

import abc

import numpy as np

from tenseg_sim.config.scenario import Obstacle, Robot, Scenario
from tenseg_sim.errors import ScenarioError, UnknownNameError
from tenseg_sim.robot import body, kinematics
from tenseg_sim.studies.random_scenario import MAX_TRIES, random_scenario

#: Link shapes ``(a, b)`` [m] of the dense scenarios.
SHAPES = ((0.03, 0.05), (0.02, 0.04), (0.025, 0.05))


class Generator(abc.ABC):
    """A family of random scenarios."""

    name: str = ""

    @abc.abstractmethod
    def make(self, seed: int, segments: int | None = None, obstacles: int | None = None, a: float | None = None,
             b: float | None = None) -> Scenario:
        """The scenario of ``seed``; the other arguments override the drawn values (``a``, ``b`` in [m])."""


class RandomClutter(Generator):
    """:func:`~tenseg_sim.studies.random_scenario.random_scenario`: a curl among obstacles (default n = 10, m = 5)."""

    name = "random"

    def make(self, seed: int, segments: int | None = None, obstacles: int | None = None, a: float | None = None,
             b: float | None = None) -> Scenario:
        """See :func:`tenseg_sim.studies.random_scenario.random_scenario`."""
        return random_scenario(10 if segments is None else segments, 5 if obstacles is None else obstacles, seed,
                               0.03 if a is None else a, 0.05 if b is None else b)


class Dense(Generator):
    """Dense fields for the safety falsification benchmark (``scripts/bench_safety.py``).

    Per seed: ``n`` in 4-30, one of :data:`SHAPES`, 8-14 obstacles, and a start that is
    straight, bent (a uniform curl of 0.5-2.5 rad in all) or wavy (a sine of 1-2.5 periods
    along the body, drawn again until no two non-adjacent links are within 10 mm). Up to three
    obstacles are placed close to the start body, 1-10 mm from it, so that the start lies
    inside the disk rows' margin (some joint centre nearer than
    ``r + sqrt(a^2 + b^2) + 0.01`` to the obstacle centre) while the body itself clears them;
    the rest are placed anywhere in the workspace at least 1 mm from the start body. The goal
    is the end effector of a random smooth pose within the working limit, and every obstacle
    clears that pose by 1 mm, so the goal is reachable clear.
    """

    name = "dense"

    def make(self, seed: int, segments: int | None = None, obstacles: int | None = None, a: float | None = None,
             b: float | None = None) -> Scenario:
        """The dense scenario of ``seed``."""
        rng = np.random.default_rng(seed)
        drawn_n = int(rng.integers(4, 31))
        drawn_a, drawn_b = SHAPES[int(rng.integers(len(SHAPES)))]
        n = drawn_n if segments is None else segments
        a, b = (drawn_a if a is None else a), (drawn_b if b is None else b)
        robot = Robot(n, a, b)
        kind = str(rng.choice(["straight", "bent", "wavy"]))
        start = _start_pose(rng, robot, kind)
        while body.self_clearance(start, a, b) < 0.01:  # a wave that closes on itself: draw it again
            start = _start_pose(rng, robot, kind)
        goal, q_goal = _reachable_goal(rng, robot)
        m = int(rng.integers(8, 15)) if obstacles is None else obstacles
        near = min(m, int(rng.integers(1, 4)))
        placed = [_near_obstacle(rng, robot, start, goal, q_goal) for _ in range(near)]
        placed += [_far_obstacle(rng, robot, start, goal, q_goal) for _ in range(m - near)]
        return Scenario(f"dense-s{seed}", robot, (float(goal[0]), float(goal[1])), tuple(start),
                        tuple(placed)).check_reachable()


def _start_pose(rng: np.random.Generator, robot: Robot, kind: str) -> np.ndarray:
    n, lim = robot.segments, robot.working_limit
    if kind == "straight":
        return np.zeros(n)
    if kind == "bent":
        return np.full(n, np.clip(rng.uniform(0.5, 2.5) * rng.choice([-1.0, 1.0]) / n, -0.8 * lim, 0.8 * lim))
    periods, phase = rng.uniform(1.0, 2.5), rng.uniform(0.0, 2.0 * np.pi)
    amplitude = min(rng.uniform(0.2, 0.6) * lim, 2.0 * np.pi * periods / n * rng.uniform(0.5, 1.5))
    return amplitude * np.sin(2.0 * np.pi * periods * np.arange(n) / n + phase)


def _reachable_goal(rng: np.random.Generator, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """A goal and the smooth pose within the working limit that reaches it [m, rad]."""
    lim = robot.working_limit
    for _ in range(MAX_TRIES):
        curl = rng.uniform(-0.6, 0.6) * lim
        q = np.clip(curl + 0.3 * lim * np.sin(np.linspace(0, rng.uniform(1, 4), robot.segments) + rng.uniform(0, 6)),
                    -lim, lim)
        goal = kinematics.forward(q, robot.b)[1]
        if robot.b * 1.5 < np.linalg.norm(goal) < 0.9 * robot.reach and body.self_clearance(q, robot.a, robot.b) > 0:
            return goal, q
    raise ScenarioError("goal", "could not draw a reachable goal")


def _near_obstacle(rng: np.random.Generator, robot: Robot, start: np.ndarray, goal: np.ndarray,
                   q_goal: np.ndarray) -> Obstacle:
    """An obstacle 1-10 mm from the start body, inside the disk rows' margin, clear of the goal pose."""
    a, b, rb = robot.a, robot.b, robot.body_radius
    joints = body.joint_positions(np.asarray(start, dtype=float), b)[1:-1]
    for _ in range(MAX_TRIES):
        r = rng.uniform(0.02, 0.08)
        p = joints[int(rng.integers(len(joints)))] if len(joints) else np.array([3 * b, 0.0])
        u = rng.normal(size=2)
        centre = p + u / np.linalg.norm(u) * (r + rng.uniform(a, rb + 0.01))
        gap = body.clearance(start, a, b, centre[None], [r])
        inside = np.min(np.linalg.norm(joints - centre, axis=1)) < r + rb + 0.01 if len(joints) else False
        if (0.001 <= gap <= 0.01 and inside and np.linalg.norm(centre - (b, 0.0)) > r + rb
                and np.linalg.norm(centre - goal) > r + 2 * rb
                and body.clearance(q_goal, a, b, centre[None], [r]) > 0.001):
            return Obstacle((float(centre[0]), float(centre[1])), float(r))
    raise ScenarioError("obstacles", "could not place an obstacle near the start body")


def _far_obstacle(rng: np.random.Generator, robot: Robot, start: np.ndarray, goal: np.ndarray,
                  q_goal: np.ndarray) -> Obstacle:
    """An obstacle anywhere in the workspace, at least 1 mm clear of the start and goal poses."""
    a, b, rb, reach = robot.a, robot.b, robot.body_radius, robot.reach
    for _ in range(MAX_TRIES):
        r = rng.uniform(0.02, 0.08)
        centre = rng.uniform([-0.3 * reach, -0.9 * reach], [reach, 0.9 * reach])
        if (np.linalg.norm(centre - (b, 0.0)) > r + rb + 0.01 and np.linalg.norm(centre - goal) > r + 2 * rb
                and body.clearance(start, a, b, centre[None], [r]) > 0.001
                and body.clearance(q_goal, a, b, centre[None], [r]) > 0.001):
            return Obstacle((float(centre[0]), float(centre[1])), float(r))
    raise ScenarioError("obstacles", "could not place an obstacle; ask for fewer")


#: Registered generators by name.
GENERATORS: dict[str, Generator] = {g.name: g for g in (RandomClutter(), Dense())}


def generate(name: str, seed: int, segments: int | None = None, obstacles: int | None = None,
             a: float | None = None, b: float | None = None) -> Scenario:
    """The scenario of ``seed`` from the generator ``name`` (see :meth:`Generator.make`).

    Raises:
        UnknownNameError: ``name`` is not registered.
    """
    if name not in GENERATORS:
        raise UnknownNameError("scenario generator", name, list(GENERATORS))
    return GENERATORS[name].make(seed, segments, obstacles, a, b)
