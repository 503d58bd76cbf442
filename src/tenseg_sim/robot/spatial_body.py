"""Exact 3D geometry of the spatial chain's links: triangles, distances to obstacles and between links.

Every module (``docs/spatial.md``) is two triangles; module ``k``'s proximal triangle is rigid with
link ``k - 1`` and its distal one with link ``k``. :func:`triangles` lists them in link order, each
as its vertices ``(apex, left base vertex, right base vertex)``: index ``2(k - 1)`` is module
``k``'s proximal triangle, ``2k - 1`` its distal one, so triangle ``t`` belongs to link
``(t + 1) // 2`` (:func:`triangle_links`): link 0 has one, links ``1 .. n-1`` two, link ``n`` one.

A triangle's solid is its three vertices swept by a ball of radius :data:`HALF_THICKNESS`, which
contains the printed prism; an obstacle is a capsule (``starts``, ``ends``, ``radii`` [m]; a sphere
when start equals end). Distances come from GJK on the hulls (:mod:`tenseg_sim.robot.gjk`):

    gap = hull distance - HALF_THICKNESS - radius      (obstacles)
    gap = hull distance - 2 HALF_THICKNESS             (two triangles)

exact while the hulls are apart. When the hulls touch or overlap the hull distance is 0 and the
gap is ``-HALF_THICKNESS - radius`` (``-2 HALF_THICKNESS``): the swept solids' signed distance
when the hulls just touch, and an upper bound of it (less deep than the truth) when they overlap
further. Either way the gap is negative, so penetration never reads as clearance.

The normal is the unit direction from the obstacle (or triangle ``j``) to the triangle (``i``)
along the witness points, so that for a change ``dq`` of the angles

    d gap = normal . (J_point dq)          J_point: spatial_kinematics.point_jacobian

(``normal . (J_i - J_j) dq`` between two triangles). On overlap it falls back to the direction
from the obstacle's axis point nearest the triangle's centroid (triangle ``j``'s centroid) to the
triangle's centroid, or the triangle's plane normal if those coincide.

Both distance functions take a prefilter ``within`` [m]: an entry whose bounding-sphere bound
(triangle centroid, radius to its farthest vertex) is at least ``within`` skips GJK and reports
that bound, a lower bound of its gap, with a point and a normal that give the bound's own
gradient by the same formula. Rows a controller activates below ``within`` are then exact, and
``n = 40`` with ten obstacles stays cheap.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from tenseg_sim.robot import gjk, segment, spatial_kinematics

_JIT = {"cache": True, "nogil": True}
#: Radius of the ball that sweeps a triangle's vertices [m].
HALF_THICKNESS = segment.THICKNESS / 2


@numba.njit(**_JIT)
def _put(out: NDArray, t: int, apex: NDArray, r: NDArray, side: float, w: int, a: float, b: float) -> None:
    """Triangle ``t``: apex, base centre ``apex + side b r x``, base vertices ``+- a r w`` (``w = 1``: y, ``2``: -z)."""
    sign = 1.0 if w == 1 else -1.0
    for c in range(3):
        centre = apex[c] + side * b * r[c, 0]
        out[t, 0, c] = apex[c]
        out[t, 1, c] = centre + sign * a * r[c, w]
        out[t, 2, c] = centre - sign * a * r[c, w]


@numba.njit(**_JIT)
def triangles(q: NDArray, a: float, b: float) -> NDArray:
    """Vertices of every triangle in link order (see the module docstring).

    Args:
        q: Joint angles, shape (n,) [rad].
        a: Half base width [m].
        b: Triangle height [m].

    Returns:
        Shape (2n, 3, 3) [m]: triangle, vertex (apex, left, right), coordinate.
    """
    joints, rot, _, _, _ = spatial_kinematics.kernel(q, b)
    out = np.empty((2 * q.size, 3, 3))
    for j in range(q.size):  # module j + 1: left is +w, w = y (yaw) or -z (pitch) of the link frame
        w = 1 if j % 2 == 0 else 2
        _put(out, 2 * j, joints[j], rot[j], -1.0, w, a, b)
        _put(out, 2 * j + 1, joints[j], rot[j + 1], 1.0, w, a, b)
    return out


def triangle_links(n: int) -> NDArray:
    """Link of every triangle of :func:`triangles`, ``(t + 1) // 2``, shape (2n,)."""
    return (np.arange(2 * n) + 1) // 2


@numba.njit(**_JIT)
def _unit(v: NDArray) -> tuple[NDArray, float]:
    d = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return (v / d if d > 0.0 else v), d


