"""Feasibility of short chains: a proof that no motion keeping a margin exists, where none does.

A sampling planner that finds no path says nothing about whether one exists. For a chain of at
most :data:`MAX_SEGMENTS` segments :func:`certify` covers the joint box ``[-q_max, q_max]^n``
with ``N^n`` cells (:data:`CELLS`; a finer cover where a coarse one proves nothing). Within a cell
of side ``h`` no body point is farther than ``D = sum_s (h / 2) R_s`` from where it is at the
centre (:func:`tenseg_sim.robot.body.levers`), so a cell whose centre comes closer than
``margin - D`` to an obstacle (or whose non-adjacent links come closer than ``margin - 2 D``) is
*blocked*. If no open cell that may hold a goal configuration lies in the start's connected
component of open cells, no motion keeping the margin reaches the goal: the task is infeasible,
proven up to rounding. The converse does not hold ("not ruled out").

More: the documentation's *The global layer* page, *Infeasible tasks* (``docs/global-layer.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.validation import check_number
from tenseg_sim.errors import ScenarioError
from tenseg_sim.robot import body

#: What a planner's error says when the task is proven infeasible (``tenseg_sim.motion.motion_planning``).
INFEASIBLE = "the task is infeasible"
#: Longest chain certified: the cells grow as ``N^n``.
MAX_SEGMENTS = 4
#: Cells per joint axis by number of segments, coarse to fine: a finer cover is tried only where the
#: coarser one proves nothing (n = 4: 14 million cells in 5.6 s, then 43 million in 15.2 s, one idle core;
#: the 3-50 sweep's n = 4 seed 2 needs the finer one).
CELLS = {1: (2001,), 2: (401,), 3: (101,), 4: (61, 81)}


@dataclass(frozen=True)
class Certificate:
    """What the cell cover says about a task.

    Attributes:
        infeasible: Whether no motion keeping ``margin`` reaches the goal (proven); ``False``
            means "not ruled out".
        margin: The clearance the motion would have to keep [m].
        tolerance: Radius of the goal region [m].
        cells: Cells per joint axis.
        open_cells: Cells not blocked.
        start_component: Open cells connected to the start's.
        goal_cells: Open cells that may hold a goal configuration, anywhere.
    """

    infeasible: bool
    margin: float
    tolerance: float
    cells: int
    open_cells: int
    start_component: int
    goal_cells: int

    def __str__(self) -> str:
        what = "no motion" if self.infeasible else "a motion is not ruled out: no proof that no motion"
        return (f"{what} keeping {1e3 * self.margin:.1f} mm of clearance comes within {1e3 * self.tolerance:g} mm of "
                f"the goal (a cover of the joint box "
                f"by {self.cells} cells per joint: {self.start_component} open cells connected to the start, "
                f"{self.goal_cells} that may hold a goal configuration, "
                f"{'none' if self.infeasible else 'some'} of them among those)")


def certify(scenario: Scenario, q_from: NDArray, margin: float, tolerance: float) -> Certificate | None:
    """Whether a motion from ``q_from`` to the goal keeping ``margin`` is ruled out (module docstring).

    Args:
        scenario: Robot, obstacles, goal.
        q_from: The start configuration [rad], within the working limit. If it does not keep
            the margin itself, no motion from it does, and the task is called infeasible.
        margin: Clearance from obstacles and between non-adjacent links [m].
        tolerance: Radius of the goal region about the goal [m].

    Returns:
        The certificate of the first cover of :data:`CELLS` that proves the task infeasible, else
        of the finest; ``None`` for chains longer than :data:`MAX_SEGMENTS`.

    Raises:
        ScenarioError: ``q_from`` is not ``n`` finite angles within the working limit, or
            ``margin`` or ``tolerance`` is negative or not finite.
    """
    r = scenario.robot
    n = r.segments
    q_from = np.asarray(q_from, dtype=float)
    if q_from.shape != (n,) or not np.all(np.isfinite(q_from)) or np.abs(q_from).max() > r.working_limit + 1e-9:
        raise ScenarioError("q_from", f"must be {n} finite joint angles within the working limit "
                                      f"+-{r.working_limit:.4f} rad, got {q_from.tolist()}")
    check_number(margin, "margin", minimum=0.0, strict=False)
    check_number(tolerance, "tolerance", minimum=0.0, strict=False)
    if n > MAX_SEGMENTS:
        return None
    for cells in CELLS[n]:
        certificate = _cover(scenario, q_from, margin, tolerance, cells)
        if certificate.infeasible:
            break
    return certificate


def _cover(scenario: Scenario, q_from: NDArray, margin: float, tolerance: float, cells: int) -> Certificate:
    """The certificate of a cover by ``cells`` cells per joint axis (the module docstring)."""
    r = scenario.robot
    n = r.segments
    h = 2.0 * r.working_limit / cells
    levers = body.levers(n, r.a, r.b)
    reach = 0.5 * h * float(levers.sum())
    ee_reach = 0.5 * h * float((levers - r.a).sum())  # joint s to the end effector: 2b (n - 1 - s) + b
    opened, goal = _classify(n, cells, r.working_limit, h, r.a, r.b, scenario.centers, scenario.radii,
                             np.asarray(scenario.goal, dtype=float), margin - reach, margin - 2.0 * reach,
                             tolerance + ee_reach)
    opened, goal = opened.reshape((cells,) * n), goal.reshape((cells,) * n)
    labels, _ = ndimage.label(opened, structure=ndimage.generate_binary_structure(n, n))
    index = tuple(np.clip(((q_from + r.working_limit) / h).astype(int), 0, cells - 1))
    start = labels[index]
    component = int((labels == start).sum()) if start else 0
    reached = bool(start and (labels[goal] == start).any())
    return Certificate(not reached, margin, tolerance, cells, int(opened.sum()), component, int(goal.sum()))


@numba.njit(cache=True, nogil=True)
def _classify(n: int, cells: int, q_max: float, h: float, a: float, b: float, centers: NDArray, radii: NDArray,
              goal: NDArray, obstacle_floor: float, self_floor: float, goal_radius: float) -> tuple[NDArray, NDArray]:
    """Per cell (flat, C order): open, and may hold a goal configuration.

    A cell is open where ``body.configuration_clearance`` of its centre keeps both floors. The last
    joint varies fastest, and it moves the last link only: the clearances of the other links are
    computed once per row of cells (``body.polygons_clearance``; a row they already block is skipped
    whole), then each cell adds its last link's (:func:`_last_link`). Each is the least exact distance of the same
    polygons, so the cells are those of ``configuration_clearance``, bit for bit.
    """
    total, row = cells**n, cells ** (n - 1)
    opened = np.zeros(total, dtype=np.bool_)
    near_goal = np.zeros(total, dtype=np.bool_)
    q = np.empty(n)
    cap = max(obstacle_floor, self_floor) + 1.0
    # no bound of the last link's circle test is below |p - c_j| - r_j - 2 (its widest chord): obstacles
    # farther than the row's minimum by that are never measured in the row (the same minimum)
    sweep = 2.0 * max(np.hypot(a, b), 2.0 * a) + 1e-9
    near = np.empty(centers.shape[0], dtype=np.int64)
    for prefix in range(row):
        rest = prefix
        for s in range(n - 2, -1, -1):
            q[s] = -q_max + (rest % cells + 0.5) * h
            rest //= cells
        q[n - 1] = 0.0
        polys = body.polygons(q, a, b)  # links 0 .. n - 1 do not depend on the last joint
        obstacle, itself = body.polygons_clearance(polys[:n], centers, radii, cap)
        if obstacle < obstacle_floor or itself < self_floor:
            continue
        circles = body.bounding_circles(polys[:n - 1])  # the links the last one may meet
        count = 0
        for j in range(centers.shape[0]):
            if np.hypot(polys[n, 0, 0] - centers[j, 0], polys[n, 0, 1] - centers[j, 1]) - radii[j] - sweep < obstacle:
                near[count] = j
                count += 1
        theta = 0.0
        for s in range(n - 1):
            theta += q[s]
        for i in range(cells):
            q[n - 1] = -q_max + (i + 0.5) * h
            ee, keeps = _last_link(polys, circles, theta + q[n - 1], a, b, centers, radii, near[:count], obstacle,
                                   itself, obstacle_floor, self_floor)
            if keeps:
                opened[prefix * cells + i] = True
                near_goal[prefix * cells + i] = np.hypot(ee[0] - goal[0], ee[1] - goal[1]) <= goal_radius
    return opened, near_goal


@numba.njit(cache=True, nogil=True)
def _last_link(polys: NDArray, circles: NDArray, theta: float, a: float, b: float, centers: NDArray, radii: NDArray,
               near: NDArray, obstacle: float, itself: float, obstacle_floor: float, self_floor: float
               ) -> tuple[tuple, bool]:
    """The end effector at the last link's direction ``theta``, and whether the pose keeps both floors.

    ``polys`` holds links ``0 .. n`` of a pose with the same other joints (its last row is rewritten,
    as :func:`tenseg_sim.robot.body.polygons` writes it), ``circles`` the bounding circles of links
    ``0 .. n - 2``; ``obstacle`` and ``itself`` are the other links' minima, ``near`` the obstacles
    the last link may come closer to than ``obstacle``.
    """
    n = polys.shape[0] - 1
    last = polys[n]
    ee = body.link_vertices(last[0, 0], last[0, 1], theta, a, b, last)  # vertex 0: the last joint's centre
    cx, cy, r = body.circle_of(last)
    for j in near:
        lower = np.hypot(cx - centers[j, 0], cy - centers[j, 1]) - r - radii[j]
        if lower < obstacle:
            obstacle = min(obstacle, body.point_polygon(centers[j, 0], centers[j, 1], last)[0] - radii[j])
            if obstacle < obstacle_floor:
                return ee, False
    for k in range(n - 1):
        lower = np.hypot(circles[k, 0] - cx, circles[k, 1] - cy) - circles[k, 2] - r
        if lower < itself:
            itself = min(itself, body.polygon_polygon(polys[k], last)[0])
    return ee, itself >= self_floor
