"""numba kernels of the 3D lattice planner (:mod:`tenseg_sim.path.lattice`): clearances, edge checks, DP, A*.

Node clearances, exact edge checks, the monotone dynamic programme and the full-lattice A*.

Node ``L(l, i, j)`` (column ``l`` along ``u``, ``(i, j)`` across along ``v, w``) sits at
``p0 + l du u + (i - i0) dv v + (j - j0) dw w``; ``geo`` packs that frame and the workspace radius:
``[p0 (3), u (3), v (3), w (3), du, dv, dw, i0, j0, rmax]``. Obstacles are capsules, one row of ``caps`` each:
``[a (3), b (3), r, u_min, u_max]`` (a sphere has ``a == b``), ``r`` the inflated radius and ``[u_min, u_max]``
the capsule's extent along ``u`` from ``p0``. A node is free when it lies within ``rmax`` of the origin and its
clearance ``c`` (the distance to the nearest inflated capsule, ``min_k |x - seg_k| - r_k``) is positive. An edge is
clear when its segment keeps a distance ``> r_k`` from every capsule axis: certain without a distance computation
when ``c(s) + c(t) > |t - s|`` (the distance to a set is 1-Lipschitz, so every point of the segment is farther than
0 from the set), else the exact segment-segment distance decides.

More: the documentation's *End-effector path* page (``docs/path-planning.md``, *In 3D*).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

_JIT = {"cache": True, "nogil": True}
#: Squared length below which a capsule's axis is a point (a sphere) [m^2].
_POINT = 1e-24
#: Slack of the along-``u`` overlap test of a capsule with a column strip [m] (node rounding is far below).
_SLACK = 1e-9


@numba.njit(**_JIT)
def node(geo: NDArray, col: int, i: int, j: int) -> tuple[float, float, float]:
    """World position of node ``L(l, i, j)`` [m]."""
    a, b, c = col * geo[12], (i - geo[15]) * geo[13], (j - geo[16]) * geo[14]
    return (geo[0] + a * geo[3] + b * geo[6] + c * geo[9], geo[1] + a * geo[4] + b * geo[7] + c * geo[10],
            geo[2] + a * geo[5] + b * geo[8] + c * geo[11])


@numba.njit(**_JIT)
def _point_capsule(caps: NDArray, k: int, x: float, y: float, z: float) -> float:
    # Squared distance from (x, y, z) to the axis of capsule k.
    ex, ey, ez = caps[k, 3] - caps[k, 0], caps[k, 4] - caps[k, 1], caps[k, 5] - caps[k, 2]
    px, py, pz = x - caps[k, 0], y - caps[k, 1], z - caps[k, 2]
    ee = ex * ex + ey * ey + ez * ez
    s = min(max((px * ex + py * ey + pz * ez) / ee, 0.0), 1.0) if ee > _POINT else 0.0
    px, py, pz = px - s * ex, py - s * ey, pz - s * ez
    return px * px + py * py + pz * pz


@numba.njit(**_JIT)
def segment_capsule(caps: NDArray, k: int, p: tuple, q: tuple) -> float:
    """Squared distance between segment ``p q`` and the axis of capsule ``k`` [m^2].

    Ericson, *Real-Time Collision Detection*, 5.1.9: the closest points of two segments, clamped in turn.
    """
    d1x, d1y, d1z = q[0] - p[0], q[1] - p[1], q[2] - p[2]
    d2x, d2y, d2z = caps[k, 3] - caps[k, 0], caps[k, 4] - caps[k, 1], caps[k, 5] - caps[k, 2]
    rx, ry, rz = p[0] - caps[k, 0], p[1] - caps[k, 1], p[2] - caps[k, 2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    if e <= _POINT:  # a sphere: point to segment p q
        return _point_capsule_seg(p, d1x, d1y, d1z, a, caps[k, 0], caps[k, 1], caps[k, 2])
    c = d1x * rx + d1y * ry + d1z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    denom = a * e - b * b
    s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > 0.0 else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        t, s = 0.0, min(max(-c / a, 0.0), 1.0)
    elif t > 1.0:
        t, s = 1.0, min(max((b - c) / a, 0.0), 1.0)
    gx, gy, gz = rx + s * d1x - t * d2x, ry + s * d1y - t * d2y, rz + s * d1z - t * d2z
    return gx * gx + gy * gy + gz * gz


@numba.njit(**_JIT)
def _point_capsule_seg(p: tuple, dx: float, dy: float, dz: float, dd: float, x: float, y: float, z: float) -> float:
    # Squared distance from (x, y, z) to segment p + s d, s in [0, 1] (dd = |d|^2 > 0: lattice nodes are distinct).
    px, py, pz = x - p[0], y - p[1], z - p[2]
    s = min(max((px * dx + py * dy + pz * dz) / dd, 0.0), 1.0)
    px, py, pz = px - s * dx, py - s * dy, pz - s * dz
    return px * px + py * py + pz * pz


@numba.njit(**_JIT)
def active(caps: NDArray, u_lo: float, u_hi: float, out: NDArray) -> int:
    """Write into ``out`` the capsules whose ``u`` extent meets ``[u_lo, u_hi]`` [m]; return their number."""
    n = 0
    for k in range(caps.shape[0]):
        if caps[k, 7] <= u_hi + _SLACK and caps[k, 8] >= u_lo - _SLACK:
            out[n] = k
            n += 1
    return n


@numba.njit(**_JIT)
def clearance(geo: NDArray, caps: NDArray, act: NDArray, na: int, x: float, y: float, z: float) -> float:
    """Clearance of a point from the active capsules [m]: ``-1`` beyond ``rmax``, ``inf`` with none active."""
    if x * x + y * y + z * z > geo[17] * geo[17]:
        return -1.0
    c = np.inf
    for a in range(na):
        k = act[a]
        c = min(c, np.sqrt(_point_capsule(caps, k, x, y, z)) - caps[k, 6])
    return c


@numba.njit(**_JIT)
def clear(caps: NDArray, act: NDArray, na: int, p: tuple, q: tuple) -> bool:
    """Whether segment ``p q`` keeps a distance ``> r_k`` from the axis of every active capsule ``k``."""
    for a in range(na):
        k = act[a]
        if segment_capsule(caps, k, p, q) <= caps[k, 6] * caps[k, 6]:
            return False
    return True


@numba.njit(**_JIT)
def _column(geo: NDArray, caps: NDArray, act: NDArray, col: int, box: NDArray, out: NDArray) -> None:
    # Clearances of column l's nodes within its box, against the capsules that meet columns l - 1 to l + 1.
    na = active(caps, (col - 1) * geo[12], (col + 1) * geo[12], act)
    for i in range(box[0], box[1] + 1):
        for j in range(box[2], box[3] + 1):
            x, y, z = node(geo, col, i, j)
            out[i, j] = clearance(geo, caps, act, na, x, y, z)


@numba.njit(**_JIT)
def monotone(geo: NDArray, caps: NDArray, cols: int, nv: int, nw: int, reach: int, box: NDArray):
    """The monotone dynamic programme (paper eq. 8 in 3D) from the start node ``L(0, i0, j0)``.

    ``d_{l+1}(t) = min_s d_l(s) + |L_t - L_s|`` over the nodes ``s`` of column ``l`` with ``|i_t - i_s| <= reach``
    and ``|j_t - j_s| <= reach``, free ``s``, ``t`` and a clear edge; column ``l`` is limited to the nodes
    ``box[l] = [i_lo, i_hi, j_lo, j_hi]``.

    Returns:
        ``(d, back)``: the costs of the last column, shape (nv, nw) [m] (``inf``: unreachable), and the
        back-pointers ``i nw + j`` of each node's predecessor, shape (cols, nv, nw) (``-1``: none).
    """
    back = np.full((cols, nv, nw), -1, dtype=np.int32)
    d, dn = np.full((nv, nw), np.inf), np.full((nv, nw), np.inf)
    cs, ct = np.empty((nv, nw)), np.empty((nv, nw))
    act = np.empty(caps.shape[0], dtype=np.int64)
    w = np.empty((reach + 1, reach + 1))
    for a in range(reach + 1):
        for b in range(reach + 1):
            w[a, b] = np.sqrt(geo[12] ** 2 + (a * geo[13]) ** 2 + (b * geo[14]) ** 2)
    i0, j0 = int(geo[15]), int(geo[16])
    _column(geo, caps, act, 0, box[0], cs)
    if box[0, 0] <= i0 <= box[0, 1] and box[0, 2] <= j0 <= box[0, 3] and cs[i0, j0] > 0.0:
        d[i0, j0] = 0.0
    for col in range(cols - 1):
        _column(geo, caps, act, col + 1, box[col + 1], ct)
        na = active(caps, col * geo[12], (col + 1) * geo[12], act)
        _step(geo, caps, act, na, col, reach, box[col], box[col + 1], d, dn, cs, ct, w, back[col + 1])
        d, dn = dn, d
        cs, ct = ct, cs
    return d, back


@numba.njit(**_JIT)
def _step(geo, caps, act, na, col, reach, bs, bt, d, dn, cs, ct, w, back) -> None:
    # One column of the recursion: dn over column l + 1's box from d over column l's box (both inf outside).
    dn[:, :] = np.inf
    nw = d.shape[1]
    for a in range(bt[0], bt[1] + 1):
        for b in range(bt[2], bt[3] + 1):
            if ct[a, b] <= 0.0:
                continue
            q = node(geo, col + 1, a, b)
            best, arg = np.inf, -1
            for i in range(max(a - reach, bs[0]), min(a + reach, bs[1]) + 1):
                for j in range(max(b - reach, bs[2]), min(b + reach, bs[3]) + 1):
                    length = w[abs(a - i), abs(b - j)]
                    c = d[i, j] + length
                    if c < best and (cs[i, j] + ct[a, b] > length or clear(caps, act, na, node(geo, col, i, j), q)):
                        best, arg = c, i * nw + j
            dn[a, b] = best
            back[a, b] = arg


@numba.njit(**_JIT)
def backtrack(back: NDArray, i: int, j: int) -> NDArray:
    """Transverse indices ``(i, j)`` of every column on the path that ends at ``L(cols - 1, i, j)``, shape (cols, 2)."""
    cols, nw = back.shape[0], back.shape[2]
    path = np.empty((cols, 2), dtype=np.int64)
    path[-1] = i, j
    for col in range(cols - 1, 0, -1):
        s = back[col, path[col, 0], path[col, 1]]
        path[col - 1] = s // nw, s % nw
    return path


@numba.njit(**_JIT)
def _sift_up(heap: NDArray, pos: NDArray, key: NDArray, k: int) -> None:
    n = heap[k]
    while k > 0:
        parent = (k - 1) // 2
        if key[heap[parent]] <= key[n]:
            break
        heap[k] = heap[parent]
        pos[heap[k]] = k
        k = parent
    heap[k] = n
    pos[n] = k


@numba.njit(**_JIT)
def _pop(heap: NDArray, pos: NDArray, key: NDArray, size: int) -> int:
    # Remove and return the node of least key from a heap of `size` entries.
    top = heap[0]
    pos[top] = -1
    size -= 1
    if size == 0:
        return top
    n, k = heap[size], 0
    while True:
        child = 2 * k + 1
        if child >= size:
            break
        if child + 1 < size and key[heap[child + 1]] < key[heap[child]]:
            child += 1
        if key[heap[child]] >= key[n]:
            break
        heap[k] = heap[child]
        pos[heap[k]] = k
        k = child
    heap[k] = n
    pos[n] = k
    return top


@numba.njit(**_JIT)
def _node_clearance(geo: NDArray, caps: NDArray, act: NDArray, c: NDArray, m: int, nv: int, nw: int) -> float:
    # Clearance of node m (flat index (l nv + i) nw + j) against every capsule, computed once (NaN: not yet).
    if np.isnan(c[m]):
        x, y, z = node(geo, m // (nv * nw), (m // nw) % nv, m % nw)
        c[m] = clearance(geo, caps, act, caps.shape[0], x, y, z)
    return c[m]


@numba.njit(**_JIT)
def shortest(geo: NDArray, caps: NDArray, cols: int, nv: int, nw: int):
    """A* on the full lattice, 26-neighbourhood, from ``L(0, i0, j0)`` to ``L(cols - 1, i0, j0)``.

    Edges join nodes whose indices differ by at most 1 on each axis, both free, clear segment; cost the Euclidean
    length; heuristic the straight distance to the goal (consistent, so the result is Dijkstra's). A node's
    clearance is computed when the search first reaches it, so a search that finds the goal early touches
    few of a large lattice's nodes.

    Returns:
        ``(length, path)``: the shortest length [m] (``inf``: no path) and the flat node indices
        ``(l nv + i) nw + j`` from start to goal (empty without a path).
    """
    n_all = cols * nv * nw
    c = np.full(n_all, np.nan)
    act = np.arange(caps.shape[0])
    g = np.full(n_all, np.inf)
    key = np.full(n_all, np.inf)
    parent = np.full(n_all, -1, dtype=np.int64)
    done = np.zeros(n_all, dtype=np.bool_)
    heap = np.empty(n_all, dtype=np.int64)
    pos = np.full(n_all, -1, dtype=np.int64)
    i0, j0 = int(geo[15]), int(geo[16])
    start, goal = i0 * nw + j0, ((cols - 1) * nv + i0) * nw + j0
    gx, gy, gz = node(geo, cols - 1, i0, j0)
    _node_clearance(geo, caps, act, c, start, nv, nw)
    g[start], key[start], heap[0], pos[start], size = 0.0, 0.0, start, 0, 1
    while size > 0:
        n = _pop(heap, pos, key, size)
        size -= 1
        if n == goal:
            break
        done[n] = True
        col, i, j = n // (nv * nw), (n // nw) % nv, n % nw
        p = node(geo, col, i, j)
        for dl in range(-1, 2):
            for di in range(-1, 2):
                for dj in range(-1, 2):
                    a, b, e = col + dl, i + di, j + dj
                    if (dl == 0 and di == 0 and dj == 0) or not (0 <= a < cols and 0 <= b < nv and 0 <= e < nw):
                        continue
                    m = (a * nv + b) * nw + e
                    if done[m] or _node_clearance(geo, caps, act, c, m, nv, nw) <= 0.0:
                        continue
                    length = np.sqrt((dl * geo[12]) ** 2 + (di * geo[13]) ** 2 + (dj * geo[14]) ** 2)
                    if g[n] + length >= g[m]:
                        continue
                    q = node(geo, a, b, e)
                    if c[n] + c[m] <= length and not clear(caps, act, caps.shape[0], p, q):
                        continue
                    g[m], parent[m] = g[n] + length, n
                    key[m] = g[m] + np.sqrt((q[0] - gx) ** 2 + (q[1] - gy) ** 2 + (q[2] - gz) ** 2)
                    if pos[m] < 0:
                        heap[size] = m
                        size += 1
                        _sift_up(heap, pos, key, size - 1)
                    else:
                        _sift_up(heap, pos, key, pos[m])
    return g[goal], _chain(parent, start, goal, np.isfinite(g[goal]))


@numba.njit(**_JIT)
def _chain(parent: NDArray, start: int, goal: int, found: bool) -> NDArray:
    # Node indices from start to goal along the parent pointers.
    if not found:
        return np.empty(0, dtype=np.int64)
    k, n = 1, goal
    while n != start:
        n, k = parent[n], k + 1
    out = np.empty(k, dtype=np.int64)
    n = goal
    for t in range(k - 1, -1, -1):
        out[t], n = n, parent[n]
    return out
