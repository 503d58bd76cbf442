"""The 3D lattice planner against independent references: scipy's Dijkstra on the same graphs, dense sampling."""

import dataclasses
import itertools

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from tenseg_sim.errors import PlanningError, ScenarioError
from tenseg_sim.path import lattice
from tenseg_sim.path import lattice_kernels as kernels

MARGIN = 0.01


def point_segment(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from points x (..., 3) to segments a b (..., 3) (a == b: a point)."""
    e = b - a
    ee = np.sum(e * e, axis=-1)
    t = np.clip(np.sum((x - a) * e, axis=-1) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
    return np.linalg.norm(x - a - t[..., None] * e, axis=-1)


def segment_segment(p: np.ndarray, q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances between segments p q (n, 3) and the segment a b (3,): the least of the interior stationary point
    (where it lies in the unit square) and the four endpoint-to-segment distances; no clamping sequence."""
    n = len(p)
    a_, b_ = np.broadcast_to(a, (n, 3)), np.broadcast_to(b, (n, 3))
    out = np.minimum.reduce([point_segment(p, a_, b_), point_segment(q, a_, b_), point_segment(a_, p, q),
                             point_segment(b_, p, q)])
    d1, d2, r = q - p, b - a, p - a
    m11, m12, m22 = np.sum(d1 * d1, axis=1), d1 @ d2, d2 @ d2
    det = m11 * m22 - m12 * m12
    ok = det > 1e-12 * np.maximum(m11 * m22, 1e-300)
    rhs1, rhs2 = -np.sum(d1 * r, axis=1), r @ d2
    s = np.where(ok, (m22 * rhs1 + m12 * rhs2) / np.where(ok, det, 1.0), -1.0)
    t = np.where(ok, (m12 * rhs1 + m11 * rhs2) / np.where(ok, det, 1.0), -1.0)
    inside = ok & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    gap = np.linalg.norm(r + s[:, None] * d1 - t[:, None] * d2, axis=1)
    return np.where(inside, np.minimum(out, gap), out)


def edges_clear(p, q, starts, ends, radii) -> np.ndarray:
    """Whether each segment p q keeps a distance > r from every capsule; exact distances where bounding boxes meet."""
    ok = np.ones(len(p), dtype=bool)
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    for a, b, r in zip(starts, ends, radii, strict=True):
        near = np.flatnonzero(((lo <= np.maximum(a, b) + r) & (hi >= np.minimum(a, b) - r)).all(axis=1))
        ok[near] &= segment_segment(p[near], q[near], a, b) > r
    return ok


def reference_graph(lat, starts, ends, radii, offsets) -> sp.csr_matrix:
    """The lattice graph with the given (dcol, di, dj) moves, free nodes and clear edges, built with numpy."""
    cols, nv, nw = lat.shape
    grid = np.stack(np.meshgrid(np.arange(cols), np.arange(nv), np.arange(nw), indexing="ij"), axis=-1).reshape(-1, 3)
    pts = lat.points(grid[:, 0], grid[:, 1], grid[:, 2])
    free = np.linalg.norm(pts, axis=1) <= lat.rmax
    for a, b, r in zip(starts, ends, radii, strict=True):
        free &= point_segment(pts, np.broadcast_to(a, pts.shape), np.broadcast_to(b, pts.shape)) > r
    src, dst, cost = [], [], []
    for off in offsets:
        t = grid + off
        inside = ((t >= 0) & (t < np.array(lat.shape))).all(axis=1)
        s_idx = np.flatnonzero(inside)
        t_idx = np.ravel_multi_index(tuple(t[inside].T), lat.shape)
        keep = free[s_idx] & free[t_idx]
        s_idx, t_idx = s_idx[keep], t_idx[keep]
        keep = edges_clear(pts[s_idx], pts[t_idx], starts, ends, radii)
        src.append(s_idx[keep])
        dst.append(t_idx[keep])
        cost.append(np.linalg.norm(pts[t_idx[keep]] - pts[s_idx[keep]], axis=1))
    n = len(pts)
    return sp.csr_matrix((np.concatenate(cost), (np.concatenate(src), np.concatenate(dst))), shape=(n, n))


def reference_length(lat, starts, ends, radii, offsets) -> float:
    i0, j0 = lat.centre
    graph = reference_graph(lat, starts, ends, radii, offsets)
    start = np.ravel_multi_index((0, i0, j0), lat.shape)
    goal = np.ravel_multi_index((lat.shape[0] - 1, i0, j0), lat.shape)
    return float(dijkstra(graph, indices=start)[goal])


def monotone_moves(reach: int) -> list[tuple[int, int, int]]:
    return [(1, di, dj) for di in range(-reach, reach + 1) for dj in range(-reach, reach + 1)]


NEIGHBOURS = [m for m in itertools.product((-1, 0, 1), repeat=3) if m != (0, 0, 0)]


def random_case(seed: int):
    """A small lattice and 1-5 spheres and capsules between start and goal, clear of both by more than the margin."""
    rng = np.random.default_rng(seed)
    start = np.array([0.3, -0.2, 0.1])
    goal = start + rng.uniform([0.2, -0.1, -0.1], [0.5, 0.5, 0.3])
    goal *= min(1.0, 0.75 / np.linalg.norm(goal))  # within the reach 0.8 (the lattice's corners are not)
    settings = lattice.LatticeSettings((int(rng.integers(4, 12)), int(rng.integers(3, 10)), int(rng.integers(3, 10))),
                                       margin=MARGIN, extent=float(rng.uniform(0.1, 0.4)),
                                       max_slope=float(rng.uniform(0.3, 3.0)))
    starts, ends, radii = [], [], []
    while len(radii) < rng.integers(1, 6):
        a = start + rng.uniform(0.1, 0.9) * (goal - start) + rng.normal(0.0, 0.08, 3)
        b = a if rng.random() < 0.4 else a + rng.normal(0.0, 0.12, 3)
        r = rng.uniform(0.02, 0.1) * (1.0 if seed % 3 else 2.5)  # every third case crowded
        if min(point_segment(p, a, b) for p in (start, goal)) > r + MARGIN + 1e-6:
            starts.append(a)
            ends.append(b)
            radii.append(r)
    return start, goal, np.array(starts), np.array(ends), np.array(radii), 0.8, settings


def assert_edges_clear(points, starts, ends, radii) -> None:
    """Dense sampling: 400 points per edge, each farther than the inflated radius from every capsule axis."""
    s = np.linspace(0.0, 1.0, 400)
    samples = (points[:-1, None] + s[:, None] * (points[1:, None] - points[:-1, None])).reshape(-1, 3)
    for a, b, r in zip(starts, ends, radii, strict=True):
        d = point_segment(samples, np.broadcast_to(a, samples.shape), np.broadcast_to(b, samples.shape))
        assert d.min() > r + MARGIN, "an edge of the path cuts an inflated obstacle"


@pytest.mark.parametrize("coarse_factor", [1, 3])
@pytest.mark.parametrize("seed", range(24))
def test_dp_equals_dijkstra_on_the_monotone_dag(seed, coarse_factor):
    """The DP's length (whole lattice, or pruned by a coarse-to-fine bound) is scipy's shortest path on the same
    monotone DAG; every edge clears by dense sampling."""
    start, goal, starts, ends, radii, reach, s = random_case(seed)
    s = dataclasses.replace(s, coarse_factor=coarse_factor)
    lat = lattice.make_lattice(start, goal, s, reach)
    k = lattice.transverse_reach(lat, s.max_slope)
    reference = reference_length(lat, starts, ends, radii + MARGIN, monotone_moves(k))
    try:
        path = lattice.plan_path(start, goal, starts, ends, radii, reach, s)
    except PlanningError:
        assert not np.isfinite(reference)
        return
    if not np.isfinite(reference):
        assert path.method == "shortest" and path.fallback
        return
    assert path.method == "dp" and path.fallback is None
    assert path.length == pytest.approx(reference, abs=1e-12)
    assert len(path.points) == s.shape[0]
    assert path.length == pytest.approx(np.linalg.norm(np.diff(path.points, axis=0), axis=1).sum(), abs=1e-12)
    assert_edges_clear(path.points, starts, ends, radii)


@pytest.mark.parametrize("seed", range(12))
def test_full_lattice_search_equals_dijkstra_on_the_26_neighbour_graph(seed):
    """A* on the full lattice returns scipy's shortest length on the undirected 26-neighbour graph."""
    start, goal, starts, ends, radii, reach, s = random_case(seed)
    lat = lattice.make_lattice(start, goal, s, reach)
    grown = radii + MARGIN
    ua, ub = (starts - start) @ lat.frame[0], (ends - start) @ lat.frame[0]
    caps = np.column_stack((starts, ends, grown, np.minimum(ua, ub) - grown, np.maximum(ua, ub) + grown))
    length, chain = kernels.shortest(lat.geo(), caps, *lat.shape)
    reference = reference_length(lat, starts, ends, grown, NEIGHBOURS)
    assert length == pytest.approx(reference, abs=1e-12) if np.isfinite(reference) else not np.isfinite(length)
    if np.isfinite(length):
        points = lat.points(*np.unravel_index(chain, lat.shape))
        assert np.linalg.norm(np.diff(points, axis=0), axis=1).sum() == pytest.approx(length, abs=1e-12)
        assert_edges_clear(points, starts, ends, radii)


@pytest.mark.parametrize("seed", range(16))
def test_coarse_to_fine_is_valid_and_near_the_optimum(seed):
    """Coarse-to-fine (factor 3) never beats the exact DP, clears every obstacle and is within 5 % of the optimum;
    the DP pruned by its bound equals the DP on the whole lattice."""
    start, goal, starts, ends, radii, reach, s = random_case(seed)
    s = lattice.LatticeSettings((31, 19, 19), margin=MARGIN, extent=s.extent, max_slope=s.max_slope, coarse_factor=3)
    exact, fast, whole = (lattice.plan_path(start, goal, starts, ends, radii, reach, x) for x in (
        s, dataclasses.replace(s, method="dp-coarse-to-fine"), dataclasses.replace(s, coarse_factor=1)))
    assert exact.length == pytest.approx(whole.length, abs=1e-12)
    if exact.method == "shortest":
        assert fast.method == "shortest"
        return
    assert fast.method == "dp-coarse-to-fine"
    assert exact.length - 1e-12 <= fast.length <= 1.05 * exact.length
    assert_edges_clear(fast.points, starts, ends, radii)


def wall(u: float, v_range: tuple[float, float], radius: float = 0.02):
    """A wall across v at x = u, made of overlapping capsules along z (0.03 apart, longer than the lattice)."""
    vs = np.arange(v_range[0], v_range[1] + 1e-9, 0.03)
    return [((u, v, -0.7), (u, v, 0.7), radius) for v in vs]


def floor(v: float, u_range: tuple[float, float], radius: float = 0.02):
    """A plate across x at y = v, made of overlapping capsules along z."""
    us = np.arange(u_range[0], u_range[1] + 1e-9, 0.03)
    return [((u, v, -0.7), (u, v, 0.7), radius) for u in us]


def arrays(parts):
    return (np.array([p[0] for p in parts], dtype=float), np.array([p[1] for p in parts], dtype=float),
            np.array([p[2] for p in parts], dtype=float))


def s_bend(gap: bool = True):
    """The goal (1, 0, 0) in a channel y in (-0.1, 0.1) closed behind (x = 0.3) and entered only through a gap in its
    top wall at x in (0.4, 0.5), under a roof (y = 0.25) open at x > 0.85: every path must turn back along -x."""
    top = floor(0.1, (0.3, 0.4)) + floor(0.1, (0.5, 1.1)) if gap else floor(0.1, (0.3, 1.1))
    return arrays(floor(-0.1, (0.3, 1.1)) + top + wall(0.3, (-0.1, 0.25)) + floor(0.25, (0.3, 0.85)))


S_SETTINGS = lattice.LatticeSettings((41, 41, 3), margin=0.0, extent=0.5)


def test_no_monotone_path_falls_back_to_the_full_lattice():
    """In the S bend the DP finds nothing; the full-lattice path turns back, clears everything and is scipy's."""
    start, goal = np.zeros(3), np.array([1.0, 0.0, 0.0])
    starts, ends, radii = s_bend()
    path = lattice.plan_path(start, goal, starts, ends, radii, 10.0, S_SETTINGS)
    assert path.method == "shortest"
    assert "no monotone path on the 41x41x3 lattice" in path.fallback
    assert (np.diff(path.points[:, 0]) < -1e-9).any()
    lat = lattice.make_lattice(start, goal, S_SETTINGS, 10.0)
    assert path.length == pytest.approx(reference_length(lat, starts, ends, radii, NEIGHBOURS), abs=1e-12)
    s = np.linspace(0.0, 1.0, 200)
    samples = (path.points[:-1, None] + s[:, None] * (path.points[1:, None] - path.points[:-1, None])).reshape(-1, 3)
    for a, b, r in zip(starts, ends, radii, strict=True):
        assert point_segment(samples, np.broadcast_to(a, samples.shape), np.broadcast_to(b, samples.shape)).min() > r
    coarse = lattice.plan_path(start, goal, starts, ends, radii, 10.0,
                               dataclasses.replace(S_SETTINGS, method="dp-coarse-to-fine"))
    assert coarse.method == "shortest" and coarse.length == path.length


def test_a_goal_cut_off_from_the_start_raises():
    """With the gap closed no path exists on the full lattice either, nor refined: a PlanningError says so."""
    with pytest.raises(PlanningError, match="no path on the full 41x41x3 lattice either, refinements included"):
        lattice.plan_path(np.zeros(3), [1.0, 0.0, 0.0], *s_bend(gap=False), 10.0,
                          dataclasses.replace(S_SETTINGS, refine_nodes=50_000))


def test_without_obstacles_the_path_is_the_straight_segment():
    """No obstacle: the DP stays on the start-goal line, length the distance."""
    start, goal = np.array([0.2, 0.1, 0.3]), np.array([0.5, -0.2, 0.1])
    path = lattice.plan_path(start, goal, np.empty((0, 3)), np.empty((0, 3)), np.empty(0), 1.0,
                             lattice.LatticeSettings((11, 5, 5)))
    assert path.length == pytest.approx(np.linalg.norm(goal - start), abs=1e-12)
    assert np.allclose(path.points, np.linspace(start, goal, 11), atol=1e-12)
    assert lattice.plan_path(start, goal, [], [], [], 1.0, lattice.LatticeSettings((11, 5, 5))).length == path.length


def test_steps_respect_the_transverse_reach_and_nodes_the_workspace():
    """Every DP step moves at most the transverse reach; every node lies within the reach sphere and outside the
    base sphere, which here blocks the straight line."""
    start, goal = np.array([-0.3, -0.3, 0.0]), np.array([0.3, 0.3, 0.0])
    s = lattice.LatticeSettings((21, 21, 21), margin=0.02, extent=0.4, max_slope=1.0)
    path = lattice.plan_path(start, goal, np.empty((0, 3)), np.empty((0, 3)), np.empty(0), 0.5, s,
                             base_radius=0.1)
    lat = lattice.make_lattice(start, goal, s, 0.5)
    k = lattice.transverse_reach(lat, 1.0)
    transverse = (path.points - start) @ lat.frame[1:].T / np.array(lat.spacing[1:])
    assert np.abs(np.diff(transverse, axis=0)).max() <= k + 1e-9
    assert np.linalg.norm(path.points, axis=1).max() <= lat.rmax
    assert point_segment(path.points, np.zeros(3), np.zeros(3)).min() > 0.12
    assert path.length > np.linalg.norm(goal - start) + 1e-3


def test_transverse_reach_follows_the_slope():
    """ceil(max_slope du / dv) cells, at least one."""
    s = lattice.LatticeSettings((11, 21, 21), extent=0.5)
    lat = lattice.make_lattice(np.zeros(3), np.array([0.5, 0.0, 0.0]), s, 1.0)  # du = 0.05, dv = 0.05
    assert [lattice.transverse_reach(lat, m) for m in (0.1, 1.0, 2.0, 2.5)] == [1, 1, 2, 3]


def test_an_edge_through_a_thin_capsule_between_free_nodes_is_rejected():
    """A thin capsule across the straight line, between two columns, blocks the edge although both nodes are free."""
    start, goal = np.zeros(3), np.array([0.4, 0.0, 0.0])
    s = lattice.LatticeSettings((5, 5, 5), margin=0.0, extent=0.2)
    starts, ends, radii = np.array([[0.15, 0.0, -0.01]]), np.array([[0.15, 0.0, 0.01]]), np.array([0.005])
    path = lattice.plan_path(start, goal, starts, ends, radii, 1.0, s)
    assert path.length > 0.4 + 1e-6
    assert_edges_clear(path.points, starts, ends, radii - MARGIN)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"start": [np.nan, 0.0, 0.0]}, "start: must be 3 finite coordinates"),
    ({"goal": [0.5, 0.0]}, "goal: must be 3 finite coordinates"),
    ({"goal": [0.5, 0.0, 0.0]}, r"goal \[0.5, 0.0, 0.0\] is inside obstacles\[0\]"),
    ({"start": [0.5, 0.0, 0.04]}, r"start .* is inside obstacles\[0\]"),
    ({"goal": [0.2, 0.0, 0.0]}, "nothing to plan"),
    ({"goal": [0.9, 0.0, 0.0]}, "goal .* is beyond the reach 0.8 m"),
    ({"radii": [-0.1]}, r"obstacles\[0\]: .* radius finite >= 0"),
    ({"ends": [[0.5, 0.0, np.inf]]}, r"obstacles\[0\]: start, end must be finite"),
    ({"ends": np.zeros((2, 3))}, "starts and ends must be"),
    ({"reach": float("nan")}, "reach: must be a finite number > 0"),
])
def test_bad_input_raises_a_planning_error_naming_it(kwargs, match):
    """NaN, wrong shapes, a start or goal inside an obstacle or beyond the reach: one clear PlanningError."""
    args = {"start": [0.2, 0.0, 0.0], "goal": [0.7, 0.0, 0.0], "starts": [[0.5, 0.0, 0.0]],
            "ends": [[0.5, 0.0, 0.1]], "radii": [0.05], "reach": 0.8} | kwargs
    with pytest.raises(PlanningError, match=match):
        lattice.plan_path(**args)


