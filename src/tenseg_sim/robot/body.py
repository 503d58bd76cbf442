"""Exact planar geometry of the body as rigid convex links, compiled with numba.

The triangles of :mod:`tenseg_sim.robot.geometry` pair up into rigid links: ``link_0`` is the
fixed lower triangle of segment 1 (apex at joint 1, base at the origin); ``link_k``
(``k = 1 .. n-1``) is the upper triangle of segment ``k`` and the lower triangle of segment
``k + 1``, which share their base, a rhombus with vertices ``p_k``, ``c_k + a n_k``,
``p_{k+1}``, ``c_k - a n_k`` (``c_k = p_k + b u_k`` the base centre, ``u_k`` the link
direction, ``n_k`` its normal); ``link_n`` is the upper triangle of segment ``n`` (base at the
end effector). Each link is stored as four vertices (a triangle repeats its last one), so a
pose is an array of shape ``(n + 1, 4, 2)``. Links ``k`` and ``k + 1`` touch at joint ``k + 1``
by design; every other pair of links can collide.

A point rigidly attached to ``link_k`` at ``x`` moves with joints ``1 .. k`` (joint ``s``
rotates every link from ``s`` on about ``p_s``), so its Jacobian column ``s`` is
``perp(x - p_s) = (-(x_y - p_{s,y}), x_x - p_{s,x})`` for ``s <= k`` and zero otherwise.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

_JIT = {"cache": True, "nogil": True}


@numba.njit(**_JIT)
def joint_positions(q: NDArray, b: float) -> NDArray:
    """Joint centres ``p_1 .. p_n`` and the end effector, shape (n + 1, 2) [m]."""
    n = q.size
    out = np.empty((n + 1, 2))
    out[0, 0], out[0, 1] = b, 0.0
    theta = 0.0
    for k in range(n):
        theta += q[k]
        step = b if k == n - 1 else 2.0 * b
        out[k + 1, 0] = out[k, 0] + step * np.cos(theta)
        out[k + 1, 1] = out[k, 1] + step * np.sin(theta)
    return out


@numba.njit(**_JIT)
def polygons(q: NDArray, a: float, b: float) -> NDArray:
    """Vertices of every link, shape (n + 1, 4, 2) [m] (see the module docstring)."""
    n = q.size
    p = joint_positions(q, b)
    out = np.empty((n + 1, 4, 2))
    out[0, 0, 0], out[0, 0, 1] = 0.0, a
    out[0, 1, 0], out[0, 1, 1] = b, 0.0
    out[0, 2, 0], out[0, 2, 1] = 0.0, -a
    out[0, 3] = out[0, 2]
    theta = 0.0
    for k in range(1, n + 1):
        theta += q[k - 1]
        link_vertices(p[k - 1, 0], p[k - 1, 1], theta, a, b, out[k])
        if k < n:
            out[k, 2] = p[k]
    return out


@numba.njit(**_JIT)
def link_vertices(px: float, py: float, theta: float, a: float, b: float, out: NDArray) -> tuple[float, float]:
    """Link ``k``'s vertices into ``out`` (4, 2) from joint ``k``'s centre ``(px, py)`` and direction ``theta``.

    Vertex 2 (the next joint) is the caller's, here vertex 3; returns the base centre ``p + b u`` [m] (the tip's).
    """
    ux, uy = np.cos(theta), np.sin(theta)
    cx, cy = px + b * ux, py + b * uy
    out[0, 0], out[0, 1] = px, py
    out[1, 0], out[1, 1] = cx - a * uy, cy + a * ux
    out[3, 0], out[3, 1] = cx + a * uy, cy - a * ux
    out[2] = out[3]
    return cx, cy


@numba.njit(**_JIT)
def _point_segment_sq(px, py, ax, ay, bx, by):
    """Squared distance from a point to a segment and the closest point of the segment."""
    ex, ey = bx - ax, by - ay
    ee = ex * ex + ey * ey
    t = ((px - ax) * ex + (py - ay) * ey) / ee if ee > 0.0 else 0.0
    t = min(max(t, 0.0), 1.0)
    cx, cy = ax + t * ex, ay + t * ey
    return (px - cx) ** 2 + (py - cy) ** 2, cx, cy


@numba.njit(**_JIT)
def _point_polygon_sq(px: float, py: float, poly: NDArray) -> tuple[float, float, float, bool]:
    """Squared distance from a point to a convex polygon's boundary, its closest point, and whether it is inside."""
    best, bx, by = np.inf, px, py
    inside = True
    sign = 0.0
    for e in range(4):
        ax, ay = poly[e, 0], poly[e, 1]
        cx, cy = poly[(e + 1) % 4, 0], poly[(e + 1) % 4, 1]
        if ax == cx and ay == cy:
            continue
        cross = (cx - ax) * (py - ay) - (cy - ay) * (px - ax)
        if cross != 0.0:
            if sign == 0.0:
                sign = np.sign(cross)
            elif np.sign(cross) != sign:
                inside = False
        d, qx, qy = _point_segment_sq(px, py, ax, ay, cx, cy)
        if d < best:
            best, bx, by = d, qx, qy
    return best, bx, by, inside


