"""Gate passing: issue 25's curled start behind a gate, crossed proximal joints first, checked independently."""

import numpy as np
import pytest
from test_benchmark import _clearances, _dense

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.settings import MotionPlannerSettings
from tenseg_sim.errors import PlanningError
from tenseg_sim.motion import gate_passing, motion_planning
from tenseg_sim.motion.budget import WallCap
from tenseg_sim.robot import body, kinematics
from tenseg_sim.sim import simulation
from tenseg_sim.sim.resolve import resolve

#: Issue 25's ``curled10``: every hinge at 0.55 rad, the goal beyond the gate between joint 1 and obstacles[0].
CURLED10 = {"name": "curled10", "robot": {"segments": 10, "a": 0.03, "b": 0.05}, "start": {"q": [0.55] * 10},
            "goal": {"position": [0.55, -0.35]},
            "obstacles": [{"center": [0.38, 0.12], "radius": 0.05}, {"center": [0.15, -0.3], "radius": 0.05}]}
SETTINGS = MotionPlannerSettings(planners=("gate-passing",))


@pytest.fixture(scope="module")
def curled():
    return Scenario.from_dict(CURLED10)


@pytest.fixture(scope="module")
def plan(curled):
    return motion_planning.plan_motion(curled, np.asarray(curled.start, dtype=float), SETTINGS)


def _sides(q, sc):
    """Signed distances of the body points (joints 2 .. n, tip) from the line of joint 1 and obstacles[0] [m]."""
    origin = np.array([sc.robot.b, 0.0])
    axis = sc.centers[0] - origin
    normal = np.array([-axis[1], axis[0]]) / np.linalg.norm(axis)
    return (kinematics.forward(q, sc.robot.b)[0][1:] - origin) @ normal


def test_the_gate_is_the_line_with_the_tip_and_the_goal_on_opposite_sides(curled):
    # both lines part the curl from the goal; the gate to obstacles[0] is the nearer to the body
    assert gate_passing.gates(curled, np.asarray(curled.start, dtype=float)) == [0, 1]
    beside = Scenario.from_dict({**CURLED10, "goal": {"position": [-0.3, 0.4]}})  # the start's side of both lines
    assert gate_passing.gates(beside, np.asarray(beside.start, dtype=float)) == []
    with pytest.raises(PlanningError, match="no obstacle's line from joint 1 has the end effector and the goal"):
        motion_planning.plan_motion(beside, np.asarray(beside.start, dtype=float), SETTINGS)


def test_gate_passing_draws_the_curled_body_through_the_gate_to_the_goal_keeping_the_margin(curled, plan):
    r, w = curled.robot, plan.waypoints
    assert plan.stats["planner"] == "gate-passing" and plan.stats["gate"] == "obstacles[0]"
    assert np.allclose(w[0], curled.start) and np.abs(w).max() <= r.working_limit
    assert np.linalg.norm(kinematics.forward(w[-1], r.b)[1] - curled.goal) <= 1e-4  # RRT-Connect ends on the goal
    start_side = np.sign(_sides(w[0], curled))
    assert np.all(start_side == start_side[0])  # the whole curl on one side of the gate line ...
    assert np.all(np.sign(_sides(w[-1], curled)) != start_side[0])  # ... and the goal pose on the other
    obstacle, itself = _clearances(_dense(w, r), r, curled.centers, curled.radii)
    margin = plan.stats["margin"]
    assert obstacle >= 0.5 * margin - 1e-4 and itself >= 0.5 * margin - 1e-4  # numpy triangles, dense states


def test_every_keyframe_keeps_the_cushion_and_draws_one_more_body_point_across(curled, plan):
    r = curled.robot
    frames = gate_passing.keyframes(curled, np.asarray(curled.start, dtype=float), 0, plan.stats["margin"], 0,
                                    WallCap(60.0))
    assert len(frames) == r.segments + 1 == plan.stats["keyframes"] + 1
    for k, q in enumerate(frames[1:], start=1):
        obstacle, itself = body.configuration_clearance(q, r.a, r.b, curled.centers, curled.radii)
        assert min(obstacle, itself) >= plan.stats["margin"] + gate_passing.CUSHION - 1e-9
        s = _sides(q, curled)
        assert np.all(s[:k] <= -gate_passing.SIDE + 1e-6) and np.all(s[k:] >= gate_passing.SIDE - 1e-6)


def test_rrt_connect_joins_two_keyframes_whose_straight_motion_fails_the_check(curled, plan, monkeypatch):
    real, calls = motion_planning._Space.motion, []

    def first_fails(space, q1, q2):  # the first motion checked, keyframe 0 -> 1, is refused
        calls.append((q1, q2))
        return len(calls) > 1 and real(space, q1, q2)

    monkeypatch.setattr(motion_planning._Space, "motion", first_fails)
    joined = motion_planning.plan_motion(curled, np.asarray(curled.start, dtype=float), SETTINGS)
    assert np.allclose(calls[0][0], curled.start)
    assert joined.stats["searches"] == plan.stats["searches"] + 1  # one search for the join, the tail's as before
    r = curled.robot
    obstacle, itself = _clearances(_dense(joined.waypoints, r), r, curled.centers, curled.radii)
    assert min(obstacle, itself) >= 0.5 * plan.stats["margin"] - 1e-4


def test_a_keyframe_that_keeps_no_cushion_ends_gate_passing(curled, monkeypatch):
    monkeypatch.setattr(gate_passing, "_keyframe", lambda *args: None)
    with pytest.raises(PlanningError, match=r"gate passing between joint 1 and obstacles\[0\]: no configuration with "
                                            r"1 of 10 body points across keeps 18 mm of clearance"):
        motion_planning.plan_motion(curled, np.asarray(curled.start, dtype=float), SETTINGS)


def test_the_global_preset_tries_gate_passing_after_tip_following_and_rrt_connect():
    from tenseg_sim.control.controller import Controller

    assert Controller.load("global").motion.planners == ("tip-following", "rrtconnect", "gate-passing")


def test_the_closed_loop_follows_the_gate_passing_plan_to_the_goal_without_contact(curled):
    # the global preset's planners before gate passing fail here (docs/global-layer.md); skipped to save their 60 s
    sc, ctl = resolve(curled, "global", [("motion.planners", ["gate-passing"])])
    m = simulation.run(sc, ctl).metrics
    assert [p["planner"] for p in m["strategy"]["plans"]] == ["gate-passing"]
    assert m["success"] and m["contacts"] == 0 and m["self_contacts"] == 0 and m["snap_throughs"] == 0
