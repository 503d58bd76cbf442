"""Goal configurations of the spatial chain: the end effector on the goal, clear of obstacles and of itself.

Bounded least squares (``scipy.optimize.least_squares``, bounds at the working limit) of the end
effector onto the goal (analytic Jacobian, on the goal within :data:`ON_GOAL`); where that pose
does not keep the margin, from there on ``[(ee - goal) / 1 mm, 30 (want - gap)^+ ...]``, two
clearance residuals per link (its smallest obstacle gap, its smallest gap to a link two or more
further on), each with its analytic gradient, ``want`` 1.5 times the margin plus 1 mm, then the end
effector alone again. A pose counts when its exact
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
from tenseg_sim.robot import spatial_body, spatial_kinematics

#: The end effector is on the goal within this distance [m].
ON_GOAL = 1e-6
#: Random starts after the given poses and the straight chain.
RANDOM_STARTS = 16
#: Poses closer than this (largest joint-centre distance) to one found already are dropped [m].
DISTINCT = 0.02


class Attempt(NamedTuple):
    """A pose found from one start: the pose [rad], its end-effector error [m], smallest gaps [m], nearest obstacle."""

    q: NDArray
    error: float
    obstacle: float
    itself: float
    nearest: int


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
        """The end effector onto the goal from ``q0``; where that pose is not clear, the penalised solve from there.

        Then the end effector alone again (module docstring).
        """
        lim = self.q_max
        q = self._on_goal(np.clip(q0, -lim * (1 - 1e-9), lim * (1 - 1e-9)))
        attempt = self._attempt(q)
        if min(attempt.obstacle, attempt.itself) >= self.margin:
            return attempt
        penalty = ClearancePenalty(self, 1.5 * self.margin + 1e-3)
        q = least_squares(penalty.residual, q, jac=penalty.jacobian, bounds=(-lim, lim), xtol=1e-10, ftol=1e-10,
                          max_nfev=30 * self.n).x
        return self._attempt(self._on_goal(q))

    def _on_goal(self, q0: NDArray) -> NDArray:
        """The end effector alone onto the goal from ``q0``, within the working limit [rad]."""
        return least_squares(self._error, q0, jac=self._jacobian, bounds=(-self.q_max, self.q_max), method="dogbox",
                             xtol=1e-14, ftol=1e-14, gtol=1e-14).x

    def _attempt(self, q: NDArray) -> Attempt:
        obstacle, itself = spatial_advance.clearances(q, self.a, self.b, *self.obstacles, self.margin)
        nearest = -1
        if self.obstacles[2].size:
            gaps = spatial_body.obstacle_distances(spatial_body.triangles(q, self.a, self.b), *self.obstacles)[0]
            nearest = int(np.argmin(gaps.min(axis=0)))
        return Attempt(q, float(np.linalg.norm(self._error(q))), float(obstacle), float(itself), nearest)

    def blocker(self) -> str:
        """What keeps the best attempt on the goal from being clear (``"obstacles[k]"``, ``"itself"``, the limit)."""
        on_goal = [t for t in self.tried if t.error <= ON_GOAL]
        if not on_goal:
            best = min((t.error for t in self.tried), default=np.inf)
            return f"the working limit (no attempt reached the goal; the nearest ended {best:.3g} m from it)"
        best = max(on_goal, key=lambda t: min(t.obstacle, t.itself))
        what = "itself" if best.itself < best.obstacle else f"obstacles[{best.nearest}]"
        return f"{what} (the clearest attempt on the goal keeps {1e3 * min(best.obstacle, best.itself):.1f} mm)"

    def _error(self, q: NDArray) -> NDArray:
        return spatial_kinematics.forward(q, self.b)[1] - self.goal

    def _jacobian(self, q: NDArray) -> NDArray:
        return spatial_kinematics.kernel(np.ascontiguousarray(q), self.b)[4]

    def _apart(self, q1: NDArray, q2: NDArray) -> float:
        """Largest distance between the joint centres of two poses [m]."""
        j1, j2 = spatial_kinematics.forward(q1, self.b)[0], spatial_kinematics.forward(q2, self.b)[0]
        return float(np.linalg.norm(j1 - j2, axis=1).max())


class ClearancePenalty:
    """The penalised residual and its Jacobian (module docstring).

    Rows: ``(ee - goal) / 1 mm``, then per link ``30 (want - gap)^+`` of its smallest obstacle gap,
    then per link ``i`` that of its smallest gap to a link ``j >= i + 2``. A gap's gradient is
    ``normal . J_point`` at its witness point (``normal . (J_i - J_j)`` between links,
    :mod:`tenseg_sim.robot.spatial_body`); rows whose gap is at least ``want`` are 0.
    """

    def __init__(self, goals: SpatialGoals, want: float) -> None:
        self.g, self.want = goals, want
        self.links = spatial_body.triangle_links(goals.n)
        self.rows = 3 + 2 * (goals.n + 1)
        self._at: bytes = b""

    def residual(self, q: NDArray) -> NDArray:
        """The residual at ``q``."""
        self._evaluate(q)
        return self._residual

    def jacobian(self, q: NDArray) -> NDArray:
        """Its Jacobian at ``q``, shape (rows, n)."""
        self._evaluate(q)
        return self._jacobian

    def _evaluate(self, q: NDArray) -> None:
        if q.tobytes() == self._at:
            return
        g, want = self.g, self.want
        q = np.ascontiguousarray(q, dtype=float)
        joints, _, ee, axes, jee = spatial_kinematics.kernel(q, g.b)
        res, jac = np.zeros(self.rows), np.zeros((self.rows, g.n))
        res[:3], jac[:3] = 1e3 * (ee - g.goal), 1e3 * jee
        tris = spatial_body.triangles(q, g.a, g.b)
        if g.obstacles[2].size:
            gaps, points, normals = spatial_body.obstacle_distances(tris, *g.obstacles, want)
            for t, o in zip(*np.nonzero(gaps < want), strict=True):
                link = self.links[t]
                if 30.0 * (want - gaps[t, o]) > res[3 + link]:
                    res[3 + link] = 30.0 * (want - gaps[t, o])
                    jac[3 + link] = -30.0 * normals[t, o] @ spatial_kinematics.point_jacobian(joints, axes,
                                                                                         points[t, o], link)
        pairs, gaps, pi, pj, normals = spatial_body.self_distances(tris, self.links, want, near_only=True)
        for r in np.nonzero(gaps < want)[0]:
            li, lj = self.links[pairs[r]]
            row = 3 + self.g.n + 1 + min(li, lj)
            if 30.0 * (want - gaps[r]) > res[row]:
                res[row] = 30.0 * (want - gaps[r])
                jac[row] = -30.0 * normals[r] @ (spatial_kinematics.point_jacobian(joints, axes, pi[r], li)
                                                 - spatial_kinematics.point_jacobian(joints, axes, pj[r], lj))
        self._at, self._residual, self._jacobian = q.tobytes(), res, jac
