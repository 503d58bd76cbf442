import re

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from tenseg_sim.config.scenario import Obstacle, Robot, Scenario
from tenseg_sim.config.settings import PlannerSettings
from tenseg_sim.errors import PlanningError, ScenarioError
from tenseg_sim.path import planning
from tenseg_sim.path.grid import inflated_circles, make_grid, occupancy, workspace_radius
from tenseg_sim.robot import geometry, kinematics


def dijkstra_length(sc: Scenario, s: PlannerSettings) -> float:
    """Shortest path on the same graph, built independently with numpy and solved by scipy."""
    grid = make_grid(sc, *s.grid, width=s.width)
    circles = inflated_circles(sc, s.margin)
    blocked = occupancy(grid, circles, workspace_radius(sc))
    pts = grid.nodes()
    rows, cols = grid.rows, grid.cols
    src, dst, cost = [], [], []
    ii, tt = np.meshgrid(np.arange(rows), np.arange(rows), indexing="ij")
    for j in range(cols - 1):
        a, b = pts[ii, j], pts[tt, j + 1]
        ok = ~blocked[ii, j] & ~blocked[tt, j + 1] & geometry.segment_circle_clear(a, b, circles.centers, circles.radii)
        src.append((j * rows + ii)[ok])
        dst.append(((j + 1) * rows + tt)[ok])
        cost.append(np.sqrt(((tt - ii) * grid.dv) ** 2 + grid.du**2)[ok])
    n = rows * cols
    graph = sp.csr_matrix((np.concatenate(cost), (np.concatenate(src), np.concatenate(dst))), shape=(n, n))
    i0 = grid.start_row
    return float(dijkstra(graph, indices=i0)[(cols - 1) * rows + i0])


def assert_path_clears(path: planning.PlannedPath) -> None:
    c = path.circles
    wp = path.waypoints
    d = geometry.point_segment_distance(c.centers[None], wp[:-1, None], wp[1:, None])
    if path.method == "visibility":  # its tangent segments touch their circles
        assert np.all(d >= c.radii - 1e-9), "a segment of the visibility path cuts an inflated obstacle"
    else:
        assert np.all(d > c.radii), "an edge of the path cuts an inflated obstacle"


obstacle = st.tuples(st.floats(0.1, 0.6), st.floats(-0.3, 0.3), st.floats(0.01, 0.08))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    rows=st.integers(3, 21),
    cols=st.integers(2, 21),
    obstacles=st.lists(obstacle, max_size=4),
    goal=st.tuples(st.floats(0.2, 0.55), st.floats(-0.3, 0.3)),
)
@example(rows=3, cols=2, obstacles=[], goal=(0.5430296538160553, 0.2265625))  # goal node 1 ulp past the edge
def test_exact_equals_naive_equals_dijkstra(rows, cols, obstacles, goal):
    try:
        sc = Scenario("h", Robot(6, 0.03, 0.05), goal, (0.15,) * 6,
                      tuple(Obstacle((x, y), r) for x, y, r in obstacles))
    except ScenarioError:
        assume(False)
    s = PlannerSettings((rows, cols), margin=0.005)
    reference = dijkstra_length(sc, s)
    results = {}
    for method in ("exact", "naive", "coarse-to-fine"):
        try:
            results[method] = planning.plan(sc, PlannerSettings((rows, cols), method, margin=0.005, fallback=False))
        except PlanningError:
            results[method] = None
    if not np.isfinite(reference):
        assert all(r is None for r in results.values())
        return
    assert results["exact"].length == pytest.approx(reference, abs=1e-12)
    assert results["naive"].length == pytest.approx(reference, abs=1e-12)
    c2f = results["coarse-to-fine"]
    assert c2f.length >= reference - 1e-12
    for p in results.values():
        assert_path_clears(p)
    # the DP's path is a collision-free path among the same circles: the exact optimum is no longer
    assert planning.plan(sc, PlannerSettings(method="visibility", margin=0.005)).length <= reference + 1e-12


def test_paths_of_shipped_scenarios_clear_every_inflated_obstacle():
    for name in ("default", "narrow-gap", "free"):
        sc = Scenario.load(name)
        for method in ("exact", "coarse-to-fine"):
            p = planning.plan(sc, PlannerSettings((301, 301), method))
            assert_path_clears(p)
            np.testing.assert_allclose(p.waypoints[0], p.grid.start)
            np.testing.assert_allclose(p.waypoints[-1], sc.goal, atol=1e-12)
            assert p.length == pytest.approx(np.linalg.norm(np.diff(p.waypoints, axis=0), axis=1).sum())


def test_exact_equals_naive_on_default_at_101():
    sc = Scenario.load("default")
    e = planning.plan(sc, PlannerSettings((101, 101), "exact"))
    n = planning.plan(sc, PlannerSettings((101, 101), "naive"))
    assert e.length == pytest.approx(n.length, abs=1e-12)
    assert e.length == pytest.approx(dijkstra_length(sc, PlannerSettings((101, 101))), abs=1e-12)


def test_coarse_to_fine_is_valid_and_never_shorter_than_exact():
    for name in ("default", "narrow-gap"):
        sc = Scenario.load(name)
        for g in (101, 201, 401):
            e = planning.plan(sc, PlannerSettings((g, g), "exact"))
            c = planning.plan(sc, PlannerSettings((g, g), "coarse-to-fine"))
            assert c.length >= e.length - 1e-12
            assert_path_clears(c)


