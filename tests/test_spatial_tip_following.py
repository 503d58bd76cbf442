"""Tip-following in 3D: the core puts the body on its path; the planner slides a chain into a benchmark tube."""

from dataclasses import replace

import numpy as np
import pytest
from test_spatial_simulation import ACROSS

from tenseg_sim.config.settings import MotionPlannerSettings
from tenseg_sim.config.spatial_scenario import SpatialScenario
from tenseg_sim.control.controller import Controller
from tenseg_sim.errors import PlanningError
from tenseg_sim.motion import spatial_motion, spatial_tip_following
from tenseg_sim.robot import spatial_body, spatial_kinematics
from tenseg_sim.sim import spatial_simulation
from tenseg_sim.studies.spatial_benchmark import SPATIAL_CATEGORIES

pytestmark = pytest.mark.xdist_group("spatial")

SETTINGS = MotionPlannerSettings()  # the global preset's: tip-following, then RRT-Connect
MARGIN = SETTINGS.margin


@pytest.fixture(scope="module")
def tube():
    """The first benchmark tube (wide) and its lattice path."""
    sc = SPATIAL_CATEGORIES["tube"].make(0).scenario
    return sc, spatial_simulation.plan(sc, Controller.load("global")).points


def test_the_core_puts_the_tip_and_the_joints_behind_it_on_a_straight_path():
    """A bent chain, its tip path the straight chain's axis: one solve puts the tip and every held joint on it."""
    n, b = 6, 0.05
    q0 = 0.1 * np.random.default_rng(0).uniform(-1.0, 1.0, n)
    path = spatial_tip_following.TipPath(np.array([[2 * b, 0.0, 0.0], [2 * b * n, 0.0, 0.0]]))
    tip, rows, targets = spatial_tip_following.behind(path.at, path.length, 0.0, n, b)
    assert rows == [5, 4, 3, 2, 1]  # joint 1 (x = b) lies before the path: free
    assert np.allclose(targets[:, 0], 2 * b * n - b - 2 * b * np.arange(5)) and np.allclose(tip, [2 * b * n, 0, 0])
    q = spatial_tip_following.slide(q0, tip, rows, targets, b, 1.0)
    joints, ee = spatial_kinematics.forward(q, b)
    assert np.linalg.norm(ee - tip) < 1e-3 and np.linalg.norm(joints[rows] - targets, axis=1).max() < 2e-3
    assert np.abs(q).max() < 0.02 < np.abs(q0).max()
    bent = np.array([[0.5, 0.0, 0.0], [0.55, 0.05, 0.02], [0.6, 0.1, 0.05]])
    tip, rows, targets = spatial_tip_following.behind(spatial_tip_following.TipPath(bent).at, 0.1, 0.0, n, b)
    assert rows == [5] and len(targets) == 1  # only the joint whose place lies on the path is held


def test_tip_following_slides_the_body_into_the_tube_clear_where_rrt_connect_alone_does_not(tube):
    """From the start along the lattice path into the first benchmark tube: every waypoint and every state in
    between keeps the margin (the advancement) and half of it at dense states (GJK, independent)."""
    sc, points = tube
    stats = {}
    path = spatial_motion.plan_spatial_motion(sc, np.asarray(sc.start), SETTINGS, 0, stats, tip_path=points)
    assert stats["planner"] == "tip-following"
    ee = spatial_kinematics.forward(path.waypoints[-1], sc.robot.b)[1]
    assert np.linalg.norm(ee - np.asarray(sc.goal)) <= spatial_tip_following.ARRIVAL
    assert spatial_motion.path_clear(sc, path.waypoints, MARGIN)
    r = sc.robot
    for q1, q2 in zip(path.waypoints[:-1], path.waypoints[1:], strict=True):  # independent: GJK at dense states
        for t in np.linspace(0.0, 1.0, 40):
            q = q1 + t * (q2 - q1)
            assert spatial_body.clearance(q, r.a, r.b, *sc.arrays()) >= 0.5 * MARGIN
    # RRT-Connect alone, with several times the motion checks tip-following made, finds no path (with the
    # default budgets it took 34,639 motion checks and 193 s where tip-following took 173 and 8 s)
    assert stats["motions_checked"] < 250
    alone = replace(SETTINGS, planners=("rrtconnect",), motions=500, attempts=1, goals=1)
    with pytest.raises(PlanningError, match="OMPL rrtconnect found no joint-space path in 1 search of 500 motions"):
        spatial_motion.plan_spatial_motion(sc, np.asarray(sc.start), alone, 0)


def test_without_an_end_effector_path_tip_following_says_so_and_rrt_connect_plans():
    across = SpatialScenario.from_dict(ACROSS)
    stats = {}
    path = spatial_motion.plan_spatial_motion(across, np.asarray(across.start), SETTINGS, 0, stats)
    assert stats["planner"] == "rrtconnect" and stats["tip_following"] == "no end-effector path to follow"
    assert spatial_motion.path_clear(across, path.waypoints, MARGIN)
