"""Distance between the convex hulls of two small point sets (GJK), compiled with numba.

The Gilbert-Johnson-Keerthi algorithm (E. G. Gilbert, D. W. Johnson, S. S. Keerthi, *A fast
procedure for computing the distance between complex objects in three-dimensional space*, IEEE
J. Robotics and Automation 4(2), 1988) walks a simplex of at most four points of the Minkowski
difference ``A - B`` towards the origin: each step finds the point ``v`` of the simplex closest to
the origin, keeps the vertices that support it and adds the support point ``w`` of ``A - B`` in the
direction ``-v``; it stops when ``|v|^2 - v . w``, which bounds the error, is below a relative
tolerance or the support point repeats. The closest point of a simplex is found by its Voronoi
regions (C. Ericson, *Real-Time Collision Detection*, 2005, sections 5.1.5 and 9.5); a degenerate
(flat) simplex falls back to its faces or edges, so collinear and coplanar inputs are exact too.
The barycentric weights of ``v`` on the simplex carry over to the witness points on ``A`` and ``B``.

Public API: :func:`distance` ``(A (na, 3), B (nb, 3)) -> (distance, point_on_A (3,),
point_on_B (3,))`` [m]; ``distance == 0`` when the hulls touch or overlap (the witness points are
then a common point of both hulls). Batch kernels call :func:`distance_into` with a
:func:`workspace`, which allocates nothing.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

_JIT = {"cache": True, "nogil": True}
#: Relative stopping tolerance on ``|v|^2 - v . w`` (the squared distance's error bound).
REL_TOL = 1e-12
#: Squared distance below which the hulls count as touching [m^2].
TOUCH = 1e-26
_ITERATIONS = 64


@numba.njit(**_JIT)
def _dot(W: NDArray, i: int, j: int) -> float:
    return W[i, 0] * W[j, 0] + W[i, 1] * W[j, 1] + W[i, 2] * W[j, 2]


@numba.njit(**_JIT)
def _segment(W: NDArray, i: int, j: int) -> tuple[float, float, float]:
    """Weights on ``W_i, W_j`` of the segment's point closest to the origin, and its squared norm."""
    ii, ij, jj = _dot(W, i, i), _dot(W, i, j), _dot(W, j, j)
    ee = ii - 2.0 * ij + jj
    t = min(max((ii - ij) / ee, 0.0), 1.0) if ee > 0.0 else 0.0
    return 1.0 - t, t, max((1.0 - t) ** 2 * ii + 2.0 * t * (1.0 - t) * ij + t * t * jj, 0.0)


@numba.njit(**_JIT)
def _edges(W: NDArray, i: int, j: int, k: int) -> tuple[float, float, float, float]:
    """The best of a degenerate triangle's three edges (weights on ``W_i, W_j, W_k``, squared norm)."""
    u1, u2, du = _segment(W, i, j)
    v1, v2, dv = _segment(W, i, k)
    w1, w2, dw = _segment(W, j, k)
    if du <= dv and du <= dw:
        return u1, u2, 0.0, du
    if dv <= dw:
        return v1, 0.0, v2, dv
    return 0.0, w1, w2, dw