@numba.njit(**_JIT)
def point_polygon(px: float, py: float, poly: NDArray) -> tuple[float, float, float]:
    """Distance from a point to a convex polygon (0 inside) and the closest point on it [m]."""
    d2, bx, by, inside = _point_polygon_sq(px, py, poly)
    if inside:
        return 0.0, px, py
    return np.sqrt(d2), bx, by


@numba.njit(**_JIT)
def _segments_cross(ax, ay, bx, by, cx, cy, dx, dy) -> bool:
    d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    d3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    return d1 * d2 < 0.0 and d3 * d4 < 0.0


@numba.njit(**_JIT)
def _boxes_apart(P: NDArray, Q: NDArray) -> bool:
    """Whether the axis-aligned bounding boxes of two polygons are disjoint."""
    for axis in range(2):
        p_lo = p_hi = P[0, axis]
        q_lo = q_hi = Q[0, axis]
        for v in range(1, 4):
            p_lo, p_hi = min(p_lo, P[v, axis]), max(p_hi, P[v, axis])
            q_lo, q_hi = min(q_lo, Q[v, axis]), max(q_hi, Q[v, axis])
        if p_hi < q_lo or q_hi < p_lo:
            return True
    return False


@numba.njit(**_JIT)
def polygon_polygon(P: NDArray, Q: NDArray) -> tuple[float, float, float, float, float]:
    """Distance between two convex polygons (0 when they overlap) and a closest pair of points.

    Disjoint convex polygons are closest at a vertex of one of them, so the distance is the
    smallest vertex-to-polygon distance (compared squared, one square root at the end); they
    overlap only if a vertex is inside or two edges cross, which is tested only when their
    bounding boxes meet.

    Returns:
        ``(distance, px, py, qx, qy)`` [m]: ``(px, py)`` on ``P``, ``(qx, qy)`` on ``Q``.
    """
    apart = _boxes_apart(P, Q)
    best, wx, wy, vx, vy = np.inf, 0.0, 0.0, 0.0, 0.0
    for first in range(2):
        A, Bp = (P, Q) if first == 0 else (Q, P)
        for i in range(4):
            px, py = A[i, 0], A[i, 1]
            d, cx, cy, inside = _point_polygon_sq(px, py, Bp)
            if inside and not apart:
                return 0.0, px, py, px, py
            if d < best:
                if first == 0:
                    best, wx, wy, vx, vy = d, px, py, cx, cy
                else:
                    best, wx, wy, vx, vy = d, cx, cy, px, py
    if not apart:
        for i in range(4):
            for j in range(4):
                if _segments_cross(P[i, 0], P[i, 1], P[(i + 1) % 4, 0], P[(i + 1) % 4, 1],
                                   Q[j, 0], Q[j, 1], Q[(j + 1) % 4, 0], Q[(j + 1) % 4, 1]):
                    return 0.0, P[i, 0], P[i, 1], P[i, 0], P[i, 1]
    return np.sqrt(best), wx, wy, vx, vy


