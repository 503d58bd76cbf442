"""Configurations that put the end effector on a point, clear of the obstacles and of the body itself.

Bounded least squares (``scipy.optimize.least_squares``) on ``[(ee - goal) / 1 mm, penalty]``,
where the penalty grows as any link comes closer than ``want`` to an obstacle or to a
non-adjacent link (exact shapes, :func:`tenseg_sim.robot.body.configuration_clearance`), from several
starts: a given configuration, the start pose, uniform curls either way and random poses.

Documentation: *Conventions* (``docs/conventions.md``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from tenseg_sim.robot import body, kinematics

#: The end effector is on the goal within this distance [m].
ON_GOAL = 1e-4


class Attempt(NamedTuple):
    """A configuration found, and what keeps it from being clear."""

    q: NDArray
    on_goal: bool
    obstacle: float
    itself: float
    nearest: int


def solve(goal: NDArray, q0: NDArray, n: int, a: float, b: float, q_max: float, centers: NDArray, radii: NDArray,
          want: float) -> Attempt:
    """One bounded least-squares solve from ``q0`` (see the module docstring).

    Returns:
        The :class:`Attempt`: the configuration, whether it is on the goal, its smallest obstacle
        clearance and self distance [m], and the obstacle nearest to it (-1 without obstacles).
    """
    def residual(q: NDArray) -> NDArray:
        ee = kinematics.forward(q, b)[1]
        obstacle, itself = body.configuration_clearance(q, a, b, centers, radii, want)
        return np.array([*(1e3 * (ee - goal)), 30.0 * max(0.0, want - obstacle), 30.0 * max(0.0, want - itself)])

    q = least_squares(residual, np.clip(q0, -q_max, q_max), bounds=(-q_max, q_max), xtol=1e-10, ftol=1e-10,
                      max_nfev=60 * n).x
    obstacle, itself = body.configuration_clearance(q, a, b, centers, radii)
    nearest = int(np.argmin(body.obstacle_gaps(q, a, b, centers, radii).min(axis=0))) if len(radii) else -1
    on_goal = bool(np.linalg.norm(kinematics.forward(q, b)[1] - goal) < ON_GOAL)
    return Attempt(q, on_goal, obstacle, itself, nearest)


def starts(n: int, q_max: float, rng: np.random.Generator, first: list[NDArray]) -> list[NDArray]:
    """The starting configurations: ``first``, uniform curls either way, 12 random poses."""
    return (list(first) + [np.full(n, c * q_max) for c in np.linspace(-0.8, 0.8, 9)]
            + [rng.uniform(-q_max, q_max, n) * rng.uniform(0.2, 1.0) for _ in range(12)])


def clear_configurations(goal: NDArray, n: int, a: float, b: float, q_max: float, centers: NDArray, radii: NDArray,
                         margin: float, count: int, first: list[NDArray], seed: int = 0
                         ) -> tuple[list[NDArray], list[Attempt]]:
    """Up to ``count`` configurations on the goal with ``margin`` of clearance, and every attempt.

    The first ``count`` of :class:`ClearConfigurations` (see there for the arguments).
    """
    search = ClearConfigurations(goal, n, a, b, q_max, centers, radii, margin, first, seed)
    return search.take(count), search.tried


class ClearConfigurations:
    """Configurations on the goal with ``margin`` of clearance, found on demand, one start after another.

    Solutions closer than 2 cm (largest body-point distance) to one already found are dropped.

    Args:
        goal: End-effector position wanted [m].
        n: Segments.
        a: Triangle half base width [m].
        b: Triangle height [m].
        q_max: Working limit [rad].
        centers: Obstacle centres, shape (m, 2) [m].
        radii: Obstacle radii, shape (m,) [m].
        margin: Clearance wanted from obstacles and between non-adjacent links [m].
        first: Configurations to start from first [rad].
        seed: Seed of the random starts.
        within: The largest ``|q|`` of each joint a configuration may have [rad], shape (n,) (default the
            working limit ``q_max``); solutions beyond it are dropped, the solves unchanged.

    Attributes:
        found: The configurations found so far, in order.
        tried: Every attempt so far.
    """

    def __init__(self, goal: NDArray, n: int, a: float, b: float, q_max: float, centers: NDArray, radii: NDArray,
                 margin: float, first: list[NDArray], seed: int = 0, within: NDArray | None = None) -> None:
        self.goal, self.n, self.a, self.b, self.q_max, self.within = goal, n, a, b, q_max, within
        self.centers, self.radii, self.margin = centers, radii, margin
        self._starts = iter(starts(n, q_max, np.random.default_rng(seed), first))
        self.found: list[NDArray] = []
        self.tried: list[Attempt] = []

    def take(self, count: int) -> list[NDArray]:
        """Up to ``count`` further configurations, fewer once the starts run out [rad]."""
        before = len(self.found)
        while len(self.found) - before < count:
            q0 = next(self._starts, None)
            if q0 is None:
                break
            attempt = solve(self.goal, q0, self.n, self.a, self.b, self.q_max, self.centers, self.radii,
                            1.5 * self.margin + 1e-3)
            self.tried.append(attempt)
            clear = attempt.on_goal and attempt.obstacle >= self.margin and attempt.itself >= self.margin
            clear = clear and (self.within is None or bool(np.all(np.abs(attempt.q) <= self.within)))
            if clear and all(body.displacements(attempt.q, g, self.a, self.b).max() > 0.02 for g in self.found):
                self.found.append(attempt.q)
        return self.found[before:]


def blocker(tried: list[Attempt]) -> str:
    """What keeps the best attempt on the goal from being clear: ``"obstacles[k]"`` or ``"itself"``."""
    best = max((t for t in tried if t.on_goal), key=lambda t: min(t.obstacle, t.itself), default=None)
    if best is None:
        return "the working limit (no attempt reached the goal)"
    return "itself" if best.itself < best.obstacle else f"obstacles[{best.nearest}]"
