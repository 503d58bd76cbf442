"""Goal configurations of the spatial chain: the end effector on the goal, clear of obstacles and of itself.

Bounded least squares (``scipy.optimize.least_squares``, bounds at the working limit) on
``[(ee - goal) / 1 mm, 30 (want - gap)^+ ...]``, one clearance residual per link (its smallest
obstacle gap) and per pair of links two or more apart (:func:`.spatial_advance.link_gaps`), where
``want`` is 1.5 times the margin plus 1 mm; then the end effector alone, from there, with the
analytic Jacobian, so that it lies on the goal within :data:`ON_GOAL`. A pose counts when its exact
clearances keep the margin. Starts: given poses (the current one, the start pose), the straight
chain, then seeded random poses.

Documentation: *The global layer*, *In 3D* (``docs/global-layer.md``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from tenseg_sim.config.spatial_scenario import SpatialScenario
from tenseg_sim.motion import spatial_advance
from tenseg_sim.robot import spatial_kinematics

#: The end effector is on the goal within this distance [m].
ON_GOAL = 1e-6
#: Random starts after the given poses and the straight chain.
RANDOM_STARTS = 16
#: Poses closer than this (largest joint-centre distance) to one found already are dropped [m].
DISTINCT = 0.02


class Attempt(NamedTuple):
    """A pose found from one start: the pose [rad], its end-effector error [m], smallest gaps [m]."""

    q: NDArray
    error: float
    obstacle: float
    itself: float


class SpatialGoals:
    """Clear goal configurations of a spatial scenario, found on demand, one start after another.

    Args:
        scenario: Robot, obstacles, goal.
        margin: Clearance wanted from obstacles and between links two or more apart [m].
        first: Poses to start from first [rad].
        seed: Seed of the random starts.

    Attributes:
        found: The configurations found so far, in order [rad].
        tried: Every attempt so far.
    """

    def __init__(self, scenario: SpatialScenario, margin: float, first: list[NDArray], seed: int = 0) -> None:
        r = scenario.robot
        self.n, self.a, self.b, self.q_max = r.segments, float(r.a), float(r.b), r.working_limit
        self.goal = np.asarray(scenario.goal, dtype=float)
        self.obstacles = scenario.arrays()
        self.margin = margin
        rng = np.random.default_rng(seed)
        randoms = [rng.uniform(-self.q_max, self.q_max, self.n) * rng.uniform(0.2, 1.0) for _ in range(RANDOM_STARTS)]
        self._starts = iter([*first, np.zeros(self.n), *randoms])
        self._pairs = np.triu(np.ones((self.n + 1, self.n + 1), dtype=bool), 2)
        self.found: list[NDArray] = []
        self.tried: list[Attempt] = []

    def take(self, count: int) -> list[NDArray]:
        """Up to ``count`` further configurations, fewer once the starts run out [rad]."""
        before = len(self.found)
        while len(self.found) - before < count:
            q0 = next(self._starts, None)
            if q0 is None:
                break
            attempt = self.solve(np.asarray(q0, dtype=float))
            self.tried.append(attempt)
            clear = attempt.error <= ON_GOAL and min(attempt.obstacle, attempt.itself) >= self.margin
            if clear and all(self._apart(attempt.q, g) > DISTINCT for g in self.found):
                self.found.append(attempt.q)
        return self.found[before:]

    def solve(self, q0: NDArray) -> Attempt:
        """The penalised solve from ``q0``, then the end effector alone (module docstring)."""
        lim, want = self.q_max, 1.5 * self.margin + 1e-3
        bounds = (-lim, lim)

        def residual(q: NDArray) -> NDArray:
            obstacle, itself = spatial_advance.link_gaps(q, self.a, self.b, *self.obstacles, want)
            deficits = np.maximum(want - np.append(obstacle, itself[self._pairs]), 0.0)
            return np.concatenate((1e3 * self._error(q), 30.0 * deficits))

        x0 = np.clip(q0, -lim * (1 - 1e-9), lim * (1 - 1e-9))
        q = least_squares(residual, x0, bounds=bounds, xtol=1e-10, ftol=1e-10, max_nfev=60 * self.n).x
        q = least_squares(self._error, q, jac=self._jacobian, bounds=bounds, xtol=1e-14, ftol=1e-14, gtol=1e-14).x
        obstacle, itself = spatial_advance.clearances(q, self.a, self.b, *self.obstacles, self.margin)
        return Attempt(q, float(np.linalg.norm(self._error(q))), float(obstacle), float(itself))

    def blocker(self) -> str:
        """What keeps the best attempt on the goal from being clear (``"obstacles"``, ``"itself"``, the limit)."""
        on_goal = [t for t in self.tried if t.error <= ON_GOAL]
        if not on_goal:
            best = min((t.error for t in self.tried), default=np.inf)
            return f"the working limit (no attempt reached the goal; the nearest ended {best:.3g} m from it)"
        best = max(on_goal, key=lambda t: min(t.obstacle, t.itself))
        what = "itself" if best.itself < best.obstacle else "the obstacles"
        return f"{what} (the clearest attempt on the goal keeps {1e3 * min(best.obstacle, best.itself):.1f} mm)"

    def _error(self, q: NDArray) -> NDArray:
        return spatial_kinematics.forward(q, self.b)[1] - self.goal

    def _jacobian(self, q: NDArray) -> NDArray:
        return spatial_kinematics.kernel(np.ascontiguousarray(q), self.b)[4]

    def _apart(self, q1: NDArray, q2: NDArray) -> float:
        """Largest distance between the joint centres of two poses [m]."""
        j1, j2 = spatial_kinematics.forward(q1, self.b)[0], spatial_kinematics.forward(q2, self.b)[0]
        return float(np.linalg.norm(j1 - j2, axis=1).max())