@numba.njit(**_JIT)
def obstacle_gaps(q: NDArray, a: float, b: float, centers: NDArray, radii: NDArray, cap: float = np.inf) -> NDArray:
    """Signed clearance of every link to every circle, shape (n + 1, m) [m] (``-r`` when the centre is inside).

    A pair whose bounding circles are ``cap`` or more apart gets that lower bound instead of the exact
    clearance (default: every pair exact): callers who only ask whether clearances stay above some
    value below ``cap`` save the exact distances of the far pairs.
    """
    polys = polygons(q, a, b)
    circles = bounding_circles(polys)
    out = np.empty((polys.shape[0], centers.shape[0]))
    for k in range(polys.shape[0]):
        for j in range(centers.shape[0]):
            lower = np.hypot(circles[k, 0] - centers[j, 0], circles[k, 1] - centers[j, 1]) - circles[k, 2] - radii[j]
            if lower >= cap:
                out[k, j] = lower
            else:
                out[k, j] = point_polygon(centers[j, 0], centers[j, 1], polys[k])[0] - radii[j]
    return out


@numba.njit(**_JIT)
def self_gaps(q: NDArray, a: float, b: float, cap: float = np.inf) -> NDArray:
    """Distance between every pair of non-adjacent links, shape (n + 1, n + 1) [m] (``inf`` elsewhere).

    With ``cap``, as in :func:`obstacle_gaps`: far pairs get their bounding circles' lower bound.
    """
    polys = polygons(q, a, b)
    circles = bounding_circles(polys)
    n1 = polys.shape[0]
    out = np.full((n1, n1), np.inf)
    for k in range(n1):
        for ll in range(k + 2, n1):
            lower = np.hypot(circles[k, 0] - circles[ll, 0], circles[k, 1] - circles[ll, 1]) - circles[k, 2] \
                - circles[ll, 2]
            d = lower if lower >= cap else polygon_polygon(polys[k], polys[ll])[0]
            out[k, ll] = d
            out[ll, k] = d
    return out


@numba.njit(**_JIT)
def link_gaps(q: NDArray, a: float, b: float, centers: NDArray, radii: NDArray, cap: float = np.inf
              ) -> tuple[NDArray, NDArray]:
    """Each link's smallest obstacle clearance and smallest self distance, with their gradients.

    Row ``k`` (``k = 0 .. n``) is link ``k``'s smallest clearance to any obstacle, row ``n + 1 + k``
    its smallest distance to a non-adjacent link, as the minima of :func:`obstacle_gaps` and
    :func:`self_gaps` (rows without such a pair: ``inf``). The gradient of a row is that of its
    nearest pair: ``e . perp(p - p_s)`` for the witness point ``p`` on the link and the unit
    direction ``e`` from the obstacle's nearest point (the module docstring's Jacobian); for two
    links, only the joints between them change the distance. Pairs at least ``cap`` apart by
    their bounding circles keep that lower bound and a zero gradient, as do centres inside a link
    and overlapping links (no direction).

    Returns:
        ``(gaps, gradients)``: shapes (2(n + 1),) [m] and (2(n + 1), n) [m/rad].
    """
    n = q.size
    polys = polygons(q, a, b)
    joints = joint_positions(q, b)
    circles = bounding_circles(polys)
    gaps = np.full(2 * (n + 1), np.inf)
    grads = np.zeros((2 * (n + 1), n))
    for k in range(n + 1):
        for j in range(centers.shape[0]):
            lower = np.hypot(circles[k, 0] - centers[j, 0], circles[k, 1] - centers[j, 1]) - circles[k, 2] - radii[j]
            if lower >= gaps[k]:
                continue
            if lower >= cap:
                gaps[k] = lower
                grads[k, :] = 0.0
                continue
            outside, px, py = point_polygon(centers[j, 0], centers[j, 1], polys[k])
            if outside - radii[j] >= gaps[k]:
                continue
            gaps[k] = outside - radii[j]
            grads[k, :] = 0.0
            if outside > 0.0:
                ex, ey = (px - centers[j, 0]) / outside, (py - centers[j, 1]) / outside
                for s in range(k):
                    grads[k, s] = lever(px, py, joints, s, ex, ey)
    for k in range(n + 1):
        for ll in range(k + 2, n + 1):
            lower = np.hypot(circles[k, 0] - circles[ll, 0], circles[k, 1] - circles[ll, 1]) - circles[k, 2] \
                - circles[ll, 2]
            if lower >= gaps[n + 1 + k] and lower >= gaps[n + 1 + ll]:
                continue
            row = np.zeros(n)
            d = lower
            if lower < cap:
                d, px, py, qx, qy = polygon_polygon(polys[k], polys[ll])
                if d > 0.0:
                    ex, ey = (px - qx) / d, (py - qy) / d
                    for s in range(k, ll):  # joints k + 1 .. l move link l, not link k
                        row[s] = -lever(qx, qy, joints, s, ex, ey)
            for r in (n + 1 + k, n + 1 + ll):
                if d < gaps[r]:
                    gaps[r] = d
                    grads[r, :] = row
    return gaps, grads