@pytest.mark.parametrize(("kwargs", "key"), [
    ({"shape": (1, 5, 5)}, "planner.shape"), ({"shape": (5, 5)}, "planner.shape"),
    ({"shape": (5, 2, 5)}, "planner.shape"),
    ({"margin": -0.1}, "planner.margin"), ({"extent": float("nan")}, "planner.extent"),
    ({"coarse_factor": 0}, "planner.coarse_factor"), ({"max_slope": 0.0}, "planner.max_slope"),
    ({"band": -1.0}, "planner.band"), ({"method": "naive"}, "planner.method"),
])
def test_bad_settings_raise_a_scenario_error_naming_the_key(kwargs, key):
    """Settings are validated at construction."""
    with pytest.raises(ScenarioError) as err:
        lattice.LatticeSettings(**kwargs)
    assert err.value.key == key


def test_a_goal_inside_only_the_margin_is_reached():
    """A goal within the margin of an obstacle (outside the obstacle) shrinks that inflation and is reached."""
    start, goal = np.zeros(3), np.array([0.5, 0.0, 0.0])
    path = lattice.plan_path(start, goal, [[0.5, 0.0, 0.06]], [[0.5, 0.0, 0.06]], [0.05], 1.0,
                             lattice.LatticeSettings((11, 5, 5), margin=0.02))
    assert np.allclose(path.points[-1], goal, atol=1e-12)
    assert path.method == "dp"


