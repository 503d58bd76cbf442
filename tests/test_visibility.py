import json
import time

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from tenseg_sim import cli
from tenseg_sim.config.scenario import Obstacle, Robot, Scenario
from tenseg_sim.config.settings import PlannerSettings
from tenseg_sim.errors import PlanningError
from tenseg_sim.path import planning, visibility
from tenseg_sim.path.grid import Circles
from tenseg_sim.robot import geometry, kinematics

R = 1.0  # workspace radius of the random fields [m]
NODES = 200  # reference grid nodes per axis
H = 2 * R / (NODES - 1)  # its spacing [m]
# 32-connected moves (one per direction, the graph is undirected): angular gaps <= 18.4 deg, so a grid
# path is at most 1 / cos(9.2 deg) - 1 = 1.3 % longer than the straight line in any direction
# (16-connected moves leave 2.7 %, which with the obstacles' discretisation can exceed 3 %).
MOVES = ((1, 0), (0, 1), (1, 1), (1, -1), (2, 1), (1, 2), (2, -1), (1, -2),
         (3, 1), (1, 3), (3, -1), (1, -3), (3, 2), (2, 3), (3, -2), (2, -3))


def _clear(a: np.ndarray, b: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    d = geometry.point_segment_distance(centers[None], a[:, None], b[:, None])
    return np.all(d > radii, axis=1)


def grid_length(start, goal, centers, radii) -> float:
    """Shortest path on a fine grid over the workspace disk, every edge checked against every circle.

    Nodes are free grid points with ``|p| <= R``; edges join nodes :data:`MOVES` apart whose
    segment clears every circle; the start and the goal join the free nodes within 2.5 spacings
    (and each other) by clear segments. Every grid path is collision-free, so it is never
    shorter than the true optimum.
    """
    axis = np.linspace(-R, R, NODES)
    pts = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
    free = np.linalg.norm(pts, axis=1) <= R
    for c, r in zip(centers, radii, strict=True):
        free &= np.linalg.norm(pts - c, axis=1) > r
    idx = np.arange(NODES * NODES).reshape(NODES, NODES)
    src, dst, cost = [], [], []
    for di, dj in MOVES:
        a = idx[max(0, -di):NODES - max(0, di), max(0, -dj):NODES - max(0, dj)].ravel()
        b = a + di * NODES + dj
        a, b = a[free[a] & free[b]], b[free[a] & free[b]]
        ok = _clear(pts[a], pts[b], centers, radii)
        src.append(a[ok])
        dst.append(b[ok])
        cost.append(np.full(ok.sum(), H * np.hypot(di, dj)))
    n = NODES * NODES
    for node, p in ((n, start), (n + 1, goal)):
        near = np.flatnonzero(free & (np.linalg.norm(pts - p, axis=1) <= 2.5 * H))
        near = near[_clear(np.repeat(p[None], near.size, axis=0), pts[near], centers, radii)]
        src.append(np.full(near.size, node))
        dst.append(near)
        cost.append(np.linalg.norm(pts[near] - p, axis=1))
    if _clear(start[None], goal[None], centers, radii)[0]:
        src.append([n])
        dst.append([n + 1])
        cost.append([np.linalg.norm(goal - start)])
    graph = sp.coo_matrix((np.concatenate(cost), (np.concatenate(src), np.concatenate(dst))), shape=(n + 2, n + 2))
    return float(dijkstra(graph.tocsr(), directed=False, indices=n)[n + 1])


def random_field(rng: np.random.Generator, min_gap: float = 0.0):
    """1-12 circles in the unit workspace, and a start and a goal outside them.

    With ``min_gap``, two circles (or a circle and the workspace edge) either overlap or leave a
    gap of at least ``min_gap`` [m]: the reference grid cannot thread narrower gaps.
    """
    while True:
        m = int(rng.integers(1, 13))
        rho, phi = 0.9 * R * np.sqrt(rng.uniform(0, 1, m)), rng.uniform(0, 2 * np.pi, m)
        centers, radii = np.column_stack((rho * np.cos(phi), rho * np.sin(phi))), rng.uniform(0.07, 0.2, m)
        gaps = np.linalg.norm(centers[:, None] - centers[None], axis=2) - radii[:, None] - radii[None]
        gaps = np.concatenate((gaps[np.triu_indices(m, 1)], R - np.linalg.norm(centers, axis=1) - radii))
        if np.any((gaps > 0) & (gaps < min_gap)):
            continue
        ends = R * np.sqrt(rng.uniform(0, 1, 2))[:, None] * _unit(rng.uniform(0, 2 * np.pi, 2))
        if np.all(np.linalg.norm(ends[:, None] - centers[None], axis=2) > radii):
            return ends[0], ends[1], Circles(centers, radii, tuple(f"obstacles[{k}]" for k in range(m)))


def _unit(angle):
    return np.stack((np.cos(angle), np.sin(angle)), axis=-1)


def _route(start, goal, circles, max_radius=R):
    try:
        return visibility.shortest_path(start, goal, circles, max_radius)
    except PlanningError:
        return None


def assert_clears(waypoints: np.ndarray, circles: Circles, max_radius: float = R) -> None:
    d = geometry.point_segment_distance(circles.centers[None], waypoints[:-1, None], waypoints[1:, None])
    worst = np.unravel_index(np.argmin(d - circles.radii), d.shape)
    assert np.all(d >= circles.radii - 1e-9), (
        f"segment {worst[0]} of the path comes {circles.radii[worst[1]] - d[worst]:.3g} m inside circle {worst[1]}")
    assert np.linalg.norm(waypoints, axis=1).max() <= max_radius + visibility.ARC_TOLERANCE, "path leaves the workspace"


def test_length_is_optimal_against_a_fine_grid_search_on_random_fields():
    """Never longer than the edge-checked grid path, and within its discretisation error (3 %) of it."""
    rng = np.random.default_rng(12)
    detours = straight = 0
    while detours < 16:
        start, goal, circles = random_field(rng, min_gap=4 * H)
        route = _route(start, goal, circles)
        if _clear(start[None], goal[None], circles.centers, circles.radii)[0]:
            straight += 1
            assert route.length == pytest.approx(np.linalg.norm(goal - start), rel=1e-12)
            np.testing.assert_allclose(route.waypoints, [start, goal])
            continue
        detours += 1
        reference = grid_length(start, goal, circles.centers, circles.radii)
        if route is None:
            assert reference == np.inf, "the grid found a path where the visibility planner found none"
            continue
        assert route.length <= reference + 1e-9, f"longer than a grid path: {route.length} > {reference}"
        assert route.length >= reference / 1.03, f"3 % below the grid path: {route.length}, {reference}"
    assert straight > 0


def test_path_never_cuts_an_inflated_circle_on_random_fields():
    """Every segment of the polyline (arcs included) stays outside every circle, narrow gaps too."""
    rng = np.random.default_rng(5)
    found = 0
    for _ in range(300):
        start, goal, circles = random_field(rng)
        route = _route(start, goal, circles)
        if route is None:
            continue
        found += 1
        assert_clears(route.waypoints, circles)
        polyline = np.linalg.norm(np.diff(route.waypoints, axis=0), axis=1).sum()
        assert route.length <= polyline <= route.length * (1 + 1e-3)
    assert found > 250


def test_detour_around_one_circle_has_the_analytic_length_and_follows_the_arc():
    """Two tangents of length sqrt(d^2 - r^2) and the arc between them; the polygon stays within 0.1 mm."""
    c, r, d = np.array([0.5, 0.1]), 0.2, 0.5
    circles = Circles(c[None], np.array([r]), ("obstacles[0]",))
    route = visibility.shortest_path(c - (d, 0), c + (d, 0), circles, 10.0)
    arc = r * (np.pi - 2 * np.arccos(r / d))
    assert route.length == pytest.approx(2 * np.sqrt(d**2 - r**2) + arc, rel=1e-12)
    off = np.linalg.norm(route.waypoints - c, axis=1) - r
    on_arc = off < 0.01
    assert on_arc.sum() > 10
    assert np.all(off[on_arc] >= -1e-12) and off[on_arc].max() <= visibility.ARC_TOLERANCE
    assert_clears(route.waypoints, circles, 10.0)


def test_arcs_leaving_the_workspace_are_not_used():
    """A circle that crosses the workspace edge can only be passed on its inner side."""
    circles = Circles(np.array([[0.0, 0.75]]), np.array([0.3]), ("obstacles[0]",))
    start, goal = np.array([-0.45, 0.8]), np.array([0.45, 0.8])
    inner = visibility.shortest_path(start, goal, circles, 1.0)
    outer = visibility.shortest_path(start, goal, circles, 10.0)  # over the top is shorter
    assert outer.length < inner.length - 0.05
    assert outer.waypoints[:, 1].max() > 1.0
    assert inner.waypoints[:, 1].max() <= 0.8 + 1e-12
    assert_clears(inner.waypoints, circles, 1.0)


def _scenario(obstacles, goal=(0.3, 0.55)):
    return Scenario("v", Robot(10, 0.03, 0.05), goal, (0.1,) * 10, tuple(Obstacle(c, 0.03) for c in obstacles))


def _around(goal, radius, angles):
    return [tuple(np.asarray(goal) + radius * _unit(a)) for a in angles]


def cup_scenario() -> Scenario:
    """A cup of circles round the goal, open away from the start: every path must come back towards it."""
    goal = np.array([0.3, 0.55])
    p0 = kinematics.forward([0.1] * 10, 0.05)[1]
    towards_start = np.arctan2(*(p0 - goal)[::-1])
    return _scenario(_around(goal, 0.15, towards_start + np.linspace(-np.pi / 2 - 0.3, np.pi / 2 + 0.3, 6)))


@pytest.mark.parametrize("method", ["exact", "coarse-to-fine", "naive"])
def test_no_monotone_path_is_solved_by_the_visibility_fallback(method):
    """The grid DP alone raises; by default plan() returns the visibility path and says so."""
    sc = cup_scenario()
    with pytest.raises(PlanningError, match="every monotone route"):
        planning.plan(sc, PlannerSettings(method=method, fallback=False))
    path = planning.plan(sc, PlannerSettings(method=method))
    assert path.method == "visibility"
    assert path.fallback.startswith(f"{method}: ") and "monotone" in path.fallback
    assert path.to_json()["fallback"] == path.fallback
    direct = planning.plan(sc, PlannerSettings(method="visibility"))
    assert direct.fallback is None and direct.length == pytest.approx(path.length, rel=1e-12)
    u = (path.waypoints - path.grid.start) @ path.grid.axes[0]
    assert u.max() > path.grid.length + 0.05, "the path should pass the goal and come back"
    assert_clears(path.waypoints, path.circles, np.inf)
    np.testing.assert_allclose(path.waypoints[[0, -1]], [path.grid.start, sc.goal], atol=1e-12)


def test_goal_enclosed_by_circles_names_the_enclosing_obstacles():
    # 70 mm gaps between the obstacles: the 60 mm wide body reaches the goal (the scenario accepts
    # it), but the inflated circles overlap
    ring = _around((0.3, 0.55), 0.17, np.linspace(0, 2 * np.pi, 8, endpoint=False))
    sc = _scenario(ring + [(0.6, 0.1)])
    for method in ("visibility", "exact"):
        with pytest.raises(PlanningError, match=r"the goal \[0.3, 0.55\] is enclosed by the overlapping inflated "
                                                r"circles of obstacles\[0\], .*obstacles\[7\]; move"):
            planning.plan(sc, PlannerSettings(method=method))


def test_start_enclosed_and_wall_across_the_workspace_are_reported():
    ring = Circles(_unit(np.linspace(0, 2 * np.pi, 8, endpoint=False)) * 0.2, np.full(8, 0.1),
                   tuple(f"obstacles[{k}]" for k in range(8)))
    with pytest.raises(PlanningError, match=r"the start end effector \[0.0, 0.0\] is enclosed"):
        visibility.shortest_path(np.zeros(2), np.array([0.6, 0.0]), ring, R)
    wall = Circles(np.column_stack((np.zeros(6), np.linspace(-0.9, 0.9, 6))), np.full(6, 0.2),
                   tuple(f"obstacles[{k}]" for k in range(6)))
    with pytest.raises(PlanningError, match=r"cut off .* obstacles\[0\], .*obstacles\[5\] together with the "
                                            r"workspace edge"):
        visibility.shortest_path(np.array([-0.5, 0.0]), np.array([0.5, 0.0]), wall, R)


def test_visibility_is_never_longer_than_the_grid_dp_on_shipped_scenarios():
    """The DP's path is collision-free among the same circles, so the exact optimum cannot be longer."""
    for name in ("default", "narrow-gap", "free"):
        sc = Scenario.load(name)
        dp = planning.plan(sc, PlannerSettings((301, 301), "exact"))
        path = planning.plan(sc, PlannerSettings(method="visibility"))
        assert path.length <= dp.length + 1e-12  # narrow-gap: 6 % shorter, the DP zigzags through the gap
        assert_clears(path.waypoints, path.circles, np.inf)


def test_fifteen_obstacles_plan_well_under_50_ms():
    """15 obstacles and the base disk."""
    rng = np.random.default_rng(3)
    start, goal = np.array([0.95, 0.0]), np.array([-0.95, 0.05])
    centers = np.empty((0, 2))
    while len(centers) < 16:
        c = 0.9 * np.sqrt(rng.uniform()) * _unit(rng.uniform(0, 2 * np.pi))
        if min(np.linalg.norm(c - start), np.linalg.norm(c - goal)) > 0.15:
            centers = np.vstack((centers, c))
    circles = Circles(centers, rng.uniform(0.05, 0.12, 16), tuple(str(k) for k in range(16)))
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        assert visibility.shortest_path(start, goal, circles, R).length > np.linalg.norm(goal - start)
        times.append(time.perf_counter() - t0)
    assert np.median(times) < 0.05, f"median {np.median(times) * 1e3:.1f} ms"


def test_arc_passing_near_the_workspace_edge_bulges_less_than_its_gap():
    """An arc 20 um inside the workspace edge: its polygon stays inside it too."""
    circles = Circles(np.array([[0.0, 0.7]]), np.array([0.3 - 2e-5]), ("obstacles[0]",))
    route = visibility.shortest_path(np.array([-0.5, 0.75]), np.array([0.5, 0.75]), circles, R)
    assert route.waypoints[:, 1].max() > 0.99, "the path should pass over the circle"
    assert np.linalg.norm(route.waypoints, axis=1).max() <= R
    assert_clears(route.waypoints, circles)


def test_path_through_a_narrow_gap_stays_outside_both_circles():
    """Two circles 20 um apart: the path threads the gap and its arcs' polygons enter neither."""
    g = 2e-5
    circles = Circles(np.array([[0.0, 0.1], [0.0, -0.1 - g]]), np.full(2, 0.1), ("obstacles[0]", "obstacles[1]"))
    route = visibility.shortest_path(np.array([-0.3, -0.1]), np.array([0.3, 0.1]), circles, R)
    assert np.abs(route.waypoints[:, 1]).max() <= 0.1 + 1e-12, "the path should pass through the gap"
    assert_clears(route.waypoints, circles)


def test_plan_command_with_method_visibility_writes_path_json_and_png(tmp_path, capsys):
    assert cli.main(["plan", "default", "--out", str(tmp_path), "--method", "visibility"]) == 0
    doc = json.loads((tmp_path / "path.json").read_text())
    assert doc["method"] == "visibility" and doc["grid"] is None and "fallback" not in doc
    assert doc["length"] == pytest.approx(planning.plan(Scenario.load("default"),
                                                        PlannerSettings(method="visibility")).length)
    assert "visibility path of" in capsys.readouterr().out
    assert (tmp_path / "path.png").stat().st_size > 10_000


def test_plan_command_says_when_the_visibility_planner_replaced_the_dp(tmp_path, capsys):
    (tmp_path / "cup.toml").write_text(cup_scenario().to_toml())
    assert cli.main(["plan", str(tmp_path / "cup.toml"), "--out", str(tmp_path / "out")]) == 0
    assert "note: no monotone path, so the visibility planner replaced exact" in capsys.readouterr().out
    assert "every monotone route" in json.loads((tmp_path / "out" / "path.json").read_text())["fallback"]