@numba.njit(**_JIT)
def displacements(q1: NDArray, q2: NDArray, a: float, b: float) -> NDArray:
    """Largest distance a point of each link has between two poses, shape (n + 1,) [m].

    A rigid motion moves a point ``x`` by ``|(R - I) x + t|``, a convex function of ``x``,
    so over each convex link it is largest at a vertex: the largest vertex displacement is
    exact.
    """
    p1, p2 = polygons(q1, a, b), polygons(q2, a, b)
    out = np.zeros(p1.shape[0])
    for k in range(p1.shape[0]):
        for v in range(4):
            out[k] = max(out[k], np.hypot(p1[k, v, 0] - p2[k, v, 0], p1[k, v, 1] - p2[k, v, 1]))
    return out


def clearance(q: ArrayLike, a: float, b: float, centers: ArrayLike, radii: ArrayLike) -> float:
    """Smallest signed clearance between the body and any circle [m] (``inf`` without circles)."""
    centers = np.ascontiguousarray(centers, dtype=float).reshape(-1, 2)
    return float(obstacle_gaps(np.ascontiguousarray(q, dtype=float), float(a), float(b), centers,
                               np.ascontiguousarray(radii, dtype=float).reshape(-1)).min(initial=np.inf))


def self_clearance(q: ArrayLike, a: float, b: float) -> float:
    """Smallest distance between two non-adjacent links [m] (``inf`` for n < 2)."""
    return float(self_gaps(np.ascontiguousarray(q, dtype=float), float(a), float(b)).min(initial=np.inf))


@numba.njit(**_JIT)
def lever(px: float, py: float, joints: NDArray, s: int, ex: float, ey: float) -> float:
    """``e . perp(p - p_s)``: how fast the point ``p`` moves along ``e`` per unit of joint ``s + 1`` (0-based ``s``)."""
    return (px - joints[s, 0]) * ey - (py - joints[s, 1]) * ex


