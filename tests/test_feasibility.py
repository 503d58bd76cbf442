"""The infeasibility proof of short chains: it fires where no motion exists, never where one does."""

import numpy as np
import pytest
from scipy import ndimage

from tenseg_sim.config.scenario import Obstacle, Robot, Scenario
from tenseg_sim.config.settings import MotionPlannerSettings
from tenseg_sim.errors import PlanningError, ScenarioError
from tenseg_sim.motion import feasibility, motion_planning
from tenseg_sim.robot import body, kinematics
from tenseg_sim.studies.random_scenario import random_scenario

MARGIN = 0.005
TOLERANCE = 0.005


def test_an_obstacle_across_the_distal_links_sweep_makes_the_task_infeasible():
    robot = Robot(2, 0.03, 0.05)
    _, goal = kinematics.forward([0.0, 0.9], robot.b)
    barred = Scenario("barred", robot, tuple(goal), (0.0, -0.9), (Obstacle((0.2, 0.0), 0.01),))
    start = np.array([0.0, -0.9])
    proof = feasibility.certify(barred, start, MARGIN, TOLERANCE)
    assert proof.infeasible
    assert "no motion keeping 5.0 mm of clearance comes within 5 mm of the goal" in str(proof)
    # brute force: the configurations of a fine grid that keep the margin, 8-connected; none near the goal is
    # connected to the start (not a proof, only an independent look at the same question)
    grid = np.linspace(-robot.working_limit, robot.working_limit, 151)
    keeps = np.array([[body.clearance([x, y], robot.a, robot.b, barred.centers, barred.radii) >= MARGIN
                       for y in grid] for x in grid])
    near = np.array([[np.linalg.norm(kinematics.forward([x, y], robot.b)[1] - goal) < TOLERANCE for y in grid]
                     for x in grid])
    labels, _ = ndimage.label(keeps, structure=np.ones((3, 3)))
    assert (keeps & near).any() and not (labels[keeps & near] == labels[75, np.argmin(np.abs(grid + 0.9))]).any()
    free = Scenario("free", robot, tuple(goal), (0.0, -0.9), ())
    assert not feasibility.certify(free, start, MARGIN, TOLERANCE).infeasible


def _witnessed(n: int, seed: int) -> tuple[Scenario, np.ndarray]:
    """A cluttered task whose goal ends a known valid motion: a random walk checked by ``motion_clear``."""
    rng = np.random.default_rng(seed)
    robot = Robot(n, 0.03, 0.05)
    lim = robot.working_limit
    centers = rng.uniform(-robot.reach, robot.reach, (40, 2))
    centers = centers[np.linalg.norm(centers, axis=1) > 3 * robot.body_radius + 0.02][:8]
    q = np.zeros(n)
    centers = np.array([c for c in centers if body.clearance(q, robot.a, robot.b, c[None], [0.02]) > 2 * MARGIN]
                       ).reshape(-1, 2)
    radii = np.full(len(centers), 0.02)
    start = q.copy()
    for _ in range(60):
        step = np.clip(q + rng.normal(0, 0.15, n), -lim, lim)
        if body.motion_clear(q, step, robot.a, robot.b, centers, radii, MARGIN, MARGIN):
            q = step
    _, goal = kinematics.forward(q, robot.b)
    obstacles = tuple(Obstacle(tuple(c), float(r)) for c, r in zip(centers, radii, strict=True))
    return Scenario(f"witnessed-{n}-{seed}", robot, tuple(goal), tuple(start), obstacles), start


@pytest.mark.parametrize(("n", "seed"), [(2, 1), (2, 2), (3, 3), (3, 4), (3, 5)])
def test_a_task_with_a_known_motion_is_never_called_infeasible(n, seed):
    scenario, start = _witnessed(n, seed)
    _, ee = kinematics.forward(start, scenario.robot.b)
    assert len(scenario.obstacles) >= 3 and np.linalg.norm(ee - scenario.goal) > 0.02  # a real task
    proof = feasibility.certify(scenario, start, MARGIN, TOLERANCE)
    assert not proof.infeasible
    assert proof.goal_cells > 0 and proof.start_component > 0


