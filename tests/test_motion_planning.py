"""Whole-body motion planning: validity, the motion bound, plans, and the global strategy."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.settings import MotionPlannerSettings
from tenseg_sim.control.controller import Controller
from tenseg_sim.control.drivers import JointPathDriver, joint_step
from tenseg_sim.errors import PlanningError, ScenarioError
from tenseg_sim.motion import motion_planning
from tenseg_sim.robot import body, geometry, kinematics
from tenseg_sim.sim import simulation
from tenseg_sim.studies.random_scenario import random_scenario

CREEP = Path(__file__).parent / "data" / "creep-20.toml"


def _exact_clearance(q, sc):
    """Independent reference: numpy triangle distances (geometry), and polygon gaps for the self distance."""
    r = sc.robot
    return geometry.body_clearance(q, r.a, r.b, sc.centers, sc.radii).min(), body.self_clearance(q, r.a, r.b)


def test_state_validity_matches_the_exact_clearance():
    sc = Scenario.load(CREEP)
    space = motion_planning._Space(sc, 0.01)
    rng = np.random.default_rng(0)
    lim = sc.robot.working_limit
    verdicts = []
    for _ in range(400):
        q = rng.uniform(-lim, lim, 20) * rng.uniform(0.1, 1.0)
        obstacle, itself = _exact_clearance(q, sc)
        verdicts.append(space.valid(q))
        assert verdicts[-1] == (obstacle >= 0.01 and itself >= 0.01)
    assert 0 < sum(verdicts) < len(verdicts)  # both outcomes were exercised


def test_a_valid_motion_keeps_half_the_margin_everywhere_between_its_checked_states():
    sc = Scenario.load(CREEP)
    space = motion_planning._Space(sc, 0.01)
    rng = np.random.default_rng(1)
    accepted = 0
    for _ in range(150):
        q1 = rng.uniform(-0.5, 0.5, 20) * 0.6
        q2 = q1 + rng.normal(0, 0.08, 20)
        if not (space.valid(q1) and space.valid(q2)) or not space.motion(q1, q2):
            continue
        accepted += 1
        worst = min(_exact_clearance(q1 + t * (q2 - q1), sc)[0] for t in np.linspace(0, 1, 200))
        assert worst >= 0.005 - 1e-9
    assert accepted >= 20


def test_the_motion_check_fires_on_a_motion_through_an_obstacle_between_valid_states():
    sc = Scenario.from_dict({"name": "wall", "robot": {"segments": 3, "a": 0.03, "b": 0.05},
                             "start": {"q": [0.5, 0.3, 0.3]}, "goal": {"position": [0.2, 0.2]},
                             "obstacles": [{"center": [0.28, 0.0], "radius": 0.02}]})
    space = motion_planning._Space(sc, 0.005)
    q1, q2 = np.array([0.5, 0.3, 0.3]), np.array([-0.5, -0.3, -0.3])  # sweeps the tip across the obstacle
    assert space.valid(q1) and space.valid(q2)
    assert min(_exact_clearance(q1 + t * (q2 - q1), sc)[0] for t in np.linspace(0, 1, 200)) < 0
    assert not space.motion(q1, q2)


def test_an_ompl_plan_is_valid_and_ends_on_the_goal():
    sc = Scenario.load(CREEP)
    settings = replace(Controller.load("global").motion, planners=("rrtconnect",))
    path = motion_planning.plan_motion(sc, np.asarray(sc.start), settings)
    assert np.allclose(path.waypoints[0], sc.start)
    _, ee = kinematics.forward(path.waypoints[-1], sc.robot.b)
    assert np.linalg.norm(ee - sc.goal) < 1e-4
    space = motion_planning._Space(sc, path.stats["margin"])
    for q1, q2 in zip(path.waypoints[:-1], path.waypoints[1:], strict=True):
        worst = min(_exact_clearance(q1 + t * (q2 - q1), sc)[0] for t in np.linspace(0, 1, 100))
        assert worst >= 0.5 * path.stats["margin"] - 1e-9
        assert space.motion(q1, q2)
    assert path.stats["goal_configurations"] >= 1


def test_no_clear_goal_configuration_is_a_planning_error_naming_the_obstacle():
    # the goal is reachable clear (the scenario accepts it), but not with a 25 mm margin
    sc = Scenario.from_dict({"name": "pinch", "robot": {"segments": 10, "a": 0.03, "b": 0.05},
                             "goal": {"position": [0.5, 0.3]},
                             "obstacles": [{"center": [0.5, 0.36], "radius": 0.04}]})
    settings = MotionPlannerSettings(margin=0.025)
    with pytest.raises(PlanningError, match=r"with 25 mm of clearance: the best of \d+ attempts comes too close "
                                            r"to obstacles\[0\]") as raised:
        motion_planning.plan_motion(sc, np.asarray(sc.start), settings)
    assert str(raised.value).startswith("tip-following: ") and "; then rrtconnect: " in str(raised.value)  # in order


@pytest.mark.xdist_group("shipped_runs")  # the run tests/test_simulation.py's creep test under global reads too
def test_the_global_strategy_plans_where_the_rollout_predicts_a_stall_and_reaches_the_goal(shipped_run):
    m = shipped_run(CREEP, "global").metrics
    strategy = m["strategy"]
    assert strategy["rollout"]["reached"] is False and "stalled" in strategy["rollout"]["outcome"]
    assert "joint_path" in strategy["drivers"] and strategy["plans"][0]["time_s"] > 0
    assert m["success"] and m["contacts"] == 0 and m["self_contacts"] == 0


def test_the_global_strategy_runs_the_local_method_where_its_rollout_reaches_the_goal():
    m = simulation.run(Scenario.load("default"), "global").metrics
    assert m["strategy"]["rollout"]["reached"] is True
    assert m["strategy"]["drivers"] == ["end_effector"] and "plans" not in m["strategy"]
    assert m["success"] and m["contacts"] == 0


def test_a_search_that_fails_restarts_with_growing_budgets_then_says_what_it_tried():
    # n = 3, seed 2: no collision-free motion reaches the goal (tenseg_sim.motion.feasibility proves it
    # with no margin at all), so every search must fail
    sc = random_scenario(3, 12, 2)
    settings = MotionPlannerSettings(planners=("rrtconnect",), motions=50, attempts=3, growth=2.0)
    stats = {}
    with pytest.raises(PlanningError, match=r"no joint-space path in 3 searches of 50, 100, 200 motions checked \("
                                            r"\d+ states and \d+ motions checked in all.*; no further goal "
                                            r"configuration found"):  # one goal pose exists
        motion_planning.plan_motion(sc, np.asarray(sc.start), settings, stats=stats)
    assert stats["searches"] == 3 and stats["wall_capped"] == ""  # the budget ended them, not the cap


def test_after_the_restarts_fail_one_more_search_also_heads_for_further_goal_configurations(monkeypatch):
    # the first goal configurations lie near the start pose; where the body cannot reach them, one
    # more restart (growth times the last budget) must also aim at new ones, and its plan is returned
    sc = Scenario.load(CREEP)
    settings = replace(Controller.load("global").motion, planners=("rrtconnect",), goals=2)
    calls, real = [], motion_planning.ompl_search

    def first_fails(run, q_from, goals, budgets, *rest):
        calls.append(([g.copy() for g in goals], list(budgets)))
        if len(calls) == 1:
            raise PlanningError("OMPL rrtconnect found no joint-space path (stand-in)")
        return real(run, q_from, goals, budgets, *rest)

    monkeypatch.setattr(motion_planning, "ompl_search", first_fails)
    path = motion_planning.plan_motion(sc, np.asarray(sc.start), settings)
    (first, budgets), (widened, last) = calls
    m = settings.motions
    assert len(first) == 2 and budgets == [m, 3 * m, 9 * m]
    assert len(widened) == 4 and all(np.array_equal(a, b) for a, b in zip(first, widened[:2], strict=True))
    assert last == [27 * m] and path.stats["goal_configurations"] == 4
    _, ee = kinematics.forward(path.waypoints[-1], sc.robot.b)
    assert np.linalg.norm(ee - sc.goal) < 1e-4


def test_goal_configurations_drawn_in_turns_are_the_ones_drawn_at_once():
    sc = Scenario.load(CREEP)
    settings = MotionPlannerSettings()
    search = motion_planning.goal_configurations(sc, settings)
    turns = search.take(2) + search.take(2)
    at_once = motion_planning.goal_configurations(sc, settings).take(4)
    assert len(turns) == 4 and all(np.array_equal(a, b) for a, b in zip(turns, at_once, strict=True))


def test_search_settings_are_validated():
    with pytest.raises(ScenarioError, match="motion.attempts"):
        MotionPlannerSettings(attempts=0)
    with pytest.raises(ScenarioError, match="motion.growth"):
        MotionPlannerSettings(growth=0.5)
    with pytest.raises(ScenarioError, match=r"motion.motions: must be an integer, got float 2.0"):
        MotionPlannerSettings(motions=2.0)  # a budget of work, not of seconds
    with pytest.raises(ScenarioError, match=r"motion.seed: must be >= 0"):
        MotionPlannerSettings(seed=-1)
    with pytest.raises(ScenarioError, match=r"motion.wall_cap: must be > 0"):
        MotionPlannerSettings(wall_cap=0.0)


def test_a_pose_held_at_the_working_limit_plans_and_one_beyond_it_is_refused():
    # a reference held at a limit exceeds it by rounding; OMPL refuses a start outside its bounds
    sc = Scenario.load("free")
    lim = sc.robot.working_limit
    q = np.asarray(sc.start, dtype=float).copy()
    q[-1] = lim + 1e-13
    path = motion_planning.plan_motion(sc, q, MotionPlannerSettings())
    assert np.abs(path.waypoints).max() <= lim and np.allclose(path.waypoints[0], q)
    q[-1] = lim + 0.01
    with pytest.raises(PlanningError, match="0.01 rad beyond the working limit"):
        motion_planning.plan_motion(sc, q, MotionPlannerSettings())


def test_a_joint_path_is_timed_by_the_exact_travel_of_its_fastest_point_not_by_the_bound():
    ctl = Controller.load("global")
    robot = Scenario.load(CREEP).robot
    rng = np.random.default_rng(3)
    waypoints = rng.uniform(-0.3, 0.3, (4, robot.segments))
    driver = JointPathDriver(waypoints, robot, joint_step(ctl.step), ctl.loop, ctl.loop.rate)
    # independent reference: every straight motion sampled 2000 times, exact vertex displacements summed
    exact = bound = 0.0
    for q1, q2 in zip(waypoints[:-1], waypoints[1:], strict=True):
        states = q1 + np.linspace(0.0, 1.0, 2001)[:, None] * (q2 - q1)
        exact += sum(body.displacements(p, q, robot.a, robot.b).max() for p, q in zip(states[:-1], states[1:],
                                                                                          strict=True))
        bound += np.abs(q2 - q1) @ body.levers(robot.segments, robot.a, robot.b)
    assert driver.remaining() == pytest.approx(exact, rel=1e-3)
    assert driver.remaining() < 0.5 * bound  # the bound overstates a 20-segment chain's travel
    assert np.allclose(driver.targets[0], waypoints[0]) and np.allclose(driver.targets[-1], waypoints[-1])
    steps = np.array([body.displacements(p, q, robot.a, robot.b).max()
                      for p, q in zip(driver.targets[:-1], driver.targets[1:], strict=True)])
    assert steps.max() <= ctl.loop.ee_step * (1 + 1e-6)


def test_the_joint_path_target_moves_at_the_loop_speed_not_a_sample_per_step():
    """The target travels ``speed h`` per step (ramped), interpolated between samples, never a whole sample."""
    ctl = Controller.load("global")
    robot = Scenario.load(CREEP).robot
    waypoints = np.random.default_rng(4).uniform(-0.3, 0.3, (3, robot.segments))
    driver = JointPathDriver(waypoints, robot, joint_step(ctl.step), ctl.loop, ctl.loop.rate)

    class Following:  # a reference that is always on the target
        q = waypoints[0]

    moved, h = [], 1.0 / ctl.loop.rate
    for _ in range(400):
        _, target = driver.command(Following, 1.0)
        moved.append(body.displacements(Following.q, target, robot.a, robot.b).max())
        Following.q = target
    moved = np.array(moved)
    assert moved.max() <= ctl.loop.speed * h * (1 + 1e-6) < ctl.loop.ee_step
    assert moved[-50:].mean() == pytest.approx(ctl.loop.speed * h, rel=0.05)  # at full speed after the ramp
    assert driver.progress() == pytest.approx(400 * ctl.loop.speed * h - ctl.loop.speed ** 2 / (2 * ctl.loop.accel),
                                              rel=0.05)


def test_the_wall_time_cap_ends_tip_following_and_the_searches_and_says_so():
    sc = random_scenario(5, 6, 3)  # OMPL plans it within its budget (tests/test_determinism.py)
    settings = MotionPlannerSettings(wall_cap=1e-9)
    stats = {}
    with pytest.raises(PlanningError) as caught:
        motion_planning.plan_motion(sc, np.asarray(sc.start), settings, stats=stats)
    said = str(caught.value)
    cap = "stopped by the wall-time cap of 1e-09 s (motion.wall_cap), not by its work budget"
    assert f"OMPL rrtconnect found no joint-space path in 1 of 3 searches of 2000, 6000, 18000 motions checked, " \
           f"{cap}" in said
    assert said.startswith(f"tip-following: tip-following {cap}")  # the planners in the order tried
    assert "; then rrtconnect: OMPL rrtconnect" in said
    assert stats["wall_capped"] == "tip-following" and stats["tip_advances"] == 0