@numba.njit(**_JIT)
def _spheres(tris: NDArray) -> tuple[NDArray, NDArray]:
    """Bounding spheres of the triangles: centroids (T, 3) and radii (T,) [m]."""
    T = tris.shape[0]
    centres = np.zeros((T, 3))
    rad = np.zeros(T)
    for t in range(T):
        for c in range(3):
            centres[t, c] = (tris[t, 0, c] + tris[t, 1, c] + tris[t, 2, c]) / 3.0
        for v in range(3):
            r2 = 0.0
            for c in range(3):
                r2 += (tris[t, v, c] - centres[t, c]) ** 2
            rad[t] = max(rad[t], np.sqrt(r2))
    return centres, rad


@numba.njit(**_JIT)
def _fallback(tri: NDArray, other: NDArray) -> NDArray:
    """Overlap normal: from ``other`` (a point) to the triangle's centroid, else its plane normal."""
    c = (tri[0] + tri[1] + tri[2]) / 3.0
    u, d = _unit(c - other)
    if d > 0.0:
        return u
    return _unit(np.cross(tri[1] - tri[0], tri[2] - tri[0]))[0]


@numba.njit(**_JIT)
def _nearest_on_axis(p0: NDArray, p1: NDArray, x: NDArray, out: NDArray) -> float:
    """Writes the point of the segment ``p0 p1`` nearest ``x`` into ``out``; returns their distance [m]."""
    ee = ex = 0.0
    for c in range(3):
        ee += (p1[c] - p0[c]) ** 2
        ex += (x[c] - p0[c]) * (p1[c] - p0[c])
    t = min(max(ex / ee, 0.0), 1.0) if ee > 0.0 else 0.0
    d2 = 0.0
    for c in range(3):
        out[c] = p0[c] + t * (p1[c] - p0[c])
        d2 += (x[c] - out[c]) ** 2
    return np.sqrt(d2)


@numba.njit(**_JIT)
def obstacle_distances(tris: NDArray, starts: NDArray, ends: NDArray, radii: NDArray, within: float = np.inf
                       ) -> tuple[NDArray, NDArray, NDArray]:
    """Gaps between every triangle and every capsule, with witness points and normals.

    Args:
        tris: Triangles, shape (T, 3, 3) [m].
        starts: Capsule axis starts, shape (m, 3) [m].
        ends: Capsule axis ends, shape (m, 3) [m] (equal to the start for a sphere).
        radii: Capsule radii, shape (m,) [m].
        within: Prefilter [m]: an entry whose triangle's bounding sphere gives a gap bound of at
            least ``within`` skips GJK and reports that bound (never more than its true gap), the
            point of the bounding sphere nearest the capsule's axis and the normal from the axis
            to the sphere's centre. ``inf``: every entry is exact.

    Returns:
        ``(gaps (T, m) [m], points_on_triangles (T, m, 3) [m], normals (T, m, 3))``: the normal
        points from the obstacle to the triangle (see the module docstring for overlaps).
    """
    T, m = tris.shape[0], radii.size
    gaps, points, normals = np.empty((T, m)), np.empty((T, m, 3)), np.empty((T, m, 3))
    centres, rad = _spheres(tris)
    axis, work, pb = np.empty((2, 3)), gjk.workspace(), np.empty(3)
    for o in range(m):
        axis[0], axis[1] = starts[o], ends[o]
        for t in range(T):
            d = _nearest_on_axis(axis[0], axis[1], centres[t], pb)
            bound = d - rad[t] - HALF_THICKNESS - radii[o]
            if bound >= within and d > 0.0:
                gaps[t, o] = bound
                for c in range(3):
                    normals[t, o, c] = (centres[t, c] - pb[c]) / d
                    points[t, o, c] = centres[t, c] - rad[t] * normals[t, o, c]
                continue
            pa = points[t, o]
            d = gjk.distance_into(tris[t], axis, work, pa, pb)
            gaps[t, o] = d - HALF_THICKNESS - radii[o]
            if d > 0.0:
                for c in range(3):
                    normals[t, o, c] = (pa[c] - pb[c]) / d
            else:
                _nearest_on_axis(axis[0], axis[1], centres[t], pb)
                normals[t, o] = _fallback(tris[t], pb)
    return gaps, points, normals


@numba.njit(**_JIT)
def _apart(centres: NDArray, i: int, j: int) -> float:
    return np.sqrt((centres[i, 0] - centres[j, 0]) ** 2 + (centres[i, 1] - centres[j, 1]) ** 2
                   + (centres[i, 2] - centres[j, 2]) ** 2)


