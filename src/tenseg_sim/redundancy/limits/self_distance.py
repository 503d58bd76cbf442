"""Distances between non-adjacent links, so the body cannot pass through itself: :class:`SelfDistance`.

For links ``k < l`` with ``l >= k + 2``, ``p`` on link ``k`` and ``p'`` on link ``l`` the closest pair
(:func:`tenseg_sim.robot.body.polygon_polygon`, exact link shapes), ``d = |p - p'|``,
``e = (p - p') / d``::

    sum_{s = k+1}^{l} -e . perp(p' - p_s) dq_s >= margin - d

Joints up to ``k`` move both points rigidly; those in ``(k, l]`` move ``p'`` only. The obstacle
rows' rules apply (recovery, damper gain, exact activation after a bounding-circle test), and the
reference checks the exact distances (:meth:`SelfDistance.gaps`). A row belongs to joint ``l``,
the last joint that changes it; adjacent links get none, and links a few apart, which cannot
meet within the working limit, are left out by the activation test. Rows are keyed ``k (n + 1) + l``.

More: the documentation's *The step QP* page (``docs/step-qp.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.redundancy.limits.base import DistanceLimit
from tenseg_sim.redundancy.state import StepState
from tenseg_sim.robot import body

#: Code of the self rows in the compiled assembly.
SELF = 21


@numba.njit(cache=True, nogil=True)
def self_rows(params, q, joints, a, b, lb, ub, activation, G, h, keys, groups):
    """Write the self rows into the buffers; ``params = [margin, recovery, gain]``; return the count."""
    margin, recovery, gain = params[0], params[1], params[2]
    n = q.size
    polys = body.polygons(q, a, b)
    circles = body.bounding_circles(polys)
    box = np.maximum(-lb, ub)
    # moved[l, s]: what joints 1 .. s (0-based 0 .. s - 1) can move a point of link l within the box, a
    # bound of the lever times the box summed (the row of links k, l has the joints k + 1 .. l: the
    # difference moved[l, l] - moved[l, k], with a relative allowance for the rounding of the sums)
    moved = np.zeros((n + 1, n + 1))
    for ll in range(1, n + 1):
        for s in range(ll):
            dx, dy = circles[ll, 0] - joints[s, 0], circles[ll, 1] - joints[s, 1]
            moved[ll, s + 1] = moved[ll, s] + (np.sqrt(dx * dx + dy * dy) + circles[ll, 2]) * box[s]
    k_out = 0
    for k in range(n + 1):
        for ll in range(k + 2, n + 1):
            # the cheap test first, squared: bounding circles farther apart than the radii, the
            # margin and what the box can close (reach / gain) leave the row a fortiori inactive
            dx, dy = circles[k, 0] - circles[ll, 0], circles[k, 1] - circles[ll, 1]
            bound = (moved[ll, ll] - moved[ll, k]) * (1.0 + 1e-9) + 1e-12
            far = circles[k, 2] + circles[ll, 2] + margin + bound / gain
            if activation and dx * dx + dy * dy > far * far:
                continue
            d, px, py, qx, qy = body.polygon_polygon(polys[k], polys[ll])
            if d <= 0.0:
                continue  # overlapping: no direction (the reference's exact check never lets it happen)
            ex, ey = (px - qx) / d, (py - qy) / d
            reach = 0.0
            G[k_out, :] = 0.0
            for s in range(k, ll):  # joints k + 1 .. l (0-based k .. l - 1) move link l only
                g = -body.lever(qx, qy, joints, s, ex, ey)
                G[k_out, s] = g
                reach += abs(g) * box[s]
            gap = d - margin
            if activation and gain * gap > reach or reach == 0.0:
                continue
            h[k_out] = min(-gap if gap < 0.0 else -gain * gap, recovery)
            keys[k_out] = k * (n + 1) + ll
            groups[k_out] = ll
            k_out += 1
    return k_out


@numba.njit(cache=True, nogil=True)
def _slot_gaps(gaps, margin):
    """``gaps - margin`` by key ``k (n + 1) + l`` for ``k < l``, ``inf`` for the other slots."""
    n1 = gaps.shape[0]
    out = np.full(n1 * n1, np.inf)
    for k in range(n1):
        for ll in range(k + 2, n1):
            out[k * n1 + ll] = gaps[k, ll] - margin
    return out


@dataclass(frozen=True)
class SelfDistance(DistanceLimit):
    """Keep non-adjacent links ``margin`` apart (see the module docstring).

    ``margin``: Smallest distance between non-adjacent links [m]. ``recovery`` and ``gain``: see
    :class:`~tenseg_sim.redundancy.limits.base.DistanceLimit`.
    """

    name = "self_distance"
    guards = "links"

    def describe(self, key: int, n: int, m: int) -> tuple[str, str]:
        """Row ``key`` keeps link ``key // (n + 1)`` and link ``key % (n + 1)`` apart."""
        return f"link_{key // (n + 1)}", f"link_{key % (n + 1)}"

    def size(self, n: int, m: int) -> int:
        """``(n + 1)^2``: one slot per ordered pair of links (only ``l >= k + 2`` are used)."""
        return (n + 1) ** 2

    def rows(self, state: StepState, lb: NDArray, ub: NDArray, G: NDArray, h: NDArray, keys: NDArray,
             groups: NDArray, activation: bool) -> int:
        """The self rows."""
        r = state.robot
        return self_rows(self.compiled(0, 0.0, 0.0)[1], state.q, state.joints, r.a, r.b, lb, ub, activation, G, h,
                         keys, groups)

    def gaps(self, state: StepState) -> NDArray:
        """Exact ``d - margin`` of every pair ``k < l`` by key (``inf`` for adjacent and unused slots) [m].

        Pairs whose bounding circles are two margins apart get that lower bound instead (a gap
        above the margin, which is all the exact check needs of them).
        """
        r = state.robot
        return _slot_gaps(body.self_gaps(state.q, r.a, r.b, 2.0 * self.margin), self.margin)

    def compiled(self, n: int, a: float, b: float) -> tuple[int, NDArray]:
        """``[margin, recovery, gain]``."""
        return SELF, np.array([self.margin, self.recovery, self.gain])
