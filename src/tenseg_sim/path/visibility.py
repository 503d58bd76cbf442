"""Exact shortest end-effector path among circles: the tangent-visibility graph.

The free space is the workspace disk less the inflated circles of
:func:`tenseg_sim.path.grid.inflated_circles`. A shortest path in it is made of segments tangent to
the circles joined by arcs along them, so :func:`shortest_path` builds a graph whose nodes are the
start, the goal and every tangent point, and whose edges are the clear tangent segments and the
arcs between consecutive tangent points of a circle that enter no other circle and stay in the
workspace; Dijkstra (``scipy.sparse.csgraph``) gives the exact shortest path as a :class:`Route`,
not only among monotone paths (about 2 ms for 15 obstacles). Arcs become vertices of a
circumscribed polygon, so the polyline never cuts a circle; they lie at most
:data:`ARC_TOLERANCE` from the arc.

More: the documentation's *End-effector path* page (``docs/path-planning.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.csgraph import connected_components, dijkstra

from tenseg_sim.errors import PlanningError
from tenseg_sim.path.grid import Circles, blocked_by_obstacle, why_blocked
from tenseg_sim.robot.geometry import point_segment_distance

#: Largest distance between an arc and the polyline that replaces it [m].
ARC_TOLERANCE = 1e-4
#: A segment or arc may graze a circle (or the workspace edge) by this much [m].
TOLERANCE = 1e-10
#: Smallest bulge of an arc's polygon, so that an arc grazing another circle needs no more
#: than a few thousand vertices [m].
MIN_BULGE = 1e-8


@dataclass(frozen=True)
class Route:
    """A shortest path of the visibility graph.

    Attributes:
        waypoints: Polyline from the start to the goal, arcs replaced by circumscribed
            polygons, shape (k, 2) [m].
        length: Exact length of its tangent segments and arcs [m] (the polyline is a
            little longer).
        nodes: Number of nodes of the graph searched.
        edges: Number of its (directed) edges.
    """

    waypoints: NDArray
    length: float
    nodes: int
    edges: int


@dataclass(frozen=True)
class _Segments:
    """Candidate tangent segments ``a -> b``; ``circle`` is -1 for the start (node 0) and the goal (node 1)."""

    a: NDArray
    b: NDArray
    circle_a: NDArray
    circle_b: NDArray
    point_a: NDArray  # node id of a start/goal end, else -1
    point_b: NDArray


def shortest_path(start: NDArray, goal: NDArray, circles: Circles, max_radius: float) -> Route:
    """The exact shortest path from ``start`` to ``goal`` outside every circle and within ``max_radius``.

    Args:
        start: Start end effector ``p0`` [m], inside the workspace disk and outside every circle.
        goal: Goal ``pg`` [m].
        circles: Inflated obstacles and base (:func:`tenseg_sim.path.grid.inflated_circles`).
        max_radius: Radius ``R`` of the workspace disk about the origin [m].

    Returns:
        The :class:`Route`.

    Raises:
        PlanningError: The start or the goal is blocked (says by what), or no path exists
            (says which obstacles enclose the goal or the start, or cut them apart).
    """
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    for name, point in (("start", start), ("goal", goal)):
        if blocked_by_obstacle(point, circles) or np.linalg.norm(point) > max_radius:
            raise PlanningError(f"{name} end effector {np.round(point, 4).tolist()} is blocked: "
                                f"{why_blocked(point, circles, max_radius)}")
    route = _solve(start, goal, circles.centers, circles.radii, max_radius)
    if route is None:
        raise PlanningError(_diagnose(start, goal, circles, max_radius))
    return route


@dataclass(frozen=True)
class _Arcs:
    """Free counter-clockwise arcs ``frm -> to`` between consecutive nodes of a circle.

    Attributes:
        frm: Node where each arc starts.
        to: Node where it ends.
        length: ``r dtheta`` [m].
        sweep: ``dtheta`` [rad], in [0, 2 pi).
        clearance: How far the arc stays from every other circle and from the workspace edge [m].
    """

    frm: NDArray
    to: NDArray
    length: NDArray
    sweep: NDArray
    clearance: NDArray


@dataclass(frozen=True)
class _Graph:
    """Nodes (``xy``, ``circle`` -1 for a point) and directed edges (``arc`` -1 for a segment, ``turn`` +-1)."""

    xy: NDArray
    circle: NDArray
    src: NDArray
    dst: NDArray
    weight: NDArray
    arc: NDArray
    turn: NDArray
    arcs: _Arcs


def _solve(start: NDArray, goal: NDArray, centers: NDArray, radii: NDArray, max_radius: float) -> Route | None:
    g = _build(start, goal, centers, radii, max_radius)
    n = len(g.xy)
    key = g.src * n + g.dst
    keep = np.lexsort((g.weight, key))  # of parallel edges (two arcs can join two nodes) keep the shortest
    keep = keep[np.r_[True, key[keep][1:] != key[keep][:-1]]]  # sorted by (src, dst)
    graph = sp.csr_matrix((g.weight[keep], g.dst[keep], np.searchsorted(g.src[keep], np.arange(n + 1))), (n, n))
    dist, pred = dijkstra(graph, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None
    nodes = [1]
    while nodes[-1] != 0:
        nodes.append(int(pred[nodes[-1]]))
    nodes = np.array(nodes[::-1])
    edge = keep[np.searchsorted(key[keep], nodes[:-1] * n + nodes[1:])]
    return Route(_polyline(g, nodes, edge, centers, radii), float(dist[1]), n, int(keep.size))


def _build(start: NDArray, goal: NDArray, centers: NDArray, radii: NDArray, max_radius: float) -> _Graph:
    """The graph of the clear tangent segments and the free arcs between their ends."""
    seg = _candidates(np.stack((start, goal)), centers, radii)
    ok = _clear(seg.a, seg.b, centers, radii)
    ok &= np.maximum(np.linalg.norm(seg.a, axis=1), np.linalg.norm(seg.b, axis=1)) <= max_radius + TOLERANCE
    seg = _Segments(*(x[ok] for x in (seg.a, seg.b, seg.circle_a, seg.circle_b, seg.point_a, seg.point_b)))
    k = len(seg.a)
    # node ids: 0 start, 1 goal, then 2 + t for the a end and 2 + k + t for the b end of segment t
    node_a = np.where(seg.point_a >= 0, seg.point_a, 2 + np.arange(k))
    node_b = np.where(seg.point_b >= 0, seg.point_b, 2 + k + np.arange(k))
    xy = np.vstack((start, goal, seg.a, seg.b))
    circle = np.concatenate(([-1, -1], seg.circle_a, seg.circle_b))
    arcs = _arcs(xy, circle, centers, radii, max_radius)
    length, na = np.linalg.norm(seg.b - seg.a, axis=1), len(arcs.frm)
    return _Graph(
        xy, circle,
        src=np.concatenate((node_a, node_b, arcs.frm, arcs.to)),
        dst=np.concatenate((node_b, node_a, arcs.to, arcs.frm)),
        weight=np.concatenate((length, length, arcs.length, arcs.length)),
        arc=np.concatenate((np.full(2 * k, -1), np.arange(na), np.arange(na))),
        turn=np.concatenate((np.zeros(2 * k), np.ones(na), -np.ones(na))),  # +1 counter-clockwise, -1 clockwise
        arcs=arcs,
    )


def _polyline(g: _Graph, nodes: NDArray, edge: NDArray, centers: NDArray, radii: NDArray) -> NDArray:
    """Vertices of the path through ``nodes`` along ``edge``: segment ends, and a polygon along each arc."""
    out = [g.xy[nodes[:1]]]
    for v, a, t in zip(nodes[1:], g.arc[edge], g.turn[edge], strict=True):
        if a >= 0 and g.arcs.sweep[a] > 0:
            u = g.arcs.frm[a] if t > 0 else g.arcs.to[a]
            c = g.circle[u]
            out.append(_arc_vertices(g.xy[u], centers[c], radii[c], t * g.arcs.sweep[a], g.arcs.clearance[a]))
        out.append(g.xy[v][None])
    return np.vstack(out)


def _candidates(points: NDArray, centers: NDArray, radii: NDArray) -> _Segments:
    """Every tangent segment: start-goal, point-circle tangents and the four bitangents of each pair."""
    m = len(radii)
    # point -> circle tangents: the two points at angles alpha +- beta on circle i
    pi, ci = np.repeat(np.arange(2), m), np.tile(np.arange(m), 2)
    rel = points[pi] - centers[ci]
    beta = np.arccos(np.clip(radii[ci] / np.linalg.norm(rel, axis=1), -1.0, 1.0))
    alpha = np.arctan2(rel[:, 1], rel[:, 0])
    ang = np.concatenate((alpha + beta, alpha - beta))
    cc = np.concatenate((ci, ci))
    tangent = centers[cc] + radii[cc, None] * _unit(ang)
    pp = np.concatenate((pi, pi))
    # bitangents of circles i < j: normal n at phi +- gamma; outer ends +r_j n, inner ends -r_j n
    i, j = np.triu_indices(m, 1)
    v = centers[j] - centers[i]
    d = np.linalg.norm(v, axis=1)
    phi = np.arctan2(v[:, 1], v[:, 0])
    a_parts, b_parts, ia, jb = [], [], [], []
    for sign_j in (1.0, -1.0):  # outer, inner
        cos_g = (radii[i] - sign_j * radii[j]) / np.where(d > 0, d, 1.0)
        ok = (np.abs(cos_g) <= 1.0) & (d > 0)
        gamma = np.arccos(np.clip(cos_g[ok], -1.0, 1.0))
        for turn in (1.0, -1.0):
            n = _unit(phi[ok] + turn * gamma)
            a_parts.append(centers[i[ok]] + radii[i[ok], None] * n)
            b_parts.append(centers[j[ok]] + sign_j * radii[j[ok], None] * n)
            ia.append(i[ok])
            jb.append(j[ok])
    none = np.full(len(pp), -1)
    nb = sum(len(x) for x in ia)
    return _Segments(
        a=np.vstack([points[:1], points[pp], *a_parts]),
        b=np.vstack([points[1:], tangent, *b_parts]),
        circle_a=np.concatenate(([-1], none, *ia)),
        circle_b=np.concatenate(([-1], cc, *jb)),
        point_a=np.concatenate(([0], pp, np.full(nb, -1))),
        point_b=np.concatenate(([1], none, np.full(nb, -1))),
    )


def _unit(angle: NDArray) -> NDArray:
    return np.stack((np.cos(angle), np.sin(angle)), axis=-1)


def _clear(a: NDArray, b: NDArray, centers: NDArray, radii: NDArray) -> NDArray:
    """Whether each segment ``a -> b`` stays outside every circle (grazing by :data:`TOLERANCE` allowed)."""
    d = point_segment_distance(centers[None], a[:, None], b[:, None])
    return np.all(d >= radii - TOLERANCE, axis=1)


def _arcs(xy: NDArray, circle: NDArray, centers: NDArray, radii: NDArray, max_radius: float) -> _Arcs:
    """The free arcs between consecutive nodes of each circle (a circle with one node has none)."""
    on = np.flatnonzero(circle >= 0)
    if on.size == 0:
        return _Arcs(*(np.empty(0, dtype) for dtype in (int, int, float, float, float)))
    ci = circle[on]
    rel = xy[on] - centers[ci]
    theta = np.mod(np.arctan2(rel[:, 1], rel[:, 0]), 2 * np.pi)
    order = np.lexsort((theta, ci))
    on, ci, theta = on[order], ci[order], theta[order]
    first = np.flatnonzero(np.r_[True, ci[1:] != ci[:-1]])
    size = np.diff(np.r_[first, len(ci)])
    nxt = np.arange(len(ci)) + 1
    last = first + size - 1
    nxt[last] = first  # the last node of a circle wraps round to its first
    sweep = np.mod(theta[nxt] - theta, 2 * np.pi)
    sweep[last] = theta[first] + 2 * np.pi - theta[last]
    keep = np.repeat(size, size) > 1
    frm, to, ci, theta, sweep = on[keep], on[nxt][keep], ci[keep], theta[keep], sweep[keep]
    clearance = np.minimum(_arc_clearance(xy[frm], xy[to], ci, theta, sweep, centers, radii),
                           max_radius - _arc_reach(xy[frm], xy[to], ci, theta, sweep, centers, radii))
    ok = clearance >= -TOLERANCE
    return _Arcs(frm[ok], to[ok], radii[ci[ok]] * sweep[ok], sweep[ok], clearance[ok])


def _within(angle: NDArray, theta: NDArray, sweep: NDArray) -> NDArray:
    """Whether ``angle`` lies on the counter-clockwise arc from ``theta`` over ``sweep``."""
    return np.mod(angle - theta, 2 * np.pi) <= sweep


def _arc_clearance(p: NDArray, q: NDArray, ci: NDArray, theta: NDArray, sweep: NDArray, centers: NDArray,
                   radii: NDArray) -> NDArray:
    """Smallest distance from each arc to another circle, less its radius [m] (negative: it enters it)."""
    rel = centers[None, :] - centers[ci, None]  # (arcs, circles)
    d = np.linalg.norm(rel, axis=2)
    near = np.abs(d - radii[ci, None])  # the point of the full circle nearest to centre j
    ends = np.minimum(np.linalg.norm(p[:, None] - centers[None], axis=2),
                      np.linalg.norm(q[:, None] - centers[None], axis=2))
    closest = np.where(_within(np.arctan2(rel[..., 1], rel[..., 0]), theta[:, None], sweep[:, None]), near, ends)
    gap = closest - radii[None]
    gap[np.arange(len(ci)), ci] = np.inf
    return gap.min(axis=1, initial=np.inf)


def _arc_reach(p: NDArray, q: NDArray, ci: NDArray, theta: NDArray, sweep: NDArray, centers: NDArray,
               radii: NDArray) -> NDArray:
    """Largest distance of each arc from the origin [m]."""
    c = centers[ci]
    far = _within(np.arctan2(c[:, 1], c[:, 0]), theta, sweep)
    ends = np.maximum(np.linalg.norm(p, axis=1), np.linalg.norm(q, axis=1))
    return np.where(far, np.linalg.norm(c, axis=1) + radii[ci], ends)


def _arc_vertices(p: NDArray, center: NDArray, r: float, sweep: float, clearance: float) -> NDArray:
    """Vertices, outside the circle, of a polygon whose sides touch the arc from ``p`` over ``sweep`` [rad].

    Sides of angle ``delta`` touch the circle at their midpoints; the vertices lie at radius
    ``r / cos(delta / 2)``, at most ``bulge = min(ARC_TOLERANCE, clearance / 2)`` beyond the arc.
    """
    bulge = max(min(ARC_TOLERANCE, 0.5 * clearance), MIN_BULGE)
    k = int(np.ceil(abs(sweep) / (2.0 * np.arccos(r / (r + bulge)))))
    delta = sweep / k
    rel = p - center
    angles = np.arctan2(rel[1], rel[0]) + delta * (np.arange(k) + 0.5)
    return center + (r / np.cos(0.5 * delta)) * _unit(angles)


def _diagnose(start: NDArray, goal: NDArray, circles: Circles, max_radius: float) -> str:
    """Which overlapping inflated circles (with the workspace edge, if they touch it) cut the goal off."""
    c, r = circles.centers, circles.radii
    m = len(r)
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    touch = np.zeros((m + 1, m + 1), dtype=bool)  # node m: the workspace edge
    touch[:m, :m] = d < r[:, None] + r[None]
    touch[:m, m] = touch[m, :m] = np.linalg.norm(c, axis=1) + r > max_radius
    _, label = connected_components(sp.csr_matrix(touch), directed=False)
    for comp in np.unique(label):
        members = np.flatnonzero(label[:m] == comp)
        edge = bool(label[m] == comp)
        if members.size == 0 or _solve(start, goal, c[members], r[members], max_radius if edge else np.inf) is not None:
            continue
        names = ", ".join(circles.labels[k] for k in members)
        if edge:
            return (f"no collision-free path: the goal {_fmt(goal)} is cut off from the start end effector "
                    f"{_fmt(start)} by the inflated circles of {names} together with the workspace edge "
                    f"(|p| <= {max_radius:.4g} m); move the goal or an obstacle, or lower planner.margin")
        far = np.array([np.linalg.norm(c[members], axis=1).max() + r[members].max() + 1.0, 0.0])
        inside = [f"the {name} {_fmt(p)}" for name, p in (("goal", goal), ("start end effector", start))
                  if _solve(p, far, c[members], r[members], np.inf) is None]
        return (f"no collision-free path: {' and '.join(inside) or 'the goal'} is enclosed by the overlapping "
                f"inflated circles of {names}; move the goal or an obstacle, or lower planner.margin")
    return (f"no collision-free path from {_fmt(start)} to {_fmt(goal)} among {m} inflated circles "
            f"within |p| <= {max_radius:.4g} m")


def _fmt(p: NDArray) -> str:
    return str(np.round(p, 4).tolist())


__all__ = ["ARC_TOLERANCE", "Route", "shortest_path"]