@numba.njit(**_JIT)
def self_pairs(links: NDArray) -> NDArray:
    """Triangle pairs ``(i, j)``, ``i < j``, of links at least two apart, shape (P, 2)."""
    T = links.size
    out = np.empty((T * (T - 1) // 2, 2), np.int64)
    P = 0
    for i in range(T):
        for j in range(i + 1, T):
            if abs(links[i] - links[j]) >= 2:
                out[P, 0], out[P, 1] = i, j
                P += 1
    return out[:P]


@numba.njit(**_JIT)
def _pair_distances(tris: NDArray, pairs: NDArray, within: float
                    ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    P = pairs.shape[0]
    gaps = np.empty(P)
    pi, pj, normals = np.empty((P, 3)), np.empty((P, 3)), np.empty((P, 3))
    centres, rad = _spheres(tris)
    work = gjk.workspace()
    for r in range(P):
        i, j = pairs[r, 0], pairs[r, 1]
        d = _apart(centres, i, j)
        bound = d - rad[i] - rad[j] - 2.0 * HALF_THICKNESS
        if bound >= within and d > 0.0:  # a lower bound of the gap, between the bounding spheres
            gaps[r] = bound
            for c in range(3):
                normals[r, c] = (centres[i, c] - centres[j, c]) / d
                pi[r, c] = centres[i, c] - rad[i] * normals[r, c]
                pj[r, c] = centres[j, c] + rad[j] * normals[r, c]
            continue
        d = gjk.distance_into(tris[i], tris[j], work, pi[r], pj[r])
        gaps[r] = d - 2.0 * HALF_THICKNESS
        if d > 0.0:
            for c in range(3):
                normals[r, c] = (pi[r, c] - pj[r, c]) / d
        else:
            normals[r] = _fallback(tris[i], centres[j])
    return gaps, pi, pj, normals


def self_distances(tris: NDArray, links: ArrayLike, within: float = np.inf
                   ) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """Gaps between the triangles of links at least two apart (links ``k``, ``k + 1`` share a hinge).

    Args:
        tris: Triangles, shape (T, 3, 3) [m].
        links: Link of every triangle, shape (T,) (:func:`triangle_links`).
        within: Prefilter [m]: a pair whose bounding spheres give a gap bound of at least
            ``within`` skips GJK and reports that bound (never more than its true gap), with the
            points on the bounding spheres and the normal between their centres. ``inf``: every
            pair is exact.

    Returns:
        ``(pairs (P, 2), gaps (P,) [m], points_i (P, 3) [m], points_j (P, 3) [m], normals (P, 3))``;
        the normal points from triangle ``j`` to triangle ``i``.
    """
    pairs = self_pairs(np.ascontiguousarray(links, dtype=np.int64))
    return (pairs, *_pair_distances(np.ascontiguousarray(tris, dtype=float), pairs, float(within)))


@numba.njit(**_JIT)
def _min_pair_gap(tris: NDArray, pairs: NDArray) -> float:
    """Smallest exact gap over ``pairs``: GJK in the order of the sphere bounds until a bound exceeds the best."""
    centres, rad = _spheres(tris)
    P = pairs.shape[0]
    bounds = np.empty(P)
    for r in range(P):
        i, j = pairs[r, 0], pairs[r, 1]
        bounds[r] = _apart(centres, i, j) - rad[i] - rad[j] - 2.0 * HALF_THICKNESS
    best, work, pa, pb = np.inf, gjk.workspace(), np.empty(3), np.empty(3)
    for r in np.argsort(bounds):
        if bounds[r] >= best:
            break
        best = min(best, gjk.distance_into(tris[pairs[r, 0]], tris[pairs[r, 1]], work, pa, pb) - 2.0 * HALF_THICKNESS)
    return best


def _obstacles(starts: ArrayLike, ends: ArrayLike, radii: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    as_array = np.ascontiguousarray
    return (as_array(starts, dtype=float).reshape(-1, 3), as_array(ends, dtype=float).reshape(-1, 3),
            as_array(radii, dtype=float).reshape(-1))


def clearance(q: ArrayLike, a: float, b: float, starts: ArrayLike, ends: ArrayLike, radii: ArrayLike) -> float:
    """Smallest gap between the body and the obstacles [m] (``inf`` without obstacles).

    Args:
        q: Joint angles, shape (n,) [rad].
        a: Half base width [m].
        b: Triangle height [m].
        starts: Capsule axis starts, shape (m, 3) [m].
        ends: Capsule axis ends, shape (m, 3) [m].
        radii: Capsule radii, shape (m,) [m].
    """
    starts, ends, radii = _obstacles(starts, ends, radii)
    if radii.size == 0:
        return float(np.inf)
    tris = triangles(np.ascontiguousarray(q, dtype=float), float(a), float(b))
    return float(obstacle_distances(tris, starts, ends, radii)[0].min())


def self_clearance(q: ArrayLike, a: float, b: float) -> float:
    """Smallest exact gap between links at least two apart [m] (``inf`` for ``n = 1``).

    Args:
        q: Joint angles, shape (n,) [rad].
        a: Half base width [m].
        b: Triangle height [m].
    """
    q = np.ascontiguousarray(q, dtype=float)
    return float(_min_pair_gap(triangles(q, float(a), float(b)), self_pairs(triangle_links(q.size))))
