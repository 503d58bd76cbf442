"""Conservative advancement for the spatial chain: per-link gaps and the straight-motion check, compiled.

The 3D counterpart of :func:`tenseg_sim.robot.body.motion_clear`. Joint ``s`` (1-based, at ``p_s``,
world axis ``a_s``) turns every link ``i >= s``, so a point ``r`` of link ``i`` moves at the speed

    |dr/dt| = |sum_{s <= i} (a_s x (r - p_s)) dq_s/dt| <= sum_{s <= i} |dq_s/dt| |r - p_s|.

Along the chain ``|p_i - p_s| <= 2b (i - s)``, and every point of link ``i``'s triangles (their
hulls: the swept ball's radius is part of the gap) lies within ``rho_i`` of ``p_i``: ``rho_i =
max(2b, sqrt(a^2 + b^2))`` for ``i < n`` (the apex of module ``i + 1``'s proximal triangle is
``p_{i+1}``, every base vertex is ``sqrt(a^2 + b^2)`` away), ``rho_n = sqrt(a^2 + b^2)``. So

    |r - p_s| <= L[s, i] = 2b (i - s) + rho_i        (:func:`levers`)

in every configuration, and along a straight joint-space motion by ``t dq`` no point of link ``i``
moves farther than ``t D_i``, ``D_i = sum_{s <= i} |dq_s| L[s, i]``. A gap to a fixed obstacle
changes by at most that, a gap between links ``i`` and ``j`` by at most ``t (D_i + D_j)``.
:func:`motion_clear` checks states from ``q1`` on, each needing the full margin, and advances by
the smallest ``(gap - margin / 2) / D`` over the links and pairs, so every state in between keeps at
least half the margin; ``q2`` is checked too.

Gaps come from :mod:`tenseg_sim.robot.spatial_body`'s definitions (GJK on the triangles' hulls minus
the ball radii and the obstacle's radius), with a bounding-sphere prefilter: an entry whose sphere
bound is at least ``within`` reports that bound (a lower bound), every entry below ``within`` is
exact. With ``within >= margin`` the verdict ``gap >= margin`` is therefore exact.

Documentation: *The global layer*, *In 3D* (``docs/global-layer.md``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.robot import gjk, spatial_body

_JIT = {"cache": True, "nogil": True}
#: Prefilter of the gaps the advancement steps by [m]: entries below it are exact, larger ones bounds.
EXACT_WITHIN = 0.05


@numba.njit(**_JIT)
def levers(n: int, a: float, b: float) -> NDArray:
    """``L[s, i]``: a bound of the distance from joint ``s + 1`` to any point of link ``i`` (0 for ``i <= s``) [m].

    Args:
        n: Modules.
        a: Half base width [m].
        b: Triangle height [m].

    Returns:
        Shape (n, n + 1) [m]: row ``s`` is joint ``s + 1`` (0-based), column ``i`` link ``i``.
    """
    out = np.zeros((n, n + 1))
    side = np.sqrt(a * a + b * b)
    for s in range(n):
        for i in range(s + 1, n + 1):
            out[s, i] = 2.0 * b * (i - 1 - s) + (side if i == n else max(2.0 * b, side))
    return out


@numba.njit(**_JIT)
def reaches(q1: NDArray, q2: NDArray, lever: NDArray) -> NDArray:
    """``D_i``: how far a point of link ``i`` may move along the straight motion ``q1 -> q2``, shape (n + 1,) [m]."""
    out = np.zeros(lever.shape[1])
    for s in range(q1.size):
        turn = abs(q2[s] - q1[s])
        for i in range(s + 1, lever.shape[1]):
            out[i] += turn * lever[s, i]
    return out


@numba.njit(**_JIT)
def _apart(x: NDArray, i: int, y: NDArray, j: int) -> float:
    return np.sqrt((x[i, 0] - y[j, 0]) ** 2 + (x[i, 1] - y[j, 1]) ** 2 + (x[i, 2] - y[j, 2]) ** 2)


@numba.njit(**_JIT)
def _spheres(points: NDArray) -> tuple[NDArray, NDArray]:
    """Spheres about the centroid of each set of points, shape (k, p, 3): centres (k, 3), radii (k,) [m]."""
    k, p = points.shape[0], points.shape[1]
    centres, rad = np.zeros((k, 3)), np.zeros(k)
    for t in range(k):
        for v in range(p):
            for c in range(3):
                centres[t, c] += points[t, v, c] / p
        for v in range(p):
            rad[t] = max(rad[t], _apart(points[t], v, centres, t))
    return centres, rad


@numba.njit(**_JIT)
def _self_gaps(tris: NDArray, within: float) -> NDArray:
    """Smallest gap between the triangles of links ``i`` and ``j >= i + 2``, else ``inf``, shape (n + 1, n + 1) [m].

    Links' spheres first (triangles ``2i - 1, 2i`` of link ``i``; one at either end), then triangles'.
    """
    T, thick = tris.shape[0], 2.0 * spatial_body.HALF_THICKNESS
    n1 = T // 2 + 1
    links = np.empty((n1, 6, 3))
    for i in range(n1):
        first, last = max(2 * i - 1, 0), min(2 * i, T - 1)
        links[i, :3], links[i, 3:] = tris[first], tris[last]
    lc, lr = _spheres(links)
    tc, tr = _spheres(tris)
    out = np.full((n1, n1), np.inf)
    work, pa, pb = gjk.workspace(), np.empty(3), np.empty(3)
    for i in range(n1):
        for j in range(i + 2, n1):
            out[i, j] = _apart(lc, i, lc, j) - lr[i] - lr[j] - thick
            if out[i, j] >= within:
                continue
            out[i, j] = np.inf
            for t in range(max(2 * i - 1, 0), min(2 * i, T - 1) + 1):
                for u in range(2 * j - 1, min(2 * j, T - 1) + 1):
                    gap = _apart(tc, t, tc, u) - tr[t] - tr[u] - thick
                    if gap < within:
                        gap = gjk.distance_into(tris[t], tris[u], work, pa, pb) - thick
                    out[i, j] = min(out[i, j], gap)
    return out


@numba.njit(**_JIT)
def link_gaps(q: NDArray, a: float, b: float, starts: NDArray, ends: NDArray, radii: NDArray, within: float
              ) -> tuple[NDArray, NDArray]:
    """Each link's smallest obstacle gap and the smallest gap of every pair of links two or more apart.

    Args:
        q: Joint angles, shape (n,) [rad].
        a: Half base width [m].
        b: Triangle height [m].
        starts: Capsule axis starts, shape (m, 3) [m].
        ends: Capsule axis ends, shape (m, 3) [m].
        radii: Capsule radii, shape (m,) [m].
        within: Prefilter [m] (module docstring): gaps below it are exact, others lower bounds.

    Returns:
        ``(obstacle (n + 1,), itself (n + 1, n + 1))`` [m]; ``inf`` without obstacles, and for
        pairs ``(i, j)`` other than ``j >= i + 2``.
    """
    tris = spatial_body.triangles(q, a, b)
    obstacle = np.full(q.size + 1, np.inf)
    if radii.size:
        gaps = spatial_body.obstacle_distances(tris, starts, ends, radii, within)[0]
        for t in range(tris.shape[0]):
            link = (t + 1) // 2
            obstacle[link] = min(obstacle[link], gaps[t].min())
    return obstacle, _self_gaps(tris, within)


@numba.njit(**_JIT)
def clearances(q: NDArray, a: float, b: float, starts: NDArray, ends: NDArray, radii: NDArray, within: float
               ) -> tuple[float, float]:
    """Smallest obstacle gap and smallest self gap at ``q``, exact where below ``within`` [m]."""
    obstacle, itself = link_gaps(q, a, b, starts, ends, radii, within)
    return obstacle.min(), itself.min()


@numba.njit(**_JIT)
def motion_clear(q1: NDArray, q2: NDArray, a: float, b: float, starts: NDArray, ends: NDArray, radii: NDArray,
                 margin: float) -> bool:
    """Whether the straight joint-space motion ``q1 -> q2`` keeps ``margin`` at its checked states, by advancement.

    Every state in between keeps at least ``margin / 2`` to every obstacle and between links two or
    more apart (module docstring). Arguments as :func:`link_gaps`, ``margin`` [m].
    """
    reach = reaches(q1, q2, levers(q1.size, a, b))
    within = max(margin, EXACT_WITHIN)
    n1 = reach.size
    t = 0.0
    while True:
        obstacle, itself = link_gaps(q1 + t * (q2 - q1), a, b, starts, ends, radii, within)
        if obstacle.min() < margin or itself.min() < margin:
            return False
        if t >= 1.0:
            return True
        step = np.inf
        for i in range(n1):
            if reach[i] > 0.0:
                step = min(step, (obstacle[i] - 0.5 * margin) / reach[i])
            for j in range(i + 2, n1):
                if reach[i] + reach[j] > 0.0:
                    step = min(step, (itself[i, j] - 0.5 * margin) / (reach[i] + reach[j]))
        t = min(1.0, t + step)