@numba.njit(**_JIT)
def _triangle(W: NDArray, i: int, j: int, k: int) -> tuple[float, float, float, float]:
    """Weights on ``W_i, W_j, W_k`` of the triangle's point closest to the origin and its squared norm.

    Ericson's ``ClosestPtPointTriangle`` with the query point at the origin, in scalars; a
    degenerate (collinear) triangle takes the best of its three edges.
    """
    ax, ay, az, bx, by, bz = W[i, 0], W[i, 1], W[i, 2], W[j, 0], W[j, 1], W[j, 2]
    cx, cy, cz = W[k, 0], W[k, 1], W[k, 2]
    ux, uy, uz, vx, vy, vz = bx - ax, by - ay, bz - az, cx - ax, cy - ay, cz - az  # ab, ac
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    uu, vv = ux * ux + uy * uy + uz * uz, vx * vx + vy * vy + vz * vz
    if nx * nx + ny * ny + nz * nz <= 1e-20 * uu * vv or uu == 0.0 or vv == 0.0:
        return _edges(W, i, j, k)
    d1, d2 = -(ux * ax + uy * ay + uz * az), -(vx * ax + vy * ay + vz * az)
    if d1 <= 0.0 and d2 <= 0.0:
        return 1.0, 0.0, 0.0, ax * ax + ay * ay + az * az
    d3, d4 = -(ux * bx + uy * by + uz * bz), -(vx * bx + vy * by + vz * bz)
    if d3 >= 0.0 and d4 <= d3:
        return 0.0, 1.0, 0.0, bx * bx + by * by + bz * bz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return 1.0 - t, t, 0.0, (ax + t * ux) ** 2 + (ay + t * uy) ** 2 + (az + t * uz) ** 2
    d5, d6 = -(ux * cx + uy * cy + uz * cz), -(vx * cx + vy * cy + vz * cz)
    if d6 >= 0.0 and d5 <= d6:
        return 0.0, 0.0, 1.0, cx * cx + cy * cy + cz * cz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return 1.0 - t, 0.0, t, (ax + t * vx) ** 2 + (ay + t * vy) ** 2 + (az + t * vz) ** 2
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return 0.0, 1.0 - t, t, (bx + t * (cx - bx)) ** 2 + (by + t * (cy - by)) ** 2 + (bz + t * (cz - bz)) ** 2
    den = 1.0 / (va + vb + vc)
    s, t = vb * den, vc * den
    px, py, pz = ax + s * ux + t * vx, ay + s * uy + t * vy, az + s * uz + t * vz
    return 1.0 - s - t, s, t, px * px + py * py + pz * pz


@numba.njit(**_JIT)
def _det(W: NDArray, i: int, j: int, k: int, o: int) -> float:
    """``det[W_i - W_o, W_j - W_o, W_k - W_o]``; ``o = -1``: ``det[W_i, W_j, W_k]``."""
    ox, oy, oz = (W[o, 0], W[o, 1], W[o, 2]) if o >= 0 else (0.0, 0.0, 0.0)
    ax, ay, az = W[i, 0] - ox, W[i, 1] - oy, W[i, 2] - oz
    bx, by, bz = W[j, 0] - ox, W[j, 1] - oy, W[j, 2] - oz
    cx, cy, cz = W[k, 0] - ox, W[k, 1] - oy, W[k, 2] - oz
    return ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)


@numba.njit(**_JIT)
def _tetrahedron(W: NDArray, lam: NDArray) -> float:
    """Weights of the tetrahedron ``W_0..W_3``'s point closest to the origin; returns its squared norm.

    Inside (the hulls overlap): the barycentric coordinates of the origin, norm 0. Outside: the best
    face whose opposite vertex has a negative coordinate (every face if the tetrahedron is flat).
    """
    vol = _det(W, 1, 2, 3, 0)
    edges = 1.0
    for r in range(1, 4):  # |W_r - W_0|^2
        edges *= _dot(W, r, r) - 2.0 * _dot(W, 0, r) + _dot(W, 0, 0)
    flat = abs(vol) <= 1e-10 * np.sqrt(max(edges, 0.0))
    bary = (-1.0, -1.0, -1.0, -1.0)
    if not flat:  # the origin's barycentric coordinates: sub-volumes with the origin for a vertex
        bary = (_det(W, 1, 2, 3, -1) / vol, -_det(W, 0, 2, 3, -1) / vol, _det(W, 0, 1, 3, -1) / vol,
                -_det(W, 0, 1, 2, -1) / vol)
        if min(bary) >= 0.0:
            lam[0], lam[1], lam[2], lam[3] = bary
            return 0.0
    best = np.inf
    for drop in range(4):
        if bary[drop] >= 0.0:
            continue
        f0, f1, f2 = 1 if drop == 0 else 0, 2 if drop <= 1 else 1, 3 if drop <= 2 else 2
        l0, l1, l2, d = _triangle(W, f0, f1, f2)
        if d < best:
            best = d
            lam[drop], lam[f0], lam[f1], lam[f2] = 0.0, l0, l1, l2
    return best


