"""Exact clearance between each link and each obstacle (the exact geometry the paper's disks cover).

For link ``k = 1 .. n`` and obstacle ``j`` (centre ``c_j``, radius ``r_j``), with ``p`` the point of
the link closest to ``c_j`` (:func:`tenseg_sim.robot.body.point_polygon`, the exact link shape),
``d = |p - c_j| - r_j`` and ``e = (p - c_j) / |p - c_j|``::

    sum_{s <= k} e . perp(p - p_s) dq_s >= margin - d

(``p`` is rigidly attached to link ``k``, which joints ``1 .. k`` move). The disks of
:class:`~tenseg_sim.redundancy.limits.ObstacleDistance` are a conservative cover of the body:
a passage narrower than ``2 (sqrt(a^2 + b^2) + margin)`` is closed to them, though the body is only
``2a`` wide; these rows see the links themselves. The rules of the disk rows apply: recovery
for rows violated now, exact activation (after a bound from the link's bounding circle), the
exact check by the reference (:meth:`ObstacleClearance.gaps`). Rows are keyed
``(k - 1) m + j`` and belong to joint ``k``. The fixed ``link_0`` has no row.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.redundancy.limits.base import DistanceLimit
from tenseg_sim.redundancy.state import StepState
from tenseg_sim.robot import body

#: Code of these rows in the compiled assembly.
LINKS = 22


@numba.njit(cache=True, nogil=True)
def clearance_rows(params, q, joints, a, b, centers, radii, lb, ub, activation, G, h, keys, groups):
    """Write the link-obstacle rows into the buffers; ``params = [margin, recovery, gain]``; return the count."""
    margin, recovery, gain = params[0], params[1], params[2]
    n, m = q.size, centers.shape[0]
    polys = body.polygons(q, a, b)
    circles = body.bounding_circles(polys)
    box = np.maximum(-lb, ub)
    count = 0
    for k in range(1, n + 1):
        reach_k = 0.0  # a bound of the linear term of any row of link k
        for s in range(k):
            reach_k += (np.hypot(circles[k, 0] - joints[s, 0], circles[k, 1] - joints[s, 1]) + circles[k, 2]) * box[s]
        for j in range(m):
            lower = np.hypot(circles[k, 0] - centers[j, 0], circles[k, 1] - centers[j, 1]) - circles[k, 2] - radii[j]
            if activation and gain * (lower - margin) > reach_k:
                continue  # the cheap test first: a fortiori inactive
            outside, px, py = body.point_polygon(centers[j, 0], centers[j, 1], polys[k])
            dist = np.hypot(px - centers[j, 0], py - centers[j, 1])
            if outside == 0.0 or dist == 0.0:
                continue  # the centre is inside the link: no direction (never so for a reference)
            ex, ey = (px - centers[j, 0]) / dist, (py - centers[j, 1]) / dist
            reach = 0.0
            G[count, :] = 0.0
            for s in range(k):
                g = body.lever(px, py, joints, s, ex, ey)
                G[count, s] = g
                reach += abs(g) * box[s]
            gap = dist - radii[j] - margin
            if activation and gain * gap > reach or reach == 0.0:
                continue
            h[count] = min(-gap if gap < 0.0 else -gain * gap, recovery)
            keys[count] = (k - 1) * m + j
            groups[count] = k
            count += 1
    return count


@dataclass(frozen=True)
class ObstacleClearance(DistanceLimit):
    """Keep every link ``margin`` clear of every obstacle, with the exact link shapes (module docstring).

    ``margin``: Clearance kept between the links and the obstacles [m]. ``recovery`` and ``gain``: see
    :class:`~tenseg_sim.redundancy.limits.base.DistanceLimit`.
    """

    name = "obstacle_clearance"
    guards = "obstacles"

    def describe(self, key: int, n: int, m: int) -> tuple[str, str]:
        """Row ``key`` keeps link ``key // m + 1`` off obstacle ``key % m``."""
        return f"obstacles[{key % m}]", f"link_{key // m + 1}"

    def size(self, n: int, m: int) -> int:
        """``n m``: one row per moving link and obstacle."""
        return n * m

    def rows(self, state: StepState, lb: NDArray, ub: NDArray, G: NDArray, h: NDArray, keys: NDArray,
             groups: NDArray, activation: bool) -> int:
        """The link-obstacle rows."""
        r = state.robot
        return clearance_rows(self.compiled(0, 0.0, 0.0)[1], state.q, state.joints, r.a, r.b, state.centers,
                              state.radii, lb, ub, activation, G, h, keys, groups)

    def gaps(self, state: StepState) -> NDArray:
        """Exact clearance minus the margin of every row by key [m] (far pairs: a lower bound above the margin)."""
        r = state.robot
        gaps = body.obstacle_gaps(state.q, r.a, r.b, state.centers, state.radii, 2.0 * self.margin)
        return gaps[1:].reshape(-1) - self.margin

    def compiled(self, n: int, a: float, b: float) -> tuple[int, NDArray]:
        """``[margin, recovery, gain]``."""
        return LINKS, np.array([self.margin, self.recovery, self.gain])
