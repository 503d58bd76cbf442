"""The straight pose: the singularity task of the daqp and osqp presets, and the diagnosis of `paper` (issue 25.17)."""

import re

import numpy as np
import pytest

from tenseg_sim.config.scenario import Robot, Scenario
from tenseg_sim.control.controller import Controller
from tenseg_sim.errors import ScenarioError
from tenseg_sim.redundancy import Step, StepState, make_solver
from tenseg_sim.redundancy.assembly import DEFAULT_TASKS
from tenseg_sim.redundancy.tasks.singularity import SingularityEscape, alignment
from tenseg_sim.robot import kinematics
from tenseg_sim.sim import simulation

ROBOT = Robot(segments=6, a=0.03, b=0.05)
ESCAPE = Step(tasks=(*DEFAULT_TASKS, SingularityEscape()))


def straight_inward() -> Scenario:
    """n = 6, the straight start (no ``start.q``), the goal straight inward, no obstacles."""
    return Scenario.from_dict({"name": "straight-inward", "robot": {"segments": 6, "a": 0.03, "b": 0.05},
                               "goal": {"position": [0.4, 0.0]}})


def test_the_straight_pose_has_no_first_order_step_inward_and_the_curl_gives_one():
    state = StepState.evaluate(np.zeros(6), ROBOT, np.empty((0, 2)), np.empty(0), dp=(-0.001, 0.0))
    assert alignment(state.ee_jacobian, state.dp) == 0.0
    plain = make_solver("daqp").solve(Step().build(state))
    assert plain.status == "relaxed" and not plain.dq.any()  # minimum motion: stay
    curled = make_solver("daqp").solve(ESCAPE.build(state))
    assert np.linalg.norm(curled.dq) > 1e-3
    assert abs(state.ee_jacobian[1] @ curled.dq) < 1e-6  # in the null space: the tip does not swing sideways
    moved = kinematics.forward(curled.dq, ROBOT.b)[1] - state.ee
    assert moved[0] < -1e-7  # the curl moves the end effector inward (second order)
    solver, steps = make_solver("daqp"), 1
    bent = StepState.evaluate(curled.dq, ROBOT, np.empty((0, 2)), np.empty(0), dp=(-0.001, 0.0))
    while alignment(bent.ee_jacobian, bent.dp) < 0.01 and steps < 30:  # a few steps on, the pose is not singular
        bent = StepState.evaluate(bent.q + solver.solve(ESCAPE.build(bent)).dq, ROBOT, np.empty((0, 2)), np.empty(0),
                                  dp=(-0.001, 0.0))
        steps += 1
    assert steps < 30 and np.array_equal(ESCAPE.build(bent).c, Step().build(bent).c)  # and the task is off


@pytest.mark.parametrize("q, dp", [(np.full(6, 0.2), (0.001, 0.0005)), (np.zeros(6), (0.0, 0.001)),
                                   (np.zeros(6), (0.0, 0.0)), (np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.15]), (-0.001, 0))])
def test_away_from_the_singularity_the_task_changes_nothing(q, dp):
    state = StepState.evaluate(q, ROBOT, np.empty((0, 2)), np.empty(0), dp=dp)
    assert alignment(state.ee_jacobian, state.dp) >= 0.01
    with_task, without = ESCAPE.build(state), Step().build(state)
    assert np.array_equal(with_task.c, without.c) and np.array_equal(with_task.H, without.H)
    assert with_task.minimum_motion  # so the paper's solver still takes the step


def test_compiled_and_python_assembly_agree_at_the_singularity():
    state = StepState.evaluate(np.zeros(6), ROBOT, np.empty((0, 2)), np.empty(0), dp=(-0.001, 0.0))
    assert np.array_equal(ESCAPE.build(state).c, ESCAPE.build_in_python(state).c)
    assert ESCAPE.build(state).c.any()


@pytest.mark.parametrize("key, value, message", [("bend", 0.0, "must be > 0"), ("threshold", 1.0, r"in \(0, 1\)"),
                                                 ("threshold", -0.1, "must be > 0")])
def test_bad_parameters_name_the_field(key, value, message):
    with pytest.raises(ScenarioError, match=f"tasks.singularity.{key}: .*{message}"):
        SingularityEscape(**{key: value})


@pytest.mark.parametrize("preset", ["daqp", "osqp"])
def test_the_local_presets_leave_the_straight_pose_and_reach_the_goal(preset):
    m = simulation.run(straight_inward(), Controller.load(preset)).metrics
    assert m["success"] and m["contacts"] == 0 and m["self_contacts"] == 0, m["reason"]


def test_paper_stays_there_and_says_why_with_shares_that_match_its_step_status():
    m = simulation.run(straight_inward(), Controller.load("paper")).metrics
    assert not m["success"] and m["path_length"] < 1e-3
    assert "the arm is at a singular pose (straight): the end-effector step has no component along the needed " \
           "direction (0.00 mm/rad" in m["reason"]
    steps = sum(m["step_status"].values())
    relaxed = re.search(r"(\d+)% of the steps could not follow the path \(relaxed\)", m["reason"])
    fallback = re.search(r"(\d+)% of the steps fell back from the paper's method to DAQP", m["reason"])
    assert int(relaxed[1]) == round(100 * m["step_status"].get("relaxed", 0) / steps)
    assert int(fallback[1]) == round(100 * m["step_status"]["fallback"] / steps) == 100