def test_edge_between_free_nodes_through_an_obstacle_is_rejected():
    """Three columns, obstacle mid-way between the first two on the straight line.

    Every node of the straight path is free, so a node-only check (the paper's)
    would return the straight segment; the planner must detour.
    """
    p0 = kinematics.forward([0.1] * 10, 0.05)[1]
    goal = np.array([0.3, 0.4])
    centre = p0 + 0.25 * (goal - p0)
    sc = _scenario(tuple(goal), [(tuple(centre), 0.02)])
    straight = np.linalg.norm(goal - p0)
    s = PlannerSettings((41, 3), "exact", margin=0.0)
    blocked = occupancy(make_grid(sc, 41, 3), inflated_circles(sc, 0.0), workspace_radius(sc))
    assert not blocked[20].any()  # the straight path's nodes are all free
    for method in ("exact", "naive", "coarse-to-fine"):
        p = planning.plan(sc, PlannerSettings((41, 3), method, margin=0.0))
        assert p.length > straight + 1e-3
        assert_path_clears(p)
    assert dijkstra_length(sc, s) == pytest.approx(planning.plan(sc, s).length, abs=1e-12)


def _scenario(goal, obstacles, start=(0.1,) * 10):
    return Scenario("e", Robot(10, 0.03, 0.05), goal, start, tuple(Obstacle(c, r) for c, r in obstacles))


def test_start_inside_an_inflated_circle_is_planned_from_and_the_circle_shrinks_only_to_the_start():
    """The inflation is a conservative body cover: a start whose body clears the obstacle is not refused."""
    sc = _scenario((0.3, 0.4), [((0.84, 0.37), 0.03)])
    p0 = kinematics.forward(sc.start, 0.05)[1]
    full = 0.03 + np.hypot(0.03, 0.05) + 0.01
    assert np.linalg.norm(p0 - (0.84, 0.37)) < full  # the start end effector is inside the usual inflation
    path = planning.plan(sc)
    assert path.circles.radii[0] == pytest.approx(0.999 * np.linalg.norm(p0 - (0.84, 0.37)))
    d = geometry.point_segment_distance(path.circles.centers[0], path.waypoints[:-1], path.waypoints[1:])
    assert np.all(d > path.circles.radii[0])


@pytest.mark.parametrize("method", ["exact", "coarse-to-fine", "naive", "visibility"])
def test_goal_inside_an_inflated_circle_is_planned_to_and_the_circle_shrinks_only_to_the_goal(method):
    """A goal nearer an obstacle than its inflation (but clear of it) is reached, not refused."""
    r = 0.05
    gap = r + np.hypot(0.03, 0.05) + 0.005  # passes validation, inside the planner's extra margin
    sc = _scenario((0.3 + gap, 0.4), [((0.3, 0.4), r)])
    path = planning.plan(sc, PlannerSettings(method=method, margin=0.01))
    assert path.method == method and path.fallback is None  # None, not "" (issue 25, item 11)
    assert path.circles.radii[0] == pytest.approx(0.999 * gap)
    np.testing.assert_allclose(path.waypoints[-1], sc.goal, atol=1e-12)
    assert_path_clears(path)


def test_shrinking_to_the_goal_leaves_other_circles_inflated():
    sc = _scenario((0.45, 0.4), [((0.45 - 0.09, 0.4), 0.03), ((0.6, 0.1), 0.03)])
    radii = inflated_circles(sc, 0.01).radii
    full = 0.03 + np.hypot(0.03, 0.05) + 0.01
    assert radii[0] == pytest.approx(0.999 * 0.09)
    assert radii[1] == pytest.approx(full)


def test_obstacle_wider_than_the_grid_reports_the_blocked_column():
    p0 = kinematics.forward([0.1] * 10, 0.05)[1]
    goal = np.array([0.3, 0.4])
    sc = _scenario(tuple(goal), [(tuple(0.5 * (p0 + goal)), 0.1)])
    with pytest.raises(PlanningError, match=r"no path: column \d+ of 51 .* fully blocked"):
        planning.plan(sc, PlannerSettings((21, 51), width=0.15, fallback=False))
    path = planning.plan(sc, PlannerSettings((21, 51), width=0.15))  # the visibility planner has no grid width
    assert path.method == "visibility"
    assert re.match(r"exact: no path: column \d+ of 51 .* fully blocked", path.fallback)
    assert_path_clears(path)


def test_fallback_must_be_a_boolean():
    with pytest.raises(ScenarioError, match="planner.fallback: must be true or false"):
        PlannerSettings(fallback="no")


def test_grid_too_small_is_rejected():
    with pytest.raises(PlanningError, match="grid too small"):
        make_grid(Scenario.load("default"), 2, 10)
    with pytest.raises(ScenarioError, match="planner.grid"):
        PlannerSettings((2, 10))


def test_straight_start_pose_can_be_planned_from():
    sc = Scenario("s", Robot(10, 0.03, 0.05), (0.6, 0.3))
    p = planning.plan(sc)
    assert p.length > 0


def test_resample_keeps_ends_and_spacing():
    wp = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    pts = planning.resample(wp, 0.3)
    np.testing.assert_allclose(pts[0], wp[0])
    np.testing.assert_allclose(pts[-1], wp[-1])
    arc = 0.3 * np.arange(len(pts) - 1)  # then the end, at arc length 2
    expected = np.where(arc[:, None] <= 1.0, np.column_stack((arc, 0 * arc)), np.column_stack((0 * arc + 1, arc - 1)))
    np.testing.assert_allclose(pts[:-1], expected, atol=1e-12)
    assert len(pts) == 8
    with pytest.raises(PlanningError):
        planning.resample(wp, 0.0)
