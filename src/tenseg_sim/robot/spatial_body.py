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

import functools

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
        ex, ey, ez = ends[o, 0] - starts[o, 0], ends[o, 1] - starts[o, 1], ends[o, 2] - starts[o, 2]
        ee = ex * ex + ey * ey + ez * ez
        for t in range(T):  # bounding sphere against the axis, in scalars
            rx, ry, rz = centres[t, 0] - starts[o, 0], centres[t, 1] - starts[o, 1], centres[t, 2] - starts[o, 2]
            s = min(max((rx * ex + ry * ey + rz * ez) / ee, 0.0), 1.0) if ee > 0.0 else 0.0
            rx, ry, rz = rx - s * ex, ry - s * ey, rz - s * ez
            d = np.sqrt(rx * rx + ry * ry + rz * rz)
            bound = d - rad[t] - HALF_THICKNESS - radii[o]
            if bound >= within and d > 0.0:
                gaps[t, o] = bound
                normals[t, o, 0], normals[t, o, 1], normals[t, o, 2] = rx / d, ry / d, rz / d
                for c in range(3):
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
def _apart(centres: NDArray, i: int, centres_j: NDArray, j: int) -> float:
    return np.sqrt((centres[i, 0] - centres_j[j, 0]) ** 2 + (centres[i, 1] - centres_j[j, 1]) ** 2
                   + (centres[i, 2] - centres_j[j, 2]) ** 2)


