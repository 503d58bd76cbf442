"""The distance rows of the spatial step QP from exact 3D distances, and their exact check, compiled with numba.

**Obstacle rows.** For triangle ``t`` (rigid with link ``l``, moved by joints ``1 .. l``) and
obstacle ``j``, with the exact gap ``d_tj``, the closest point ``r`` of the triangle and the unit
normal ``n_tj`` from the obstacle to the triangle
(:func:`tenseg_sim.robot.spatial_body.obstacle_distances`)::

    n_tj . J_r dq >= -gain (d_tj - margin)           (clear: a velocity damper; gain 1 the hard row)
    n_tj . J_r dq >= min(margin - d_tj, recovery)     (violated now: a bounded push-out)

``J_r[:, s] = a_s x (r - p_s)``, so ``n . J_r[:, s] = det(n, a_s, r - p_s)``. Rows are keyed
``t m + j`` and belong to joint ``l`` (the paper's step 3 picks one row per joint).

**Self rows.** For triangles ``t_i`` on link ``l_i`` and ``t_j`` on link ``l_j >= l_i + 2``
(``t_i < t_j``), with closest points ``r_i``, ``r_j`` of their hulls (GJK,
:func:`tenseg_sim.robot.gjk.distance`; the gap is the hull distance less twice the half
thickness, as :func:`~tenseg_sim.robot.spatial_body.self_distances` reports it) and
``n = (r_i - r_j) / |r_i - r_j|``, the gap's rate is ``n . (J_{r_i} - J_{r_j}) dq``: joints up to
``l_i`` move both points rigidly (their columns vanish), joints ``l_i + 1 .. l_j`` move ``r_j``
alone, so the row is ``sum_{s = l_i}^{l_j - 1} -det(n, a_s, r_j - p_s) dq_s >= ...`` with the
obstacle rows' right-hand side. Rows are keyed ``t_i T + t_j`` (``T = 2n``) and belong to joint
``l_j``. Touching hulls give no direction and no row (the exact check never lets them touch).

**Activation**, as the planar rows: a row with ``gain (d - margin) > sum_s |G_s| max(|lb_s|, |ub_s|)``
cannot become active for any step in the box and is left out (it never changes the solution).
The exact distance is computed only where a cheap lower bound, from bounding spheres of the
triangles (:func:`spheres`) and a bound of how far the box moves them (:func:`lever_reach`),
leaves the row possible: GJK for every pair costs milliseconds at 40 hinges.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.robot import gjk, spatial_body

_JIT = {"cache": True, "nogil": True}
HALF = spatial_body.HALF_THICKNESS


@numba.njit(**_JIT)
def _det(n: NDArray, a: NDArray, dx: float, dy: float, dz: float) -> float:
    """``n . (a x d)``: the rate along ``n`` of a point at ``d`` from a hinge of axis ``a``."""
    return (n[0] * (a[1] * dz - a[2] * dy) + n[1] * (a[2] * dx - a[0] * dz)
            + n[2] * (a[0] * dy - a[1] * dx))


@numba.njit(**_JIT)
def _norm(x: float, y: float, z: float) -> float:
    return np.sqrt(x * x + y * y + z * z)


@numba.njit(**_JIT)
def spheres(tris: NDArray) -> tuple[NDArray, NDArray]:
    """Bounding spheres of the swept triangles: centroids (T, 3) [m] and radii (T,) [m] (half thickness included)."""
    count = tris.shape[0]
    centres, rad = np.empty((count, 3)), np.zeros(count)
    for t in range(count):
        for i in range(3):
            centres[t, i] = (tris[t, 0, i] + tris[t, 1, i] + tris[t, 2, i]) / 3.0
        for v in range(3):
            rad[t] = max(rad[t], _norm(tris[t, v, 0] - centres[t, 0], tris[t, v, 1] - centres[t, 1],
                                       tris[t, v, 2] - centres[t, 2]))
        rad[t] += HALF
    return centres, rad


@numba.njit(**_JIT)
def obstacle_bounds(centres: NDArray, rad: NDArray, starts: NDArray, ends: NDArray, radii: NDArray) -> NDArray:
    """A lower bound of every triangle-capsule gap from the bounding spheres, shape (T, m) [m]."""
    count, m = centres.shape[0], radii.size
    out = np.empty((count, m))
    for j in range(m):
        ex, ey, ez = ends[j, 0] - starts[j, 0], ends[j, 1] - starts[j, 1], ends[j, 2] - starts[j, 2]
        ee = ex * ex + ey * ey + ez * ez
        for t in range(count):
            dx, dy, dz = centres[t, 0] - starts[j, 0], centres[t, 1] - starts[j, 1], centres[t, 2] - starts[j, 2]
            s = min(max((dx * ex + dy * ey + dz * ez) / ee, 0.0), 1.0) if ee > 0.0 else 0.0
            out[t, j] = _norm(dx - s * ex, dy - s * ey, dz - s * ez) - rad[t] - radii[j]
    return out


@numba.njit(**_JIT)
def lever_sums(box: NDArray) -> NDArray:
    """``[sum_{u < s} box_u, sum_{u < s} u box_u]``, ``s = 0 .. n``, shape (2, n + 1): for :func:`lever_reach`."""
    out = np.zeros((2, box.size + 1))
    for s in range(box.size):
        out[0, s + 1] = out[0, s] + box[s]
        out[1, s + 1] = out[1, s] + s * box[s]
    return out


@numba.njit(**_JIT)
def lever_reach(sums: NDArray, b: float, lo: int, hi: int, link: int) -> float:
    """``sum_{s = lo}^{hi - 1} (2b (link - s) + HALF) box_s`` [m]: how far joints ``lo + 1 .. hi`` move ``link``.

    Every point of link ``l`` (its triangles swept by the half thickness) lies within
    ``2b (l - s) + HALF`` of joint ``s + 1`` (the chain between them, then at most ``b`` from the
    link's base centre), and a turn ``dq_s`` moves it by at most that times ``|dq_s|``.
    """
    return (2.0 * b * link + HALF) * (sums[0, hi] - sums[0, lo]) - 2.0 * b * (sums[1, hi] - sums[1, lo])


@numba.njit(**_JIT)
def _rhs(gap: float, gain: float, recovery: float) -> float:
    """The right-hand side of a row of gap ``gap`` (distance minus margin) [m]."""
    return min(-gap if gap < 0.0 else -gain * gap, recovery)


@numba.njit(**_JIT)
def _obstacle(tris, starts, ends, radii, t, j):
    """Exact gap, closest triangle point and normal of triangle ``t`` and obstacle ``j``."""
    gaps, points, normals = spatial_body.obstacle_distances(tris[t:t + 1], starts[j:j + 1], ends[j:j + 1],
                                                            radii[j:j + 1])
    return gaps[0, 0], points[0, 0], normals[0, 0]


@numba.njit(**_JIT)
def obstacle_rows(params, tris, joints, axes, links, bounds, starts, ends, radii, sums, b, box, activation, G, h,
                  keys, groups):
    """Write the triangle-obstacle rows; ``params = [margin, recovery, gain]``; return the count."""
    margin, recovery, gain = params[0], params[1], params[2]
    count, m = bounds.shape[0], bounds.shape[1]
    k = 0
    for t in range(count):
        link = links[t]
        if link == 0:
            continue  # the base never moves
        for j in range(m):
            if activation and gain * (bounds[t, j] - margin) > lever_reach(sums, b, 0, link, link):
                continue  # the cheap test first: a fortiori inactive
            gap, r, nrm = _obstacle(tris, starts, ends, radii, t, j)
            gap -= margin
            reach = 0.0
            for s in range(link):
                g = _det(nrm, axes[s], r[0] - joints[s, 0], r[1] - joints[s, 1], r[2] - joints[s, 2])
                G[k, s] = g
                reach += abs(g) * box[s]
            if activation and gain * gap > reach or reach == 0.0:
                continue  # cannot become active within the box
            G[k, link:] = 0.0
            h[k] = _rhs(gap, gain, recovery)
            keys[k] = t * m + j
            groups[k] = link
            k += 1
    return k


@numba.njit(**_JIT)
def self_gap(tris, i, j):
    """Exact gap of triangles ``i`` and ``j`` [m] with the closest points of their hulls."""
    d, pa, pb = gjk.distance(tris[i], tris[j])
    return d - 2.0 * HALF, pa, pb


@numba.njit(**_JIT)
def _firsts(links: NDArray) -> NDArray:
    """Index of the first triangle of each link and the count, shape (links + 1,) (triangles in link order)."""
    out = np.zeros(links[-1] + 2, np.int64)
    for t in range(links.size):
        out[links[t] + 1] = t + 1
    return out


@numba.njit(**_JIT)
def link_spheres(centres: NDArray, rad: NDArray, firsts: NDArray) -> tuple[NDArray, NDArray]:
    """Spheres holding the bounding spheres of each link's triangles: centres (n + 1, 3), radii (n + 1,) [m]."""
    count = firsts.size - 1
    out, big = np.zeros((count, 3)), np.zeros(count)
    for li in range(count):
        lo, hi = firsts[li], firsts[li + 1]
        for t in range(lo, hi):
            out[li] += centres[t] / (hi - lo)
        for t in range(lo, hi):
            big[li] = max(big[li], _norm(centres[t, 0] - out[li, 0], centres[t, 1] - out[li, 1],
                                         centres[t, 2] - out[li, 2]) + rad[t])
    return out, big


@numba.njit(**_JIT)
def self_rows(params, tris, joints, axes, links, centres, rad, sums, b, box, activation, G, h, keys, groups):
    """Write the self rows (ascending keys); ``params`` as the obstacle rows'; return the count.

    The cheap test runs on the links' spheres first (:func:`link_spheres`), then on the triangles'.
    """
    margin, gain = params[0], params[2]
    count, firsts = links.size, _firsts(links)
    big_c, big_r = link_spheres(centres, rad, firsts)
    nl = firsts.size - 1
    room = np.empty(nl)
    k = 0
    for li in range(nl):
        for lj in range(li + 2, nl):
            room[lj] = margin + lever_reach(sums, b, li, lj, lj) / gain
            if activation and _apart(big_c, big_r, li, lj, room[lj]):
                room[lj] = -np.inf  # no pair of these links can have an active row
        for ti in range(firsts[li], firsts[li + 1]):
            for lj in range(li + 2, nl):
                if room[lj] == -np.inf:
                    continue
                for tj in range(firsts[lj], firsts[lj + 1]):
                    if activation and _apart(centres, rad, ti, tj, room[lj]):
                        continue  # the cheap test first: a fortiori inactive
                    if _self_row(params, tris, joints, axes, ti, tj, li, lj, box, activation, G[k], h[k:k + 1]):
                        keys[k], groups[k] = ti * count + tj, lj
                        k += 1
    return k


@numba.njit(**_JIT)
def _self_row(params, tris, joints, axes, ti, tj, li, lj, box, activation, g_row, h_out):
    """Write the row of triangles ``ti`` (link ``li``) and ``tj`` (link ``lj``) if it can become active."""
    margin, recovery, gain = params[0], params[1], params[2]
    gap, ri, rj = self_gap(tris, ti, tj)
    dist = gap + 2.0 * HALF
    if dist <= 0.0:
        return False  # touching: no direction
    nrm = (ri - rj) / dist
    gap -= margin
    reach = 0.0
    g_row[:] = 0.0
    for s in range(li, lj):
        g = -_det(nrm, axes[s], rj[0] - joints[s, 0], rj[1] - joints[s, 1], rj[2] - joints[s, 2])
        g_row[s] = g
        reach += abs(g) * box[s]
    if activation and gain * gap > reach or reach == 0.0:
        return False
    h_out[0] = _rhs(gap, gain, recovery)
    return True


@numba.njit(**_JIT)
def _apart(centres: NDArray, rad: NDArray, i: int, j: int, room: float) -> bool:
    """Whether the bounding spheres of triangles ``i`` and ``j`` are more than ``room`` apart (no square root)."""
    reach = rad[i] + rad[j] + room
    if reach <= 0.0:
        return True
    dx, dy, dz = centres[i, 0] - centres[j, 0], centres[i, 1] - centres[j, 1], centres[i, 2] - centres[j, 2]
    return dx * dx + dy * dy + dz * dz > reach * reach


@numba.njit(**_JIT)
def near(bounds, centres, rad, links, moved, b, cap, pairs):
    """Triangle-obstacle pairs (``pairs`` false) or triangle pairs whose gap ``moved`` could take below ``cap``.

    ``moved``: :func:`lever_sums` of the step (``|dq|`` as the box): the gap of a triangle of
    link ``l`` and an obstacle changes by at most ``lever_reach(moved, b, 0, l, l)``, that of triangles
    of links ``l_i < l_j`` by at most ``lever_reach(moved, b, l_i, l_j, l_j)`` (the joints before link
    ``l_i`` move both rigidly). Returns the pairs, shape (k, 2): ``(t, j)`` or ``(i, j)``.
    """
    count = links.size
    out = []
    if not pairs:
        for t in range(count):
            for j in range(bounds.shape[1]):
                if bounds[t, j] - lever_reach(moved, b, 0, links[t], links[t]) < cap:
                    out.append((t, j))
    else:
        firsts = _firsts(links)
        big_c, big_r = link_spheres(centres, rad, firsts)
        nl = firsts.size - 1
        for li in range(nl):
            for lj in range(li + 2, nl):
                room = cap + lever_reach(moved, b, li, lj, lj)
                if _apart(big_c, big_r, li, lj, room):
                    continue
                for i in range(firsts[li], firsts[li + 1]):
                    for j in range(firsts[lj], firsts[lj + 1]):
                        if not _apart(centres, rad, i, j, room):
                            out.append((i, j))
    result = np.empty((len(out), 2), np.int64)
    for k in range(len(out)):
        result[k, 0], result[k, 1] = out[k]
    return result


@numba.njit(**_JIT)
def short_gaps(now, new, starts, ends, radii, candidates, width, cap, pairs):
    """``(keys, deficits)`` of the candidates whose exact gap at ``new`` is below ``min(gap at now, cap)`` [m].

    ``candidates`` of :func:`near`; keys ``t m + j`` (``width = m``) or ``i T + j`` (``width = T``).
    """
    keys, short = np.empty(candidates.shape[0], np.int64), np.empty(candidates.shape[0])
    k = 0
    for c in range(candidates.shape[0]):
        i, j = candidates[c, 0], candidates[c, 1]
        after = self_gap(new, i, j)[0] if pairs else _obstacle(new, starts, ends, radii, i, j)[0]
        if after >= cap:
            continue
        floor = min(self_gap(now, i, j)[0] if pairs else _obstacle(now, starts, ends, radii, i, j)[0], cap)
        if after < floor:
            keys[k], short[k] = i * width + j, floor - after
            k += 1
    return keys[:k], short[:k]


@numba.njit(**_JIT)
def exact_check(kinds, caps, offsets, q_new, a, b, tris, joints, links, centres, spread, bounds, starts, ends, radii,
                dq):
    """``(slots, deficits)`` of every gap short at ``q_new = q + dq``: below ``min(gap at q, cap)`` [m].

    For each distance limit (``kinds``: 0 the obstacle rows, 1 the self rows; ``caps``: half its
    margin; ``offsets``: its slot offset) the pairs :func:`near` leaves get their exact gaps,
    at ``q_new`` (its triangles are computed only when some pair needs them) and at ``q``.
    """
    moved = lever_sums(np.abs(dq))
    found = []
    total = 0
    for i in range(kinds.size):
        candidates = near(bounds, centres, spread, links, moved, b, caps[i], kinds[i] == 1)
        found.append(candidates)
        total += candidates.shape[0]
    slots, short = np.empty(total, np.int64), np.empty(total)
    if total == 0:
        return slots, short
    new = spatial_body.triangles(q_new, a, b)
    k = 0
    for i in range(kinds.size):
        pairs = kinds[i] == 1
        keys, deficit = short_gaps(tris, new, starts, ends, radii, found[i], links.size if pairs else radii.size,
                                   caps[i], pairs)
        slots[k:k + keys.size] = offsets[i] + keys
        short[k:k + keys.size] = deficit
        k += keys.size
    return slots[:k], short[:k]