def test_a_short_chain_that_cannot_reach_its_goal_is_proven_infeasible_by_the_planner():
    scenario = random_scenario(3, 12, 3)  # of the 3-50 sweep: OMPL failed in 26 s with 262,369 states
    start = np.asarray(scenario.start, dtype=float)
    assert feasibility.certify(scenario, start, 0.0, TOLERANCE).infeasible  # not even touching allowed
    settings = MotionPlannerSettings(planners=("rrtconnect",), motions=500, attempts=1)
    with pytest.raises(PlanningError, match=r"^rrtconnect: no motion keeping 15\.0 mm of clearance .* the task is "
                                            r"infeasible at this margin; OMPL rrtconnect found no joint-space path"):
        motion_planning.plan_motion(scenario, start, settings)


def test_longer_chains_are_not_certified():
    scenario = random_scenario(5, 4, 0)
    assert feasibility.certify(scenario, np.asarray(scenario.start, dtype=float), MARGIN, TOLERANCE) is None


@pytest.mark.parametrize(("q", "margin", "field"), [
    ([0.0, 0.0], MARGIN, "q_from"), ([np.nan, 0.0, 0.0], MARGIN, "q_from"), ([2.0, 0.0, 0.0], MARGIN, "q_from"),
    ([0.0] * 3, -0.01, "margin")])
def test_bad_input_names_the_field(q, margin, field):
    scenario = random_scenario(3, 12, 3)
    with pytest.raises(ScenarioError, match=rf"^{field}"):
        feasibility.certify(scenario, np.array(q), margin, TOLERANCE)


def test_a_finer_cover_is_tried_only_where_the_coarser_one_proves_nothing(monkeypatch):
    scenario = random_scenario(3, 12, 3)  # infeasible at 15 mm: proven by 31 cells per joint, not by 21
    start, margin = np.asarray(scenario.start, dtype=float), 0.015
    monkeypatch.setitem(feasibility.CELLS, 3, (21,))
    coarse = feasibility.certify(scenario, start, margin, TOLERANCE)
    assert not coarse.infeasible and coarse.cells == 21
    monkeypatch.setitem(feasibility.CELLS, 3, (21, 31, 41))
    refined = feasibility.certify(scenario, start, margin, TOLERANCE)
    assert refined.infeasible and refined.cells == 31  # stops at the first cover that proves it
    witnessed, q = _witnessed(3, 4)
    assert feasibility.certify(witnessed, q, MARGIN, TOLERANCE).cells == 41  # feasible: the finest, no proof


@pytest.mark.parametrize(("n", "cells"), [(1, 301), (2, 61), (3, 17), (4, 9)])
def test_the_cells_are_those_of_the_configuration_clearance_of_each_centre(n, cells):
    """The row-wise classification (the last link added per cell) against the per-cell definition, exactly."""
    robot = Robot(n, 0.045, 0.05)  # wide triangles: links two apart come within 5-10 cm as the joints fold
    angles = np.linspace(0.3, 1.8, 4)  # disks on one side, where some cells' links meet them
    far = 0.6 * robot.reach + 0.02
    centers = np.array([(0.05 + far * np.cos(t), far * np.sin(t)) for t in angles])
    radii = np.full(angles.size, 0.02)
    h, floors, radius = 2.0 * robot.working_limit / cells, (0.01, 0.08), 0.05  # some cells fail each floor
    goal = kinematics.forward(np.full(n, -robot.working_limit + (cells // 4 + 0.5) * h), robot.b)[1]  # a free cell's
    opened, near = feasibility._classify(n, cells, robot.working_limit, h, robot.a, robot.b, centers, radii, goal,
                                         *floors, radius)
    axes = [-robot.working_limit + (np.arange(cells) + 0.5) * h] * n
    cap = max(floors) + 1.0
    for flat, q in enumerate(np.array(np.meshgrid(*axes, indexing="ij")).reshape(n, -1).T):
        obstacle, itself = body.configuration_clearance(q, robot.a, robot.b, centers, radii, cap)
        keeps = obstacle >= floors[0] and itself >= floors[1]
        assert opened[flat] == keeps
        assert near[flat] == (keeps and np.hypot(*(kinematics.forward(q, robot.b)[1] - goal)) <= radius)
    assert 0 < opened.sum() < opened.size and near.any()
