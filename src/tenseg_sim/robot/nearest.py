"""The least distance of the body to the obstacles, or between its links, and the pairs near it: bounds first.

:func:`tenseg_sim.robot.body.obstacle_gaps` and :func:`~tenseg_sim.robot.body.self_gaps` compute
the exact distance of every pair, ``O(n m)`` and ``O(n^2)`` polygon distances. Where only the
least distance is wanted, and the pairs within ``prune`` of it (the contact monitor measures those
with MuJoCo), a pair's bounding circles give a lower bound of its distance at the cost of one
square root: the exact distance is computed first for the pair of least bound, then for every
pair whose bound is within ``prune`` of the least exact distance found so far, until no pair is
left whose bound is. Every pair within ``prune`` of the least distance has its bound within it,
so the least distance and those pairs are exactly those of the full matrix (the same polygon
distances, bit for bit), at a few exact evaluations instead of all of them.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.robot import body

_JIT = {"cache": True, "nogil": True}
_OBSTACLES, _LINKS = 0, 1


@numba.njit(**_JIT)
def _distance(kind: int, polys: NDArray, centers: NDArray, radii: NDArray, k: int, j: int) -> float:
    """The exact distance of pair ``(k, j)``: link ``k`` to circle ``j``, or to link ``j`` [m]."""
    if kind == _LINKS:
        return body.polygon_polygon(polys[k], polys[j])[0]
    return body.point_polygon(centers[j, 0], centers[j, 1], polys[k])[0] - radii[j]


@numba.njit(**_JIT)
def _nearest(kind: int, polys: NDArray, lower: NDArray, centers: NDArray, radii: NDArray, prune: float
             ) -> tuple[float, NDArray, int]:
    """The least exact distance of the pairs of finite ``lower``, the pairs within ``prune`` of it, the evaluations."""
    rows, cols = lower.shape
    exact = np.full((rows, cols), np.inf)
    done = np.zeros((rows, cols), dtype=np.bool_)
    seed, least = (-1, -1), np.inf
    for k in range(rows):
        for j in range(cols):
            if lower[k, j] < least:
                seed, least = (k, j), lower[k, j]
    if seed[0] < 0:
        return np.inf, done, 0
    k, j = seed  # the pair of least bound first: its distance makes the tests below tight
    best = exact[k, j] = _distance(kind, polys, centers, radii, k, j)
    done[k, j], evaluated, changed = True, 1, True
    while changed:  # the bound falls with each distance found: again until no bound is within it
        changed = False
        for k in range(rows):
            for j in range(cols):
                if not done[k, j] and lower[k, j] <= best + prune:
                    exact[k, j] = _distance(kind, polys, centers, radii, k, j)
                    done[k, j], evaluated, changed = True, evaluated + 1, True
                    best = min(best, exact[k, j])
    near = np.zeros((rows, cols), dtype=np.bool_)
    for k in range(rows):
        for j in range(cols):
            near[k, j] = done[k, j] and exact[k, j] <= best + prune
    return best, near, evaluated


@numba.njit(**_JIT)
def near_obstacles(q: NDArray, a: float, b: float, centers: NDArray, radii: NDArray, prune: float
                   ) -> tuple[float, NDArray, int]:
    """The body's least signed clearance to the circles and the link-circle pairs within ``prune`` of it.

    Returns:
        ``(least, near, evaluated)``: the least of :func:`tenseg_sim.robot.body.obstacle_gaps` [m]
        (``inf`` without circles), the mask of its pairs within ``prune`` [m] of it, shape (n + 1, m),
        and how many exact distances were computed.
    """
    polys = body.polygons(q, a, b)
    circles = body.bounding_circles(polys)
    lower = np.empty((polys.shape[0], centers.shape[0]))
    for k in range(polys.shape[0]):
        for j in range(centers.shape[0]):
            lower[k, j] = np.hypot(circles[k, 0] - centers[j, 0], circles[k, 1] - centers[j, 1]) - circles[k, 2] \
                - radii[j]
    return _nearest(_OBSTACLES, polys, lower, centers, radii, prune)


@numba.njit(**_JIT)
def near_links(q: NDArray, a: float, b: float, prune: float) -> tuple[float, NDArray, int]:
    """The least distance between non-adjacent links and the pairs ``k < l`` within ``prune`` of it.

    Returns:
        ``(least, near, evaluated)``: the least of :func:`tenseg_sim.robot.body.self_gaps` [m]
        (``inf`` with fewer than three links), the mask of its pairs ``k < l`` within ``prune`` [m]
        of it, shape (n + 1, n + 1), and how many exact distances were computed.
    """
    polys = body.polygons(q, a, b)
    circles = body.bounding_circles(polys)
    n1 = polys.shape[0]
    lower = np.full((n1, n1), np.inf)
    for k in range(n1):
        for ll in range(k + 2, n1):
            lower[k, ll] = np.hypot(circles[k, 0] - circles[ll, 0], circles[k, 1] - circles[ll, 1]) - circles[k, 2] \
                - circles[ll, 2]
    return _nearest(_LINKS, polys, lower, circles, circles[:, 2].copy(), prune)


def least_clearance(q: NDArray, a: float, b: float, centers: NDArray, radii: NDArray) -> float:
    """The body's least signed clearance to the circles [m] (``inf`` without circles): ``obstacle_gaps(...).min()``."""
    centers = np.ascontiguousarray(centers, dtype=float).reshape(-1, 2)
    return float(near_obstacles(np.ascontiguousarray(q, dtype=float), float(a), float(b), centers,
                                np.ascontiguousarray(radii, dtype=float).reshape(-1), 0.0)[0])
