"""Tip-following: narrow corridors the paper's disk cover closes, checked by an independent exact reference."""

import numpy as np
import pytest
from test_benchmark import _clearances, _dense

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.settings import MotionPlannerSettings
from tenseg_sim.errors import PlanningError, ScenarioError
from tenseg_sim.motion import motion_planning, tip_following
from tenseg_sim.path import planning
from tenseg_sim.robot import kinematics
from tenseg_sim.sim import simulation
from tenseg_sim.studies import benchmark

MARGIN = 0.015
STEPS = MotionPlannerSettings().tip_steps


@pytest.fixture(scope="module")
def narrow_case():
    """A corridor narrower than the disk-cover width (success benchmark, corridor seed 8), made once."""
    case = benchmark.CATEGORIES["corridor"].make(8)
    assert case.facts["narrow"] and case.facts["width_ratio"] < 1.0
    return case


@pytest.fixture(scope="module")
def narrow(narrow_case):
    return narrow_case.scenario


def test_tip_following_threads_a_corridor_the_disk_cover_closes(narrow):
    with pytest.raises(PlanningError):  # no end-effector path among the paper's inflated circles
        planning.plan(narrow)
    waypoints = tip_following.follow_tip(narrow, np.asarray(narrow.start, dtype=float), MARGIN, STEPS)
    r = narrow.robot
    assert np.allclose(waypoints[0], narrow.start)
    assert np.abs(waypoints).max() <= r.working_limit
    tip = kinematics.forward(waypoints[-1], r.b)[1]
    assert np.linalg.norm(tip - narrow.goal) <= tip_following.ARRIVAL
    obstacle, itself = _clearances(_dense(np.array(waypoints), r), r, narrow.centers, narrow.radii)
    assert obstacle >= 0.5 * MARGIN - 1e-4 and itself >= 0.5 * MARGIN - 1e-4  # numpy triangles, dense states


def test_a_step_that_leaves_the_margin_ends_tip_following(narrow, monkeypatch):
    flipped = -np.asarray(narrow.start, dtype=float)  # the body swung to the other side: through the walls
    monkeypatch.setattr(tip_following, "_solve", lambda *args: flipped)
    with pytest.raises(PlanningError, match=r"tip-following left the margin 15\.0 mm 0\.000 m along"):
        tip_following.follow_tip(narrow, np.asarray(narrow.start, dtype=float), MARGIN, STEPS)


def test_the_tip_path_keeps_the_tip_clear_and_runs_along_the_middle(narrow, narrow_case):
    r = narrow.robot
    path = tip_following.tip_path(narrow, kinematics.forward(narrow.start, r.b)[1], MARGIN)
    gap = (np.linalg.norm(path[:, None] - narrow.centers[None], axis=2) - narrow.radii - r.a).min(axis=1)
    assert gap.min() >= MARGIN - 1e-4
    half = 0.5 * (narrow_case.facts["width"] - 2 * r.a)  # free half-width at the tip
    assert np.median(gap[-200:]) > 0.6 * half  # deep in the corridor it is near the middle, not on a wall


def test_plan_motion_tries_tip_following_first_then_ompl(narrow, monkeypatch):
    path = motion_planning.plan_motion(narrow, np.asarray(narrow.start), MotionPlannerSettings())
    assert path.stats["planner"] == "tip-following"

    def fail(*args):
        raise PlanningError("tip-following left the margin (test)")

    sc = Scenario.load("free")
    monkeypatch.setattr(tip_following, "follow_tip", fail)
    path = motion_planning.plan_motion(sc, np.asarray(sc.start), MotionPlannerSettings())
    assert path.stats["planner"] == "rrtconnect" and "(test)" in path.stats["tip_following"]


def test_the_global_preset_reaches_the_goal_through_the_narrow_corridor_without_contact(narrow):
    m = simulation.run(narrow, "global").metrics
    assert [p["planner"] for p in m["strategy"]["plans"]] == ["tip-following"]
    assert m["success"] and m["contacts"] == 0 and m["self_contacts"] == 0 and m["snap_throughs"] == 0


def test_tip_following_stops_when_its_budget_of_advances_is_spent(narrow):
    stats = {}
    with pytest.raises(PlanningError, match=r"tip-following spent its budget of 3 advances 0\.0\d\d m along the"):
        tip_following.follow_tip(narrow, np.asarray(narrow.start, dtype=float), MARGIN, 3, stats=stats)
    assert stats["tip_advances"] == 3


def test_tip_following_settings_are_validated():
    with pytest.raises(ScenarioError, match="motion.planners: must be a non-empty list"):
        MotionPlannerSettings(planners=())
    with pytest.raises(ScenarioError, match="motion.tip_steps"):
        MotionPlannerSettings(tip_steps=0)


def test_joint_space_planners_are_one_registry_named_by_the_preset():
    from tenseg_sim.sim.resolve import resolve

    assert list(motion_planning.PLANNERS) == ["tip-following", "rrtconnect", "bkpiece", "kpiece", "bitstar",
                                              "gate-passing"]
    _, ctl = resolve("free", "global", [("motion.planners", ["bkpiece"])])
    assert ctl.motion.planners == ("bkpiece",)
    with pytest.raises(ScenarioError, match=r"^--set: motion.planners: unknown planner 'rrt'; allowed: tip-following"):
        resolve("free", "global", [("motion.planners", ["tip-following", "rrt"])])
    with pytest.raises(ScenarioError, match=r"unknown planner .prm."):  # its roadmap thread deadlocks: refused
        resolve("free", "global", [("motion.planners", ["prm"])])