def slot(width: float | None = 0.02):
    """A wall at x = 0.3 across the reach: rows of capsules along y (radius 3 cm, 4 cm apart in z), each cut at
    y = -0.125 so that a slit ``width`` wide (at the rows' axes; under 3.5 cm between them) runs along z;
    ``None``: no slit."""
    y0, r = -0.125, 0.03
    z = np.arange(-1.0, 1.0 + 1e-9, 0.04)
    cut = (y0, y0) if width is None else (y0 - width / 2 - r, y0 + width / 2 + r)
    starts = [[0.3, y, h] for h in z for y in (-2.0, cut[1])]
    ends = [[0.3, y, h] for h in z for y in (cut[0], 2.0)]
    return np.array(starts), np.array(ends), np.full(len(starts), r)


def test_a_passage_narrower_than_the_cells_is_found_on_a_refined_lattice():
    """The default lattice's 5 cm transverse cells have no node in the 2 cm slot; the ladder's first refinement
    (2.5 cm, a node on the slot's middle) passes it, every edge clear at dense samples. Without refinement the
    same search refuses."""
    start, goal = np.zeros(3), np.array([0.6, 0.0, 0.0])
    s = lattice.LatticeSettings(margin=0.0)
    with pytest.raises(PlanningError, match=r"no path on the full 101x41x41 lattice either"):
        lattice.plan_path(start, goal, *slot(), 1.0, dataclasses.replace(s, refine_nodes=0))
    path = lattice.plan_path(start, goal, *slot(), 1.0, s)
    assert path.method == "shortest" and "planned on the refined 101x81x81" in path.fallback
    assert np.allclose(path.points[[0, -1]], [start, goal], atol=1e-12)
    starts, ends, radii = slot()
    assert_edges_clear(path.points, starts, ends, radii - MARGIN)
    assert np.abs(path.points[:, 1] + 0.125).min() < 0.01  # through the slot


def test_a_closed_passage_is_refused_naming_every_resolution_tried():
    """With the slot closed every refinement fails too; the error lists each lattice with its cells."""
    s = lattice.LatticeSettings(margin=0.0, refine_nodes=100_000, refine_spacing=0.01)
    with pytest.raises(PlanningError) as err:
        lattice.plan_path(np.zeros(3), [0.6, 0.0, 0.0], *slot(width=None), 1.0, s)
    message = str(err.value)
    assert "tried 101x41x41 (cells 6.0 x 50.0 mm, +-1 m); 101x31x31 (cells 6.0 x 25.0 mm, +-0.375 m)" in message
    assert "x 12.5 mm" in message and "raise its refine_nodes" in message
