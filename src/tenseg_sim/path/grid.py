"""Task-space grid of the path planner (paper eq. 4) and its occupancy B: :class:`Grid`, :class:`Circles`.

The grid is laid in a frame aligned with the start ``p0`` and the goal ``pg``: ``u`` along
``p0 -> pg``, ``v`` across it. Column ``j`` sits at ``u_j = j D / (cols - 1)``, row ``i`` at
``v_i = (i - i0) dv`` with ``i0 = (rows - 1) // 2``, so ``L(i0, 0) = p0`` and ``L(i0, cols-1) = pg``.
A node is blocked (``B = 1``) inside an obstacle inflated by ``sqrt(a^2 + b^2)`` plus the margin
(:func:`inflated_circles`, the paper's inflation), inside the inflated base disk, or farther from
the base than the reach ``2bn`` less :data:`REACH_MARGIN` (or than the start end effector or the
goal, if farther; the start node is always usable).

More: the documentation's *End-effector path* page (``docs/path-planning.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.scenario import REACH_MARGIN, Scenario
from tenseg_sim.errors import PlanningError
from tenseg_sim.robot import kinematics


@dataclass(frozen=True)
class Circles:
    """Inflated obstacles the end-effector path must clear.

    Attributes:
        centers: Shape (m, 2) [m]; the last row is the base disk.
        radii: Inflated radii, shape (m,) [m].
        labels: ``obstacles[j]`` or ``base``, for error messages.
    """

    centers: NDArray
    radii: NDArray
    labels: tuple[str, ...]


def inflated_circles(scenario: Scenario, margin: float) -> Circles:
    """Obstacles and the fixed base disk, inflated by ``sqrt(a^2+b^2) + margin``.

    The inflation is a conservative cover of the last link; a start pose whose body clears an
    obstacle can still have its end effector inside that obstacle's inflated circle, and a goal
    can lie inside one. Such a circle is inflated only to 99.9 % of the distance of the start end
    effector (or of the goal, if nearer) from its centre, so that the path can leave the start
    and reach the goal (the controller's rows, not the path, keep the body clear).
    """
    r = scenario.robot
    grow = r.body_radius + margin
    centers = np.vstack((scenario.centers, [[r.b, 0.0]]))
    radii = np.concatenate((scenario.radii, [r.body_radius])) + grow
    _, p0 = kinematics.forward(scenario.start, r.b)
    for end in (p0, np.asarray(scenario.goal, dtype=float)):
        radii = np.minimum(radii, 0.999 * np.linalg.norm(centers - end, axis=1))
    labels = tuple(f"obstacles[{j}]" for j in range(len(scenario.obstacles))) + ("base",)
    return Circles(centers, radii, labels)


@dataclass(frozen=True)
class Grid:
    """Nodes ``L(i, j)`` in the start-goal frame.

    Attributes:
        start: ``p0`` [m].
        goal: ``pg`` [m].
        rows: Number of rows ``m + 1`` (across).
        cols: Number of columns ``n + 1`` (along).
        width: Half-width ``W`` across the start-goal line [m].
    """

    start: NDArray
    goal: NDArray
    rows: int
    cols: int
    width: float

    @property
    def length(self) -> float:
        """Start-goal distance ``D`` [m]."""
        return float(np.linalg.norm(self.goal - self.start))

    @property
    def axes(self) -> tuple[NDArray, NDArray]:
        """Unit vectors ``(u_hat, v_hat)`` of the grid frame."""
        u = (self.goal - self.start) / self.length
        return u, np.array([-u[1], u[0]])

    @property
    def du(self) -> float:
        """Column spacing ``dx`` of eq. (4) [m]."""
        return self.length / (self.cols - 1)

    @property
    def dv(self) -> float:
        """Row spacing ``dy`` of eq. (4) [m]."""
        return 2.0 * self.width / (self.rows - 1)

    @property
    def start_row(self) -> int:
        """Row ``i0`` of the start and goal nodes."""
        return (self.rows - 1) // 2

    def points(self, rows: NDArray, cols: NDArray) -> NDArray:
        """World positions of nodes ``(rows[k], cols[k])``, shape (..., 2) [m]."""
        uh, vh = self.axes
        u = np.asarray(cols) * self.du
        v = (np.asarray(rows) - self.start_row) * self.dv
        return self.start + u[..., None] * uh + v[..., None] * vh

    def nodes(self) -> NDArray:
        """All node positions, shape (rows, cols, 2) [m]."""
        i, j = np.meshgrid(np.arange(self.rows), np.arange(self.cols), indexing="ij")
        return self.points(i, j)


def make_grid(scenario: Scenario, rows: int, cols: int, width: float = 0.0) -> Grid:
    """Grid from the start end effector to the goal.

    Args:
        scenario: Supplies start pose, goal and reach.
        rows: Rows (>= 3).
        cols: Columns (>= 2).
        width: Half-width across the line [m]; 0 means the reach ``2bn``.

    Raises:
        PlanningError: Grid too small, or start and goal coincide.
    """
    if rows < 3 or cols < 2:
        raise PlanningError(f"grid too small: [rows, cols] = [{rows}, {cols}]; need rows >= 3 and cols >= 2")
    _, p0 = kinematics.forward(scenario.start, scenario.robot.b)
    pg = np.asarray(scenario.goal, dtype=float)
    if np.linalg.norm(pg - p0) < 1e-9:
        raise PlanningError("the goal is the start end-effector position; nothing to plan")
    return Grid(p0, pg, rows, cols, width or scenario.robot.reach)


def occupancy(grid: Grid, circles: Circles, max_radius: float) -> NDArray:
    """The binary matrix B: True where a node is blocked.

    Args:
        grid: The grid.
        circles: Inflated obstacles and base.
        max_radius: Nodes farther than this from the origin are blocked [m].

    Returns:
        Shape (rows, cols) bool.
    """
    out = blocked(grid.nodes(), circles, max_radius)
    out[grid.start_row, 0] = blocked_by_obstacle(grid.start, circles)  # the robot is there
    return out


def blocked(points: NDArray, circles: Circles, max_radius: float) -> NDArray:
    """Whether points (shape (..., 2) [m]) lie beyond ``max_radius`` or inside an inflated circle."""
    out = np.linalg.norm(points, axis=-1) > max_radius
    for c, r in zip(circles.centers, circles.radii, strict=True):
        out |= np.linalg.norm(points - c, axis=-1) <= r
    return out


def workspace_radius(scenario: Scenario) -> float:
    """Radius beyond which nodes are blocked [m].

    ``(1 - REACH_MARGIN) 2bn``, or the distance of the start end effector or of the goal if that
    is larger (a straight start pose is at the full reach; a goal may be anywhere some clear
    configuration reaches), plus 1 nm: a grid node built at that end point can land a rounding
    error beyond its distance, and must not be blocked for it.
    """
    _, p0 = kinematics.forward(scenario.start, scenario.robot.b)
    return max((1.0 - REACH_MARGIN) * scenario.robot.reach, float(np.linalg.norm(p0)),
               float(np.linalg.norm(scenario.goal))) + 1e-9


def blocked_by_obstacle(point: NDArray, circles: Circles) -> bool:
    """Whether a point lies inside an inflated circle."""
    return bool(np.any(np.linalg.norm(point - circles.centers, axis=-1) <= circles.radii))


def why_blocked(point: NDArray, circles: Circles, max_radius: float) -> str:
    """Human-readable reason a point is blocked."""
    for c, r, label in zip(circles.centers, circles.radii, circles.labels, strict=True):
        if np.linalg.norm(point - c) <= r:
            return f"inside {label} inflated to radius {r:.4g} m"
    return f"outside the workspace (|p| = {np.linalg.norm(point):.4g} m > {max_radius:.4g} m)"
