"""The tracker makes the body follow a reference, whatever the hinge damping."""

import mujoco
import numpy as np
import pytest

from tenseg_sim.config.scenario import Robot, Scenario
from tenseg_sim.config.settings import TrackingSettings
from tenseg_sim.control.tracking import Tracker
from tenseg_sim.robot import body
from tenseg_sim.sim import model


def _follow(n, damping_scale, seconds=3.0):
    """Track a minimum-jerk joint reference from the straight pose to a wave.

    Returns:
        The largest distance of a body point from the reference at the end of each control
        period, and at the end (after 1 s of holding) [m].
    """
    robot = Robot(n, 0.03, 0.05)
    m = model.build(Scenario.for_robot(robot)).compile()
    m.dof_damping[:] *= damping_scale  # the controller's model and the robot agree on the damping
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    tracker = Tracker(m, robot, TrackingSettings())
    goal = 0.25 * robot.working_limit * np.sin(np.linspace(0, 2 * np.pi, n))
    worst, h = 0.0, 0.01
    for k in range(int((seconds + 1.0) / h)):
        s = min(k * h / seconds, 1.0)
        q_ref = (10 * s**3 - 15 * s**4 + 6 * s**5) * goal
        v_ref = (30 * s**2 - 60 * s**3 + 30 * s**4) / seconds * goal if s < 1 else 0 * goal
        a_ref = (60 * s - 180 * s**2 + 120 * s**3) / seconds**2 * goal if s < 1 else 0 * goal
        d.ctrl[:] = tracker.command(d.qpos.copy(), d.qvel.copy(), q_ref, v_ref, a_ref)[0]
        for _ in range(10):
            mujoco.mj_step(m, d)
        s = min((k + 1) * h / seconds, 1.0)
        there = (10 * s**3 - 15 * s**4 + 6 * s**5) * goal
        worst = max(worst, body.displacements(d.qpos, there, robot.a, robot.b).max())
    final = body.displacements(d.qpos, goal, robot.a, robot.b).max()
    return worst, final


@pytest.mark.parametrize("n", [5, 20])
def test_tracker_follows_a_smooth_reference_lightly_damped_or_overdamped(n):
    runs = [_follow(n, scale) for scale in (0.2, 1.0, 2.0)]
    assert all(worst < 0.0015 and final < 2e-4 for worst, final in runs), runs
    worst = [w for w, _ in runs]
    assert max(worst) - min(worst) < 0.0005, worst  # a tenfold change of damping moves the error by < 0.5 mm


def test_a_tracker_without_feedback_is_caught_by_the_same_measure():
    """The error measure fires: holding the start command, the body does not follow the reference."""
    robot = Robot(8, 0.03, 0.05)
    m = model.build(Scenario.for_robot(robot)).compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    q_ref = np.full(8, 0.2)
    for _ in range(100):
        mujoco.mj_step(m, d)
    assert body.displacements(d.qpos, q_ref, robot.a, robot.b).max() > 0.1