@numba.njit(**_JIT)
def _closest(W: NDArray, s: int, lam: NDArray) -> float:
    """Weights ``lam[:s]`` of the simplex ``W[:s]``'s point closest to the origin; returns its squared norm."""
    if s == 1:
        lam[0] = 1.0
        return _dot(W, 0, 0)
    if s == 2:
        lam[0], lam[1], d = _segment(W, 0, 1)
        return d
    if s == 3:
        lam[0], lam[1], lam[2], d = _triangle(W, 0, 1, 2)
        return d
    return _tetrahedron(W, lam)


@numba.njit(**_JIT)
def _support(P: NDArray, x: float, y: float, z: float) -> int:
    best, arg = -np.inf, 0
    for r in range(P.shape[0]):
        h = P[r, 0] * x + P[r, 1] * y + P[r, 2] * z
        if h > best:
            best, arg = h, r
    return arg


@numba.njit(**_JIT)
def workspace() -> tuple[NDArray, NDArray, NDArray]:
    """Buffers of :func:`distance_into`: simplex points (4, 3), their vertex indices in A and B (4, 2), weights (4,)."""
    return np.empty((4, 3)), np.zeros((4, 2), np.int64), np.zeros(4)


@numba.njit(**_JIT)
def distance_into(A: NDArray, B: NDArray, work: tuple[NDArray, NDArray, NDArray], pa: NDArray, pb: NDArray) -> float:
    """:func:`distance` writing the witness points into ``pa`` and ``pb`` (3,), with the buffers ``work``."""
    W, idx, lam = work
    for c in range(3):
        W[0, c] = A[0, c] - B[0, c]
    idx[0, 0], idx[0, 1] = 0, 0
    s, vv = 1, 0.0
    for _ in range(_ITERATIONS):
        vv = _closest(W, s, lam)
        keep = 0
        for r in range(s):  # drop the vertices that do not support v
            if lam[r] > 0.0:
                W[keep, 0], W[keep, 1], W[keep, 2] = W[r, 0], W[r, 1], W[r, 2]
                idx[keep, 0], idx[keep, 1], lam[keep] = idx[r, 0], idx[r, 1], lam[r]
                keep += 1
        s = keep
        if s == 4 or vv <= TOUCH:
            vv = 0.0
            break
        vx = vy = vz = 0.0
        for r in range(s):
            vx, vy, vz = vx + lam[r] * W[r, 0], vy + lam[r] * W[r, 1], vz + lam[r] * W[r, 2]
        i, j = _support(A, -vx, -vy, -vz), _support(B, vx, vy, vz)
        repeated = False
        for r in range(s):
            repeated |= idx[r, 0] == i and idx[r, 1] == j
        vw = vx * (A[i, 0] - B[j, 0]) + vy * (A[i, 1] - B[j, 1]) + vz * (A[i, 2] - B[j, 2])
        if repeated or vv - vw <= REL_TOL * vv:
            break
        for c in range(3):
            W[s, c] = A[i, c] - B[j, c]
        idx[s, 0], idx[s, 1] = i, j
        s += 1
    for c in range(3):
        pa[c] = pb[c] = 0.0
        for r in range(s):
            pa[c] += lam[r] * A[idx[r, 0], c]
            pb[c] += lam[r] * B[idx[r, 1], c]
    return np.sqrt(vv)


@numba.njit(**_JIT)
def distance(A: NDArray, B: NDArray) -> tuple[float, NDArray, NDArray]:
    """Distance between the convex hulls of ``A`` (na, 3) and ``B`` (nb, 3) and a witness point on each.

    Returns:
        ``(distance [m], point_on_A (3,), point_on_B (3,))``; ``distance`` is 0 when the hulls touch
        or overlap.
    """
    pa, pb = np.empty(3), np.empty(3)
    d = distance_into(A, B, workspace(), pa, pb)
    return d, pa, pb
