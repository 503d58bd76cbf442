"""Planar geometry of the robot body and its distance to circular obstacles.

The body is the chain of rigid triangles. Segment ``k`` owns a lower triangle
(apex at joint ``k``, base ``b`` behind it along link ``k-1``) and an upper one
(apex at joint ``k``, base ``b`` ahead along link ``k``); consecutive segments
share a base, so each link between two joints is a rhombus. Every triangle
lies inside the disk of radius ``sqrt(a^2 + b^2)`` about its apex joint (the
farthest point is a base vertex), and so do both springs of the segment (the
disk is convex and holds both spring ends): the disks about the joint
centres cover the whole body, which is what the controller's rows rely on.

Documentation: *Conventions* (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def body_radius(a: float, b: float) -> float:
    """Radius of the disk about a joint centre that covers its triangles [m]."""
    return float(np.hypot(a, b))


def triangles(q: ArrayLike, a: float, b: float) -> NDArray:
    """Vertices of every triangle of the body.

    Args:
        q: Joint angles, shape (n,) [rad].
        a: Half base width [m].
        b: Triangle height [m].

    Returns:
        Shape (2n, 3, 2): for segment k, rows ``2k`` (lower) and ``2k+1``
        (upper), each ``(apex, left vertex, right vertex)`` [m].
    """
    q = np.asarray(q, dtype=float)
    theta = np.concatenate(([0.0], np.cumsum(q)))  # link k-1 and k angles
    n = q.size
    joints = np.empty((n, 2))
    joints[0] = (b, 0.0)
    u = np.stack((np.cos(theta), np.sin(theta)), axis=1)
    np.cumsum(2.0 * b * u[1:n], axis=0, out=joints[1:])
    joints[1:] += joints[0]
    perp = np.stack((-u[:, 1], u[:, 0]), axis=1)
    out = np.empty((n, 2, 3, 2))
    for side, link, sign in ((0, slice(0, n), -1.0), (1, slice(1, n + 1), 1.0)):
        centre = joints + sign * b * u[link]
        out[:, side, 0] = joints
        out[:, side, 1] = centre + a * perp[link]
        out[:, side, 2] = centre - a * perp[link]
    return out.reshape(2 * n, 3, 2)


def point_segment_distance(p: NDArray, s0: NDArray, s1: NDArray) -> NDArray:
    """Distance from points to line segments, broadcasting over leading axes [m]."""
    d = s1 - s0
    dd = np.einsum("...i,...i->...", d, d)
    t = np.einsum("...i,...i->...", p - s0, d) / np.where(dd > 0, dd, 1.0)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(p - (s0 + t[..., None] * d), axis=-1)


def triangle_distance(p: NDArray, tri: NDArray) -> NDArray:
    """Distance from points to filled triangles (0 inside), broadcasting.

    Args:
        p: Points, shape (..., 2) [m].
        tri: Triangles, shape (..., 3, 2) [m].

    Returns:
        Distances, shape (...) [m].
    """
    v0, v1, v2 = tri[..., 0, :], tri[..., 1, :], tri[..., 2, :]
    edges = np.stack(
        [point_segment_distance(p, s, e) for s, e in ((v0, v1), (v1, v2), (v2, v0))]
    )

    def cross(o: NDArray, e: NDArray) -> NDArray:
        return (e[..., 0] - o[..., 0]) * (p[..., 1] - o[..., 1]) - (e[..., 1] - o[..., 1]) * (
            p[..., 0] - o[..., 0]
        )

    c = np.stack((cross(v0, v1), cross(v1, v2), cross(v2, v0)))
    inside = np.all(c >= 0, axis=0) | np.all(c <= 0, axis=0)
    return np.where(inside, 0.0, edges.min(axis=0))


def body_clearance(
    q: ArrayLike, a: float, b: float, centers: ArrayLike, radii: ArrayLike
) -> NDArray:
    """Signed clearance between the body's triangles and each circle.

    Args:
        q: Joint angles, shape (n,) [rad].
        a: Half base width [m].
        b: Triangle height [m].
        centers: Circle centres, shape (m, 2) [m].
        radii: Circle radii, shape (m,) [m].

    Returns:
        Shape (m,): distance from circle j to the nearest triangle minus
        ``r_j`` [m]; zero or negative means touching or overlapping (a circle
        whose centre is inside a triangle reports ``-r_j``).
    """
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    tris = triangles(q, a, b)
    d = triangle_distance(centers[:, None, :], tris[None, :, :, :])
    return d.min(axis=1) - radii if centers.size else np.empty(0)


def segment_circle_clear(
    s0: NDArray, s1: NDArray, centers: NDArray, radii: NDArray
) -> NDArray:
    """Whether line segments stay strictly outside every circle.

    Args:
        s0: Segment starts, shape (..., 2) [m].
        s1: Segment ends, shape (..., 2) [m].
        centers: Circle centres, shape (m, 2) [m].
        radii: Circle radii, shape (m,) [m].

    Returns:
        Boolean array of shape (...).
    """
    if len(radii) == 0:
        return np.ones(np.broadcast_shapes(s0.shape, s1.shape)[:-1], dtype=bool)
    d = point_segment_distance(centers, s0[..., None, :], s1[..., None, :])
    return np.all(d > radii, axis=-1)
