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
from tenseg_sim.robot import body, kinematics

#: What a planner's error says when the task is proven infeasible (``tenseg_sim.motion.motion_planning``).
INFEASIBLE = "the task is infeasible"
#: Longest chain certified: the cells grow as ``N^n``.
MAX_SEGMENTS = 4
#: Cells per joint axis by number of segments, coarse to fine: a finer cover is tried only where the
#: coarser one proves nothing (n = 4: 14 million cells in 29 s, then 43 million in 91 s, one core here;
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
    """Per cell (flat, C order): open, and may hold a goal configuration."""
    total = cells**n
    opened = np.zeros(total, dtype=np.bool_)
    near_goal = np.zeros(total, dtype=np.bool_)
    q = np.empty(n)
    cap = max(obstacle_floor, self_floor) + 1.0
    for flat in range(total):
        rest = flat
        for s in range(n - 1, -1, -1):
            q[s] = -q_max + (rest % cells + 0.5) * h
            rest //= cells
        obstacle, itself = body.configuration_clearance(q, a, b, centers, radii, cap)
        if obstacle >= obstacle_floor and itself >= self_floor:
            opened[flat] = True
            _, ee, _, _ = kinematics.kernel(q, b)
            near_goal[flat] = np.hypot(ee[0] - goal[0], ee[1] - goal[1]) <= goal_radius
    return opened, near_goal