@numba.njit(**_JIT)
def bounding_circles(polys: NDArray) -> NDArray:
    """Centre and radius of a circle holding each link, shape (links, 3) [m]."""
    out = np.empty((polys.shape[0], 3))
    for k in range(polys.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = circle_of(polys[k])
    return out


@numba.njit(**_JIT)
def circle_of(poly: NDArray) -> tuple[float, float, float]:
    """Centre and radius of a circle holding one link's vertices (4, 2) [m]."""
    cx, cy = 0.5 * (poly[0, 0] + poly[2, 0]), 0.5 * (poly[0, 1] + poly[2, 1])
    r2 = 0.0
    for v in range(4):
        r2 = max(r2, (poly[v, 0] - cx) ** 2 + (poly[v, 1] - cy) ** 2)
    return cx, cy, np.sqrt(r2)


@numba.njit(**_JIT)
def configuration_clearance(q: NDArray, a: float, b: float, centers: NDArray, radii: NDArray,
                            cap: float = np.inf) -> tuple[float, float]:
    """Smallest link-obstacle clearance and smallest distance between non-adjacent links at ``q``, capped [m]."""
    return polygons_clearance(polygons(q, a, b), centers, radii, cap)


@numba.njit(**_JIT)
def polygons_clearance(polys: NDArray, centers: NDArray, radii: NDArray, cap: float) -> tuple[float, float]:
    """:func:`configuration_clearance` of the links ``polys`` (all of a pose's, or its first ones) [m].

    Returns ``min(clearance, cap)`` of each: pairs whose bounding circles are already farther apart
    than the best distance found or than ``cap`` are skipped: exact up to the cap, a few pairs.
    """
    circles = bounding_circles(polys)
    n1 = polys.shape[0]
    obstacle = cap
    for k in range(n1):
        for j in range(centers.shape[0]):
            lower = np.hypot(circles[k, 0] - centers[j, 0], circles[k, 1] - centers[j, 1]) - circles[k, 2] - radii[j]
            if lower < obstacle:
                obstacle = min(obstacle, point_polygon(centers[j, 0], centers[j, 1], polys[k])[0] - radii[j])
    itself = cap
    for k in range(n1):
        for ll in range(k + 2, n1):
            lower = np.hypot(circles[k, 0] - circles[ll, 0], circles[k, 1] - circles[ll, 1]) - circles[k, 2] \
                - circles[ll, 2]
            if lower < itself:
                itself = min(itself, polygon_polygon(polys[k], polys[ll])[0])
    return obstacle, itself


@numba.njit(**_JIT)
def levers(n: int, a: float, b: float) -> NDArray:
    """``R_s = 2b (n - s) + b + a``: a bound of the distance from joint ``s`` to any point it moves [m]."""
    out = np.empty(n)
    for s in range(n):
        out[s] = 2.0 * b * (n - 1 - s) + b + a
    return out


@numba.njit(**_JIT)
def motion_clear(q1: NDArray, q2: NDArray, a: float, b: float, centers: NDArray, radii: NDArray, margin: float,
                 self_margin: float) -> bool:
    """Whether the straight joint-space motion ``q1 -> q2`` keeps its margins, by conservative advancement.

    Along the motion no body point moves farther than ``D = sum_s |q2_s - q1_s| R_s`` (each joint
    turns the points it moves about itself, by at most ``R_s`` per radian), and two links move
    apart or together by at most ``2 D``. States are checked from ``q1`` on, each needing the full
    margins, and the next one is taken ``(c - margin / 2) / D`` further (``c`` the clearance found,
    and likewise for the self distance), so every state in between keeps at least half of each
    margin; ``q2`` is checked too.
    """
    reach = 0.0
    lever = levers(q1.size, a, b)
    for s in range(q1.size):
        reach += abs(q2[s] - q1[s]) * lever[s]
    t = 0.0
    cap = 4.0 * max(margin, self_margin)  # larger clearances only lengthen steps we cap anyway
    while True:
        q = q1 + t * (q2 - q1)
        obstacle, itself = configuration_clearance(q, a, b, centers, radii, cap)
        if obstacle < margin or itself < self_margin:
            return False
        if t >= 1.0 or reach == 0.0:
            return True
        step = min((obstacle - 0.5 * margin) / reach, (itself - 0.5 * self_margin) / (2.0 * reach))
        t = min(1.0, t + max(step, 1e-9))
