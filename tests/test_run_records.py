"""What a run records and reports: the hold in the trajectory, the goal tolerance, the diagnosis of a stop."""

import numpy as np

from tenseg_sim.sim import simulation
from tenseg_sim.sim.resolve import resolve


def test_the_braking_and_the_hold_are_recorded_one_row_a_control_period():
    """Bug: trajectory.csv jumped from the stop to the end of the hold (6.58 s to 7.08 s), so the video froze."""
    # stopped mid-motion: it brakes, then holds
    sc, ctl = resolve("free", "daqp", {"segments": 6, "goal.position": [0.45, -0.2], "loop.timeout": 0.6})
    result = simulation.run(sc, ctl)
    tr, h = result.trajectory.arrays(), 1.0 / ctl.loop.rate
    assert result.metrics["reason"].startswith("timeout")
    assert np.allclose(np.diff(tr["t"]), h) and np.isclose(tr["t"][-1], result.metrics["sim_time"])
    held = tr["t"] > 0.6 + 1e-9
    assert held.sum() >= round(ctl.loop.hold_time / h) and set(tr["status"][held]) == {""}
    assert np.abs(np.diff(tr["q"][held], axis=0)).max() > 0  # the body moves while it brakes and settles
    assert (tr["phase"] == np.where(held, "hold", "loop")).all()
    from tenseg_sim.outputs import render  # the video's overlay gives the outcome through the hold

    goal, first = np.asarray(sc.goal), int(np.argmax(held))
    assert render.status_lines(tr, result.metrics, goal, first - 2)[1] == "running"
    assert all(render.status_lines(tr, result.metrics, goal, i)[1].startswith("stopped: timeout")
               for i in (first - 1, first, len(held) - 1))


def test_a_distance_at_the_tolerance_is_within_it_whatever_its_last_bit():
    """Bug: final_error 0.0050000000000000044 against goal_tolerance 0.005 failed the goal test."""
    from tenseg_sim.config.settings import LoopSettings, within

    loop = LoopSettings(goal_tolerance=0.005)
    assert loop.within_goal(0.0050000000000000044) and loop.within_goal(0.005) and within(0.3 - 0.1, 0.2)
    assert not loop.within_goal(0.005 + 1e-6) and not within(0.2 + 1e-8, 0.2)


def test_time_to_goal_and_assert_reaches_goal_use_the_same_closed_tolerance():
    from tenseg_sim.config.scenario import Robot, Scenario
    from tenseg_sim.config.settings import LoopSettings
    from tenseg_sim.sim.recorder import Recorder
    from tenseg_sim.testing import assert_reaches_goal

    rec = Recorder(Scenario.for_robot(Robot(3, 0.03, 0.05)))
    rec.observed(1.0, 0.0, 0.0050000000000000044, LoopSettings(goal_tolerance=0.005))
    assert rec.time_to_goal == 1.0
    result = simulation.run(*resolve("free", "daqp", {"segments": 4, "goal.position": [0.3, 0.2]}))
    error = result.metrics["final_error"]
    assert_reaches_goal(result, tolerance=float(np.nextafter(error, 0.0)))  # one ulp below: rounding


def test_pinv_is_not_said_to_be_held_back_by_rows_it_does_not_enforce(shipped_run):
    """Bug: pinv's diagnosis said "held back by obstacles[1]", though pinv enforces no obstacle rows."""
    m = shipped_run("narrow-gap", "pinv").metrics
    assert not m["success"] and "held back" not in m["reason"] and "the pinv solver enforces no rows" in m["reason"]
    diagnosis = m["diagnosis"]
    assert diagnosis["active_rows"] == {} and diagnosis["chronology"][-1]["event"].startswith("stopped: no progress")


def test_a_failed_global_run_gives_one_line_and_the_attempts_in_order_in_the_diagnosis():
    """Bug: the reason was about 700 characters, the planners' attempts in reverse order."""
    from tenseg_sim.control.controller import Controller
    from tenseg_sim.control.diagnosis import diagnose
    from tenseg_sim.control.reference import Reference
    from tenseg_sim.redundancy import make_solver

    sc, ctl = resolve("default", Controller.load("global"))
    tip = "tip-following: tip-following left the margin 15.0 mm 0.638 m along the 0.973 m tip path"
    ompl = ("rrtconnect: OMPL rrtconnect found no joint-space path in 26 s (3 searches of 2, 6, 18 s; 105499 states "
            "and 146955 motions checked, 4 goal configurations, margin 15.0 mm)")
    stats = {"strategy": "global", "drivers": [], "plans": [{"error": f"{tip}; then {ompl}", "time_s": 27.5}],
             "rollout": {"reached": False, "outcome": "stalled after 1198 steps, 0.2937 m from the goal",
                         "time_s": 1.2}}
    doc, reason = diagnose(f"the joint-space planner failed: {tip}; then {ompl}",
                           Reference(sc, ctl.step, make_solver(ctl.solver)), None, {}, stats)
    assert reason == ("the joint-space planner failed: 1 joint-space plan(s), the attempts in order in "
                      "diagnosis.chronology")
    rollout, plan, stopped = doc["chronology"]
    assert rollout == {"event": "rollout of the local method: stalled after 1198 steps, 0.2937 m from the goal",
                       "time_s": 1.2}
    assert plan["time_s"] == 27.5 and plan["event"].startswith("joint-space plan 1 failed: tip-following: ")
    assert plan["event"].index("tip-following left") < plan["event"].index("OMPL rrtconnect")
    assert stopped == {"event": "stopped: the joint-space planner failed"}  # the error once, in the plan's event