@numba.njit(**_JIT)
def _groups(links: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Triangles grouped by link: ``(order (T,), offsets (G + 1,), group links (G,))``."""
    order = np.argsort(links, kind="mergesort")
    offsets = np.zeros(links.size + 1, np.int64)
    glinks = np.empty(links.size, np.int64)
    G = 0
    for r in range(links.size):
        if r == 0 or links[order[r]] != glinks[G - 1]:
            glinks[G], offsets[G] = links[order[r]], r
            G += 1
    offsets[G] = links.size
    return order, offsets[: G + 1], glinks[:G]


@numba.njit(**_JIT)
def _pairs(order: NDArray, offsets: NDArray, glinks: NDArray) -> NDArray:
    """Triangle pairs of groups at least two links apart, grouped by link pair, shape (P, 2)."""
    G = glinks.size
    P = 0
    for g in range(G):
        for h in range(g + 1, G):
            if abs(glinks[g] - glinks[h]) >= 2:
                P += (offsets[g + 1] - offsets[g]) * (offsets[h + 1] - offsets[h])
    out = np.empty((P, 2), np.int64)
    P = 0
    for g in range(G):
        for h in range(g + 1, G):
            if abs(glinks[g] - glinks[h]) >= 2:
                for r in range(offsets[g], offsets[g + 1]):
                    for u in range(offsets[h], offsets[h + 1]):
                        out[P, 0], out[P, 1] = order[r], order[u]
                        P += 1
    return out


@numba.njit(**_JIT)
def self_pairs(links: NDArray) -> NDArray:
    """Triangle pairs ``(i, j)`` of links at least two apart, ``i`` of the lower link, shape (P, 2).

    Grouped by link pair: the order of :func:`self_distances`.
    """
    return _pairs(*_groups(links))


@functools.lru_cache(maxsize=16)
def _structure(key: bytes) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(order, offsets, group links, pairs)`` of the links ``np.frombuffer(key, int64)``, read-only."""
    order, offsets, glinks = _groups(np.frombuffer(key, np.int64).copy())
    out = (order, offsets, glinks, _pairs(order, offsets, glinks))
    for x in out:
        x.flags.writeable = False
    return out


@numba.njit(**_JIT)
def _group_spheres(tris: NDArray, order: NDArray, offsets: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Each link's sphere about the centroid of its vertices: centres (G, 3), radii (G,), group of each triangle."""
    G = offsets.size - 1
    centres, rad, group = np.zeros((G, 3)), np.zeros(G), np.empty(order.size, np.int64)
    for g in range(G):
        w = 1.0 / (3.0 * (offsets[g + 1] - offsets[g]))
        for r in range(offsets[g], offsets[g + 1]):
            group[order[r]] = g
            for v in range(3):
                for c in range(3):
                    centres[g, c] += w * tris[order[r], v, c]
        for r in range(offsets[g], offsets[g + 1]):
            for v in range(3):
                rad[g] = max(rad[g], _apart(tris[order[r]], v, centres, g))
    return centres, rad, group


@numba.njit(**_JIT)
def _bound(gaps, pi, pj, normals, r, ci, i, ri, cj, j, rj) -> None:
    """Entry ``r`` is the bound between the spheres ``(ci[i], ri)`` and ``(cj[j], rj)``."""
    d = _apart(ci, i, cj, j)
    gaps[r] = d - ri - rj - 2.0 * HALF_THICKNESS
    for c in range(3):
        normals[r, c] = (ci[i, c] - cj[j, c]) / d
        pi[r, c] = ci[i, c] - ri * normals[r, c]
        pj[r, c] = cj[j, c] + rj * normals[r, c]


@numba.njit(**_JIT)
def _kinds(pairs, offsets, glinks, gc, gr, tc, tr, within) -> NDArray:
    """How each pair is reported: 0 the links' sphere bound, 1 the triangles' sphere bound, 2 GJK."""
    kinds = np.empty(pairs.shape[0], np.int8)
    r = 0
    for g in range(glinks.size):
        for h in range(g + 1, glinks.size):
            if abs(glinks[g] - glinks[h]) < 2:
                continue
            size = (offsets[g + 1] - offsets[g]) * (offsets[h + 1] - offsets[h])
            d = _apart(gc, g, gc, h)
            if d - gr[g] - gr[h] - 2.0 * HALF_THICKNESS >= within and d > 0.0:
                kinds[r: r + size] = 0
            else:
                for k in range(r, r + size):
                    i, j = pairs[k, 0], pairs[k, 1]
                    d = _apart(tc, i, tc, j)
                    kinds[k] = 1 if d - tr[i] - tr[j] - 2.0 * HALF_THICKNESS >= within and d > 0.0 else 2
            r += size
    return kinds


@numba.njit(**_JIT)
def _self_kernel(tris, order, offsets, glinks, pairs, within, near_only):
    gc, gr, group = _group_spheres(tris, order, offsets)
    tc, tr = _spheres(tris)
    kinds = _kinds(pairs, offsets, glinks, gc, gr, tc, tr, within)
    rows = np.nonzero(kinds == 2)[0] if near_only else np.arange(kinds.size)
    P = rows.size
    gaps, pi, pj, normals = np.empty(P), np.empty((P, 3)), np.empty((P, 3)), np.empty((P, 3))
    work = gjk.workspace()
    for r in range(P):
        i, j = pairs[rows[r], 0], pairs[rows[r], 1]
        kind = kinds[rows[r]]
        if kind == 0:
            _bound(gaps, pi, pj, normals, r, gc, group[i], gr[group[i]], gc, group[j], gr[group[j]])
        elif kind == 1:
            _bound(gaps, pi, pj, normals, r, tc, i, tr[i], tc, j, tr[j])
        else:
            d = gjk.distance_into(tris[i], tris[j], work, pi[r], pj[r])
            gaps[r] = d - 2.0 * HALF_THICKNESS
            if d > 0.0:
                for c in range(3):
                    normals[r, c] = (pi[r, c] - pj[r, c]) / d
            else:
                normals[r] = _fallback(tris[i], tc[j])
    return rows, gaps, pi, pj, normals


def self_distances(tris: NDArray, links: ArrayLike, within: float = np.inf, near_only: bool = False
                   ) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """Gaps between the triangles of links at least two apart (links ``k``, ``k + 1`` share a hinge).

    Args:
        tris: Triangles, shape (T, 3, 3) [m].
        links: Link of every triangle, shape (T,) (:func:`triangle_links`).
        within: Prefilter [m]: a pair whose links' bounding spheres, or else whose triangles'
            bounding spheres, give a gap bound of at least ``within`` skips GJK and reports that
            bound (never more than its true gap), with the points on the two spheres and the
            normal between their centres. ``inf``: every pair is exact.
        near_only: Report only the pairs that passed the prefilter (all exact, every pair whose
            gap is below ``within`` among them) instead of every pair.

    Returns:
        ``(pairs (P, 2), gaps (P,) [m], points_i (P, 3) [m], points_j (P, 3) [m], normals (P, 3))``:
        the pairs of :func:`self_pairs` (those that passed, with ``near_only``); the normal points
        from triangle ``j`` to triangle ``i``.
    """
    order, offsets, glinks, pairs = _structure(np.ascontiguousarray(links, dtype=np.int64).tobytes())
    rows, *out = _self_kernel(np.ascontiguousarray(tris, dtype=float), order, offsets, glinks, pairs,
                              float(within), bool(near_only))
    return (pairs[rows] if near_only else pairs, *out)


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

    The near pairs of :func:`self_distances` under a growing ``within``: once their smallest gap is
    below ``within``, no skipped pair (each at least ``within`` away) can be closer.

    Args:
        q: Joint angles, shape (n,) [rad].
        a: Half base width [m].
        b: Triangle height [m].
    """
    q = np.ascontiguousarray(q, dtype=float)
    tris, links = triangles(q, float(a), float(b)), triangle_links(q.size)
    for within in (0.05, 1.0, np.inf):
        gaps = self_distances(tris, links, within, near_only=True)[1]
        if gaps.size and gaps.min() < within:
            return float(gaps.min())
    return float(np.inf)
