import math
import tomllib

import numpy as np
import pytest

from tenseg_sim.config.scenario import GOAL_REACH_TOL, Scenario
from tenseg_sim.config.settings import RenderSettings
from tenseg_sim.config.spatial_scenario import Capsule, SpatialRobot, SpatialScenario, Sphere, is_spatial
from tenseg_sim.errors import ScenarioError
from tenseg_sim.robot import spatial_kinematics

GOOD = {
    "name": "t",
    "robot": {"kind": "spatial", "segments": 4, "a": 0.03, "b": 0.05},
    "goal": {"position": [0.3, 0.15, 0.1]},
    "obstacles": [{"center": [0.25, 0.25, 0.0], "radius": 0.03},
                  {"from": [0.3, -0.2, -0.1], "to": [0.3, -0.2, 0.1], "radius": 0.02}],
}


def _with(path, value):
    data = {k: (dict(v) if isinstance(v, dict) else [dict(o) for o in v] if isinstance(v, list) else v)
            for k, v in GOOD.items()}
    keys = path.split(".")
    table = data
    for k in keys[:-1]:
        table = table[int(k)] if k.isdigit() else table[k]
    if value is KeyError:
        del table[keys[-1]]
    else:
        table[keys[-1]] = value
    return data


def test_good_scenario_loads_with_defaults_and_obstacle_arrays():
    sc = SpatialScenario.from_dict(GOOD)
    assert sc.start == (0.0,) * 4 and sc.robot.gravity is False and sc.robot.stiffness == 2000.0
    assert isinstance(sc.obstacles[0], Sphere) and isinstance(sc.obstacles[1], Capsule)
    starts, ends, radii = sc.arrays()
    np.testing.assert_array_equal(starts, [[0.25, 0.25, 0.0], [0.3, -0.2, -0.1]])
    np.testing.assert_array_equal(ends, [[0.25, 0.25, 0.0], [0.3, -0.2, 0.1]])  # a sphere: start = end
    np.testing.assert_array_equal(radii, [0.03, 0.02])
    assert sc.check_reachable() is sc


def test_toml_round_trip_is_exact():
    sc = SpatialScenario.from_dict(_with("robot.gravity", True))
    sc = SpatialScenario(sc.name, sc.robot, sc.goal, (0.1, -0.2, 0.3, 1 / 3), sc.obstacles, RenderSettings(320, 240))
    text = sc.to_toml()
    back = SpatialScenario.from_dict(tomllib.loads(text))
    assert back == sc and back.to_toml() == text


def test_shipped_default_loads_and_round_trips():
    sc = SpatialScenario.load("spatial-default")
    assert sc.name == "spatial-default" and sc.robot.segments == 12
    assert SpatialScenario.from_dict(tomllib.loads(sc.to_toml())) == sc


def test_is_spatial_reads_the_robot_kind():
    assert is_spatial(GOOD)
    assert not is_spatial(_with("robot.kind", "planar")) and not is_spatial(_with("robot.kind", KeyError))
    assert not is_spatial({"robot": 3}) and not is_spatial({})


def test_planar_files_may_say_kind_planar_and_only_that():
    planar = {"robot": {"segments": 3, "a": 0.03, "b": 0.05}, "goal": {"position": [0.24, 0.1]}}
    assert Scenario.from_dict({**planar, "robot": {**planar["robot"], "kind": "planar"}}) == Scenario.from_dict(planar)
    with pytest.raises(ScenarioError, match='robot.kind: must be "planar" or "spatial"'):
        Scenario.from_dict({**planar, "robot": {**planar["robot"], "kind": "spherical"}})


