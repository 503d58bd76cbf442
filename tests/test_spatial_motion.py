"""The global layer in 3D: exact validity, the motion bound, goal configurations and OMPL plans of the spatial chain."""

from dataclasses import replace

import numpy as np
import pytest
from test_spatial_simulation import ACROSS

from tenseg_sim.config.settings import MotionPlannerSettings
from tenseg_sim.config.spatial_scenario import SpatialScenario
from tenseg_sim.errors import PlanningError, ScenarioError
from tenseg_sim.motion import spatial_advance, spatial_motion
from tenseg_sim.motion.spatial_goals import ON_GOAL, SpatialGoals
from tenseg_sim.robot import spatial_body, spatial_kinematics

pytestmark = pytest.mark.xdist_group("spatial")

SETTINGS = MotionPlannerSettings(planners=("rrtconnect",))
MARGIN = SETTINGS.margin


def _clearance(q, sc):
    """Independent reference: spatial_body's exact distances (every entry by GJK)."""
    r = sc.robot
    return min(spatial_body.clearance(q, r.a, r.b, *sc.arrays()), spatial_body.self_clearance(q, r.a, r.b))


def _worst_along(q1, q2, sc, samples=200):
    return min(_clearance(q1 + t * (q2 - q1), sc) for t in np.linspace(0.0, 1.0, samples))


@pytest.fixture(scope="module")
def across():
    return SpatialScenario.from_dict(ACROSS)


@pytest.fixture(scope="module")
def plan(across):
    return spatial_motion.plan_spatial_motion(across, np.asarray(across.start), SETTINGS, seed=0)


@pytest.fixture(scope="module")
def gate():
    """Four modules, a ball on the straight chain: swinging from one side to the other crosses it."""
    return SpatialScenario.from_dict({"name": "gate", "robot": {"kind": "spatial", "segments": 4, "a": 0.03, "b": 0.05},
                                      "start": {"q": [0.6, 0.4, 0.0, 0.0]}, "goal": {"position": [0.2, 0.2, 0.1]},
                                      "obstacles": [{"center": [0.35, 0.0, 0.0], "radius": 0.03}]})


def test_state_validity_matches_the_exact_clearance(across):
    space = spatial_motion.SpatialSpace(across, MARGIN)
    rng = np.random.default_rng(0)
    lim = across.robot.working_limit
    verdicts = []
    for _ in range(300):
        q = rng.uniform(-lim, lim, 12) * rng.uniform(0.1, 1.0)
        verdicts.append(space.valid(q))
        assert verdicts[-1] == (_clearance(q, across) >= MARGIN)
    assert 0 < sum(verdicts) < len(verdicts)  # both outcomes exercised


def test_no_point_of_a_link_moves_farther_than_its_lever_bound():
    n, a, b = 8, 0.03, 0.05
    lever = spatial_advance.levers(n, a, b)
    rng = np.random.default_rng(2)
    ratios = []
    for _ in range(40):
        q1, q2 = rng.uniform(-0.9, 0.9, n), rng.uniform(-0.9, 0.9, n)
        reach = spatial_advance.reaches(q1, q2, lever)
        start = spatial_body.triangles(q1, a, b)
        links = spatial_body.triangle_links(n)
        path = np.zeros(n + 1)  # travel of each link's worst vertex, summed over small steps
        before = start
        for t in np.linspace(0.0, 1.0, 400)[1:]:
            now = spatial_body.triangles(q1 + t * (q2 - q1), a, b)
            step = np.linalg.norm(now - before, axis=2).max(axis=1)
            path += np.array([step[links == i].max() for i in range(n + 1)])
            before = now
        assert np.all(path <= reach + 1e-12)
        ratios.append(path[1:] / reach[1:])
    assert np.max(ratios) > 0.3  # the bound is not vacuous


def test_a_valid_motion_keeps_half_the_margin_between_its_checked_states(across):
    space = spatial_motion.SpatialSpace(across, MARGIN)
    rng = np.random.default_rng(1)
    accepted = 0
    for _ in range(60):
        q1 = rng.uniform(-0.6, 0.6, 12)
        q2 = q1 + rng.normal(0.0, 0.12, 12)
        if space.valid(q1) and space.valid(q2) and space.motion(q1, q2):
            accepted += 1
            assert _worst_along(q1, q2, across, 100) >= 0.5 * MARGIN - 1e-9
    assert accepted >= 10


def test_the_motion_check_fires_on_a_motion_through_an_obstacle_between_valid_states(gate):
    space = spatial_motion.SpatialSpace(gate, 0.005)
    q1, q2 = np.array([0.6, 0.4, 0.0, 0.0]), np.array([-0.6, -0.4, 0.0, 0.0])  # yaw and pitch through straight
    assert space.valid(q1) and space.valid(q2)
    assert _worst_along(q1, q2, gate) < 0.0
    assert not space.motion(q1, q2)
    assert space.motion(q1, 0.5 * q1)  # a motion clear of it passes


