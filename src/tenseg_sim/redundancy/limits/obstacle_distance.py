"""Obstacle distances of the joint-centre disks (paper eqs. 12-14, corrected): :class:`ObstacleDistance`.

For every joint centre ``i = 2 .. n`` and the end effector, and every obstacle ``j``::

    e_ij^T J_i dq >= d0_j - d_ij,    d0_j = r_j + sqrt(a^2 + b^2) + margin

with ``d_ij = |p_i - c_j|``, ``e_ij = (p_i - c_j) / d_ij``; the disks cover the body
(:mod:`tenseg_sim.robot.geometry`). Eq. (14) as printed omits the current distance ``d_ij``. A row
violated at the current pose asks for at most ``recovery`` of push-out per step; with ``gain < 1``
a clear row is a velocity damper, ``e^T J_i dq >= -gain (d_ij - d0_j)``; a row that cannot become
active within the box is left out, which never changes the solution. Rows are keyed
``(i - 1) m + j`` and grouped by point (the paper's step 3 picks one row per point).

More: the documentation's *The step QP* page (``docs/step-qp.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.redundancy.limits.base import DistanceLimit
from tenseg_sim.redundancy.state import StepState

#: Code of the disk rows in the compiled assembly.
DISKS = 20


@numba.njit(cache=True, nogil=True)
def disk_rows(params, joints, ee, jac, ee_jac, centers, radii, body_radius, lb, ub, activation, G, h, keys, groups):
    """Write the rows (module docstring) into the buffers; ``params = [margin, recovery, gain]``; return the count."""
    n, m = joints.shape[0], centers.shape[0]
    margin, recovery, gain = params[0] + body_radius, params[1], params[2]
    k = 0
    for i in range(1, n + 1):  # joint centre i + 1 (0-based i), i = n the end effector
        px, py = (ee[0], ee[1]) if i == n else (joints[i, 0], joints[i, 1])
        moved = n if i == n else i  # joint i moves with q_0 .. q_{i-1}
        screen = 0.0  # sum_s |J_i[:, s]|_1 box_s >= the reach of every row of this point
        for s in range(moved):
            jx, jy = (ee_jac[0, s], ee_jac[1, s]) if i == n else (jac[i, 0, s], jac[i, 1, s])
            screen += (abs(jx) + abs(jy)) * max(-lb[s], ub[s])
        for j in range(m):
            ex, ey = px - centers[j, 0], py - centers[j, 1]
            far = radii[j] + margin + screen / gain
            if activation and ex * ex + ey * ey > far * far:
                continue  # the cheap test first: a fortiori inactive
            d = np.sqrt(ex * ex + ey * ey)
            gap = d - (radii[j] + margin)
            ex, ey = ex / d, ey / d
            reach = 0.0  # largest change of the row's linear term inside the box
            for s in range(moved):
                if i == n:
                    g = ex * ee_jac[0, s] + ey * ee_jac[1, s]
                else:
                    g = ex * jac[i, 0, s] + ey * jac[i, 1, s]
                G[k, s] = g
                reach += abs(g) * max(-lb[s], ub[s])
            if activation and gain * gap > reach or reach == 0.0:
                continue  # cannot become active within the box
            G[k, moved:] = 0.0
            h[k] = min(-gap if gap < 0.0 else -gain * gap, recovery)
            keys[k] = (i - 1) * m + j
            groups[k] = i
            k += 1
    return k


@numba.njit(cache=True, nogil=True)
def _gaps(joints, ee, centers, d0):
    n, m = joints.shape[0], centers.shape[0]
    out = np.empty(n * m)
    for i in range(1, n + 1):
        px, py = (ee[0], ee[1]) if i == n else (joints[i, 0], joints[i, 1])
        for j in range(m):
            out[(i - 1) * m + j] = np.hypot(px - centers[j, 0], py - centers[j, 1]) - d0[j]
    return out


@dataclass(frozen=True)
class ObstacleDistance(DistanceLimit):
    """The paper's disk rows (see the module docstring).

    ``margin``: Clearance added to ``d0_j = r_j + sqrt(a^2 + b^2)`` [m]. ``recovery`` and ``gain``: see
    :class:`~tenseg_sim.redundancy.limits.base.DistanceLimit`.
    """

    name = "obstacle_distance"
    guards = "obstacles"

    def describe(self, key: int, n: int, m: int) -> tuple[str, str]:
        """Row ``key``: joint centre ``key // m + 2`` (past ``n + 1``: the end effector) off obstacle ``key % m``."""
        point = key // m + 2
        return f"obstacles[{key % m}]", "end effector" if point > n else f"joint centre {point}"

    def _d0(self, state: StepState) -> NDArray:
        return state.radii + (state.robot.body_radius + self.margin)

    def size(self, n: int, m: int) -> int:
        """``n m``: one row per moving joint centre (and the end effector) and obstacle."""
        return n * m

    def rows(self, state: StepState, lb: NDArray, ub: NDArray, G: NDArray, h: NDArray, keys: NDArray,
             groups: NDArray, activation: bool) -> int:
        """The rows of eqs. (12)-(14), corrected, with recovery and activation."""
        return disk_rows(self.compiled(state.n, 0.0, 0.0)[1], state.joints, state.ee, state.joint_jacobians,
                         state.ee_jacobian, state.centers, state.radii, state.robot.body_radius, lb, ub, activation,
                         G, h, keys, groups)

    def compiled(self, n: int, a: float, b: float) -> tuple[int, NDArray]:
        """``[margin, recovery, gain]``."""
        return DISKS, np.array([self.margin, self.recovery, self.gain])

    def gaps(self, state: StepState) -> NDArray:
        """Exact ``d_ij - d0_j`` of every row, by key [m]."""
        return _gaps(state.joints, state.ee, state.centers, self._d0(state))