@pytest.mark.parametrize(
    ("path", "value", "key", "fragment"),
    [
        ("robot.segments", 0, "robot.segments", "integer >= 1"),
        ("robot.a", math.nan, "robot.a", "finite"),
        ("robot.stiffness", 10.0, "robot.stiffness", "raise stiffness"),
        ("robot.gravity", "yes", "robot.gravity", "true or false"),
        ("robot.kind", "planar", "robot.kind", 'must be "spatial"'),
        ("robot.damping_ratio", 0.5, "robot.damping_ratio", "unknown key"),
        ("goal.position", [0.1, 0.2], "goal.position", "list of 3"),
        ("goal.position", [0.2, math.inf, 0.0], "goal.position[1]", "finite"),
        ("goal.position", [0.3, 0.3, 0.3], "goal.position", "beyond the reach"),
        ("goal.position", [0.02, 0.0, 0.03], "goal.position", "on the fixed base"),
        ("goal.position", [0.25, 0.25, 0.034], "goal.position", "inside obstacles[0] inflated"),
        ("goal.position", [-0.22, 0.0, 0.0], "goal.position", "out of reach"),
        ("obstacles.0.radius", 0.0, "obstacles[0].radius", "> 0"),
        ("obstacles.0.center", [0.05, 0.0, 0.09], "obstacles[0]", "over the base"),
        ("obstacles.0.center", [0.2, 0.0, 0.03], "start.q", "touches obstacles[0]"),
        ("obstacles.1.to", [0.3, -0.2, -0.1], "obstacles[1].to", "must differ from `from`"),
        ("obstacles.1.to", [0.3, 0.1], "obstacles[1].to", "list of 3"),
        ("obstacles.1.center", [0.3, 0.1, 0.0], "obstacles[1].from", "unknown key"),
        ("obstacles.0.size", 1, "obstacles[0].size", "unknown key"),
        ("start", {"q": [0.0, 0.0]}, "start.q", "list of 4"),
        ("start", {"q": [0.0, 0.0, 1.2, 0.0]}, "start.q", "must lie in"),
        ("colour", 1, "colour", "unknown key"),
    ],
)
def test_invalid_field_raises_one_clear_error(path, value, key, fragment):
    with pytest.raises(ScenarioError) as info:
        SpatialScenario.from_dict(_with(path, value)).check_reachable()
    assert info.value.key == key
    assert fragment in str(info.value)


def test_a_start_pose_folded_onto_itself_is_refused():
    robot = SpatialRobot(14, 0.03, 0.05)
    q = np.zeros(14)
    q[::2] = robot.working_limit  # 7 yaw hinges turn by 7 x 55.7 deg > 360 deg: the planar chain curls over
    with pytest.raises(ScenarioError, match="start pose overlaps itself"):
        SpatialScenario("t", robot, (0.3, 0.0, 0.0), tuple(q))


def test_a_goal_only_reached_through_an_obstacle_is_refused():
    """The goal sits at the tip of the nearly straight chain; a ball on the chain's axis blocks every such pose."""
    robot = SpatialRobot(3, 0.03, 0.05)
    data = _with("goal.position", [0.2995, 0.0, 0.0])
    data["robot"] = {"kind": "spatial", "segments": 3, "a": 0.03, "b": 0.05}
    data["obstacles"] = [{"center": [0.27, 0.0, 0.008], "radius": 0.012}]  # over the last triangle
    data["start"] = {"q": [0.0, 0.6, 0.0]}
    sc = SpatialScenario.from_dict(data)
    assert sc.robot == robot
    with pytest.raises(ScenarioError, match="cannot be reached clear: .* touches obstacles.0."):
        sc.check_reachable()


def test_the_clearance_penalised_search_moves_a_touching_pose_on_the_goal_clear():
    """From a pose on the goal that touches a ball, plain least squares stays put; the penalised one gets clear."""
    robot = SpatialRobot(6, 0.03, 0.05)
    q_touch = np.full(6, 0.15)
    joints, goal = spatial_kinematics.forward(q_touch, robot.b)
    link_3 = 0.5 * (joints[2] + joints[3])  # the base centre of its triangles: the pitch one spans z +- a there
    sc = SpatialScenario("t", robot, tuple(goal), (0.0, 0.0, 0.0, 0.4, 0.0, 0.0),
                         (Sphere(tuple(link_3 + [0, 0, 0.04]), 0.015),))
    assert sc.clearance(q_touch)[0][0] < 0
    q, gap = sc._solve(goal, q_touch, penalised=False)
    assert gap < 1e-9 and sc._blocker(q) == "touches obstacles[0]"
    q, gap = sc._solve(goal, q_touch, penalised=True)
    assert gap <= GOAL_REACH_TOL and sc._blocker(q) is None


def test_gravity_refuses_a_start_pose_the_springs_cannot_hold():
    held = SpatialRobot(18, 0.03, 0.05, gravity=True)
    SpatialScenario("t", held, (1.0, 0.5, 0.0))
    with pytest.raises(ScenarioError, match="start.q: the springs cannot hold the start pose .* hinge 2 saturates"):
        SpatialScenario("t", SpatialRobot(19, 0.03, 0.05, gravity=True), (1.0, 0.5, 0.0))
