"""Dynamic-programming kernels of the path planner (paper eqs. 6-8), compiled with numba.

All kernels solve the same problem on the nodes ``L(i, j)`` of a :class:`~tenseg_sim.path.grid.Grid`:
a node usable when free, an edge ``L(i, j) -> L(i', j+1)`` usable when its straight segment clears
every inflated circle (the paper checks nodes only), cost eq. (6)
``w(i' - i) = sqrt(dv^2 (i' - i)^2 + du^2)``. :func:`naive` is the plain recursion (8),
``O(cols rows^2)``, the reference. :func:`exact` returns the same optimum faster: ``w`` is convex,
so ``d_j(i) + w(i' - i)`` is a Monge matrix and all row minima follow by divide and conquer in
``O(rows log rows)``; where the minimising edge is invalid the kernel scans the valid sources,
pruned exactly by prefix and suffix minima. Both accept per-column row bounds ``lo, hi``
(coarse-to-fine and the exact planner's pruning use them).

More: the documentation's *End-effector path* page (``docs/path-planning.md``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

_JIT = {"cache": True, "nogil": True}
_INLINE = {**_JIT, "inline": "always"}


@numba.njit(**_INLINE)
def _node(geo: NDArray, i: int, j: int) -> tuple[float, float]:
    # geo = [p0x, p0y, ux, uy, vx, vy, du, dv, i0, max_radius]
    u = j * geo[6]
    v = (i - geo[8]) * geo[7]
    return geo[0] + u * geo[2] + v * geo[4], geo[1] + u * geo[3] + v * geo[5]


@numba.njit(**_JIT)
def _active(circ: NDArray, j: int, du: float, out: NDArray) -> int:
    # circ rows: [cx, cy, cu, r]; circles overlapping the strip [u_j, u_{j+1}] or column j
    n = 0
    ua, ub = j * du, (j + 1) * du
    for k in range(circ.shape[0]):
        if circ[k, 2] - circ[k, 3] <= ub and circ[k, 2] + circ[k, 3] >= ua:
            out[n] = k
            n += 1
    return n


@numba.njit(**_INLINE)
def _free(geo: NDArray, circ: NDArray, act: NDArray, na: int, i: int, j: int) -> bool:
    # The start node is exempt from the workspace radius: the robot is there.
    x, y = _node(geo, i, j)
    if x * x + y * y > geo[9] * geo[9] and not (j == 0 and i == geo[8]):
        return False
    for a in range(na):
        k = act[a]
        dx, dy = x - circ[k, 0], y - circ[k, 1]
        if dx * dx + dy * dy <= circ[k, 3] * circ[k, 3]:
            return False
    return True


@numba.njit(**_INLINE)
def _clear(geo: NDArray, circ: NDArray, act: NDArray, na: int, i: int, j: int, t: int) -> bool:
    x0, y0 = _node(geo, i, j)
    x1, y1 = _node(geo, t, j + 1)
    ex, ey = x1 - x0, y1 - y0
    ee = ex * ex + ey * ey
    for a in range(na):
        k = act[a]
        px, py = circ[k, 0] - x0, circ[k, 1] - y0
        s = (px * ex + py * ey) / ee if ee > 0 else 0.0
        s = min(max(s, 0.0), 1.0)
        qx, qy = px - s * ex, py - s * ey
        if qx * qx + qy * qy <= circ[k, 3] * circ[k, 3]:
            return False
    return True


@numba.njit(**_JIT)
def _start(geo: NDArray, circ: NDArray, rows: int, cols: int, lo: NDArray, hi: NDArray):
    w = np.sqrt((np.arange(rows) * geo[7]) ** 2 + geo[6] ** 2)
    back = np.empty((cols, np.max(hi - lo) + 1), dtype=np.int32)  # back[j, t - lo[j]]
    d = np.full(rows, np.inf)
    act = np.empty(circ.shape[0], dtype=np.int64)
    i0 = int(geo[8])
    na = _active(circ, 0, geo[6], act)
    if lo[0] <= i0 <= hi[0] and _free(geo, circ, act, na, i0, 0):
        d[i0] = 0.0
    return w, back, d, act


@numba.njit(**_JIT)
def backtrack(back: NDArray, lo: NDArray, goal_row: int) -> NDArray:
    """Row of each column on the optimal path ending at ``goal_row`` of the last column."""
    cols = back.shape[0]
    path = np.empty(cols, dtype=np.int64)
    path[-1] = goal_row
    for j in range(cols - 1, 0, -1):
        path[j - 1] = back[j, path[j] - lo[j]]
    return path


@numba.njit(**_JIT)
def naive(geo: NDArray, circ: NDArray, rows: int, cols: int, lo: NDArray, hi: NDArray):
    """Plain recursion (8). Returns ``(d_final, back)``: costs of the last column, back-pointers."""
    w, back, d, act = _start(geo, circ, rows, cols, lo, hi)
    for j in range(cols - 1):
        na = _active(circ, j, geo[6], act)
        t_lo = lo[j + 1]
        dn = np.full(rows, np.inf)
        for t in range(lo[j + 1], hi[j + 1] + 1):
            if not _free(geo, circ, act, na, t, j + 1):
                continue
            best, arg = np.inf, -1
            for i in range(lo[j], hi[j] + 1):
                c = d[i] + w[abs(t - i)]
                if c < best and _clear(geo, circ, act, na, i, j, t):
                    best, arg = c, i
            dn[t] = best
            back[j + 1, t - t_lo] = arg
        d = dn
    return d, back


@numba.njit(**_INLINE)
def _push(stack: NDArray, top: int, a: int, b: int, olo: int, ohi: int) -> int:
    stack[top, 0] = a
    stack[top, 1] = b
    stack[top, 2] = olo
    stack[top, 3] = ohi
    return top + 1


@numba.njit(**_JIT)
def _row_minima(
    d: NDArray, w: NDArray, t_lo: int, t_hi: int, s_lo: int, s_hi: int, opt: NDArray, stack: NDArray
) -> None:
    # Leftmost argmin of d[i] + w[|t - i|] over i in [s_lo, s_hi] for every t (Monge: monotone).
    top = _push(stack, 0, t_lo, t_hi, s_lo, s_hi)
    while top > 0:
        top -= 1
        a, b, olo, ohi = stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3]
        if a > b:
            continue
        m = (a + b) // 2
        best, arg = np.inf, olo
        for i in range(olo, ohi + 1):
            c = d[i] + w[abs(m - i)]
            if c < best:
                best, arg = c, i
        opt[m] = arg
        top = _push(stack, top, a, m - 1, olo, arg)
        top = _push(stack, top, m + 1, b, arg, ohi)


@numba.njit(**_JIT)
def exact(geo: NDArray, circ: NDArray, rows: int, cols: int, lo: NDArray, hi: NDArray):
    """Monge divide and conquer with exact fallback. Same result as :func:`naive`."""
    w, back, d, act = _start(geo, circ, rows, cols, lo, hi)
    opt = np.empty(rows, dtype=np.int64)
    pre = np.empty(rows)
    suf = np.empty(rows)
    dn = np.empty(rows)
    stack = np.empty((128, 4), dtype=np.int64)  # depth <= 2 log2(rows) + 2
    s_lo, s_hi = int(geo[8]), int(geo[8])
    for j in range(cols - 1):
        na = _active(circ, j, geo[6], act)
        t_lo, t_hi = lo[j + 1], hi[j + 1]
        _row_minima(d, w, t_lo, t_hi, s_lo, s_hi, opt, stack)
        pre[s_lo] = d[s_lo]
        for i in range(s_lo + 1, s_hi + 1):
            pre[i] = min(pre[i - 1], d[i])
        suf[s_hi] = d[s_hi]
        for i in range(s_hi - 1, s_lo - 1, -1):
            suf[i] = min(suf[i + 1], d[i])
        dn[t_lo : t_hi + 1] = np.inf  # rows outside [lo, hi] are never read
        for t in range(t_lo, t_hi + 1):
            i = opt[t]
            c = d[i] + w[abs(t - i)]
            if c == np.inf or not _free(geo, circ, act, na, t, j + 1):
                continue
            if na == 0 or _clear(geo, circ, act, na, i, j, t):
                dn[t] = c
                back[j + 1, t - t_lo] = i
                continue
            best, arg = np.inf, -1
            for i in range(max(t, s_lo), s_hi + 1):  # upward
                if suf[i] + w[i - t] >= best:
                    break
                c = d[i] + w[i - t]
                if c < best and _clear(geo, circ, act, na, i, j, t):
                    best, arg = c, i
            for i in range(min(t - 1, s_hi), s_lo - 1, -1):  # downward
                if pre[i] + w[t - i] >= best:
                    break
                c = d[i] + w[t - i]
                if c < best and _clear(geo, circ, act, na, i, j, t):
                    best, arg = c, i
            dn[t] = best
            back[j + 1, t - t_lo] = arg
        d, dn = dn, d
        s_lo, s_hi = t_lo, t_hi
    return d, back