def test_a_witness_moved_through_an_obstacle_between_clear_waypoints_is_rejected(across, plan):
    assert spatial_motion.path_clear(across, plan.waypoints, MARGIN)
    steps = np.abs(np.diff(plan.waypoints, axis=0)).sum(axis=1)
    k = int(np.argmax(steps))
    middle = 0.5 * (plan.waypoints[k] + plan.waypoints[k + 1])
    joints, _ = spatial_kinematics.forward(middle, across.robot.b)
    ball = {"center": joints[-3].tolist(), "radius": 0.02}  # on the body mid-edge, away from both waypoints
    moved = SpatialScenario.from_dict({**ACROSS, "obstacles": [*ACROSS["obstacles"], ball]})
    space = spatial_motion.SpatialSpace(moved, MARGIN)
    assert all(space.valid(q) for q in plan.waypoints)  # every waypoint stays clear
    assert _worst_along(plan.waypoints[k], plan.waypoints[k + 1], moved) < 0.0
    assert not spatial_motion.path_clear(moved, plan.waypoints, MARGIN)


def test_the_plan_reaches_the_goal_where_the_local_method_stalls(across, plan):
    assert np.array_equal(plan.waypoints[0], across.start)
    ee = spatial_kinematics.forward(plan.waypoints[-1], across.robot.b)[1]
    assert np.linalg.norm(ee - across.goal) <= ON_GOAL
    assert plan.stats["planner"] == "rrtconnect" and plan.stats["motions_checked"] > 0
    assert plan.length > 0.0


def test_every_edge_of_the_plan_keeps_half_the_margin_at_dense_states(across, plan):
    for q1, q2 in zip(plan.waypoints[:-1], plan.waypoints[1:], strict=True):
        assert _worst_along(q1, q2, across) >= 0.5 * plan.stats["margin"] - 1e-9


def test_the_same_seed_gives_the_same_plan_after_another_plan(across, plan):
    other = spatial_motion.plan_spatial_motion(across, np.asarray(across.start), SETTINGS, seed=1)
    again = spatial_motion.plan_spatial_motion(across, np.asarray(across.start), SETTINGS, seed=0)
    assert np.array_equal(again.waypoints, plan.waypoints)
    assert not np.array_equal(other.waypoints, plan.waypoints)


def test_goal_configurations_put_the_end_effector_on_the_goal_clear(across):
    search = SpatialGoals(across, MARGIN, [np.asarray(across.start)], seed=0)
    found = search.take(4)
    assert len(found) == 4
    for q in found:
        ee = spatial_kinematics.forward(q, across.robot.b)[1]
        assert np.linalg.norm(ee - across.goal) <= 1e-6
        assert _clearance(q, across) >= MARGIN
        assert np.abs(q).max() <= across.robot.working_limit


def test_no_clear_goal_configuration_is_a_planning_error_that_says_so(across):
    tight = {**ACROSS, "goal": {"position": [0.8, -0.35, 0.2]},
             "obstacles": [*ACROSS["obstacles"], {"center": [0.8, -0.35, 0.2 + 0.03 + 0.005 + 0.004], "radius": 0.03}]}
    sc = SpatialScenario.from_dict(tight)  # the end triangle carries the goal: 4 mm from a ball, never 15
    with pytest.raises(PlanningError, match=r"no goal configurations: .* blocked by obstacles\[3\]"):
        spatial_motion.plan_spatial_motion(sc, np.asarray(sc.start), SETTINGS)


def test_a_spent_search_budget_is_a_planning_error_that_says_so(across):
    starved = replace(SETTINGS, motions=1, attempts=1, goals=1)
    stats = {}
    with pytest.raises(PlanningError, match="OMPL rrtconnect found no joint-space path in 1 search of 1 "
                                            "motions checked") as caught:
        spatial_motion.plan_spatial_motion(across, np.asarray(across.start), starved, stats=stats)
    assert "then with 1 more goal configurations" in str(caught.value)  # the widened search ran too
    assert stats["motions_checked"] <= 8 and stats["wall_capped"] == ""


def test_the_wall_time_cap_is_reported_as_such(across):
    stats = {}
    with pytest.raises(PlanningError, match="wall-time cap"):
        spatial_motion.plan_spatial_motion(across, np.asarray(across.start), replace(SETTINGS, wall_cap=1e-9),
                                           stats=stats)
    assert stats["wall_capped"] == "rrtconnect search"


def test_bad_requests_are_refused(across):
    with pytest.raises(ScenarioError, match="motion.planners"):
        spatial_motion.plan_spatial_motion(across, np.asarray(across.start), replace(SETTINGS, planners=("x",)))
    with pytest.raises(PlanningError, match="beyond the working limit"):
        spatial_motion.plan_spatial_motion(across, np.full(12, 2.0), SETTINGS)


def test_a_pose_inside_the_margin_is_planned_from_with_the_clearance_it_has(across):
    q = np.asarray(across.start)
    _, rot, ee, _, _ = spatial_kinematics.kernel(q, across.robot.b)
    ball = {"center": (ee + 0.033 * rot[-1][:, 1]).tolist(), "radius": 0.02}  # 8 mm off the end triangle's plane
    near = SpatialScenario.from_dict({**ACROSS, "obstacles": [*ACROSS["obstacles"], ball]})
    assert _clearance(q, near) == pytest.approx(0.008, abs=1e-9)
    path = spatial_motion.plan_spatial_motion(near, q, SETTINGS)
    assert path.stats["margin"] == pytest.approx(0.9 * 0.008, abs=1e-9)
    assert np.array_equal(path.waypoints[0], q)
    assert _worst_along(path.waypoints[0], path.waypoints[1], near) >= 0.5 * path.stats["margin"] - 1e-9
