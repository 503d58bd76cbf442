import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tenseg_sim.config.scenario import Robot, Scenario
from tenseg_sim.errors import StaticsError
from tenseg_sim.robot import segment, statics
from tenseg_sim.sim import model

A, B, K, P = 0.03, 0.05, 2000.0, 20.0
LIM = segment.working_limit(A, B)


def test_straight_target_gives_equal_preloaded_springs():
    c = statics.inverse([0.0], A, B, K, P)
    assert c.tension_left[0] == pytest.approx(P) and c.tension_right[0] == pytest.approx(P)
    assert c.left[0] == pytest.approx(2 * B - P / K)
    assert c.stiffness[0] == pytest.approx(2 * K * A**2 - P * B)


def test_inverse_statics_balances_torque_with_positive_tension_and_stiffness():
    q = np.linspace(-LIM, LIM, 101)
    c = statics.inverse(q, A, B, K, P)
    np.testing.assert_allclose(statics.torque(q, c.left, c.right, A, B, K), 0.0, atol=1e-12)
    assert np.all(c.tension_left > 0) and np.all(c.tension_right > 0)
    np.testing.assert_allclose(c.tension_left + c.tension_right, 2 * P)
    assert np.all(c.stiffness > 0)


def test_joint_stiffness_equals_torque_derivative():
    q = np.linspace(-LIM, LIM, 21)
    c = statics.inverse(q, A, B, K, P)
    eps = 1e-7
    dtau = (statics.torque(q + eps, c.left, c.right, A, B, K) - statics.torque(q - eps, c.left, c.right, A, B, K))
    np.testing.assert_allclose(c.stiffness, -dtau / (2 * eps), rtol=1e-6)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-LIM, LIM), min_size=1, max_size=8))
def test_forward_statics_inverts_inverse_statics(q):
    c = statics.inverse(q, A, B, K, P)
    np.testing.assert_allclose(statics.forward(c.left, c.right, A, B, K), q, atol=1e-10)


def test_target_outside_working_limit_is_rejected():
    with pytest.raises(StaticsError, match="joint 2 target .* outside the working limit"):
        statics.inverse([0.0, LIM + 0.01], A, B, K, P)
    with pytest.raises(StaticsError):
        statics.inverse([np.nan], A, B, K, P)


def test_soft_springs_with_large_preload_are_rejected():
    with pytest.raises(StaticsError, match="too low for preload"):
        statics.inverse([0.0], A, B, 100.0, 20.0)


def test_tendon_lengths_in_mujoco_equal_closed_form():
    robot = Robot(12, A, B)
    m = model.compile_model(Scenario.for_robot(robot))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for _ in range(10):
        d.qpos[:] = rng.uniform(-segment.geometric_limit(A, B), segment.geometric_limit(A, B), robot.segments)
        mujoco.mj_forward(m, d)
        left, right = segment.spring_lengths(d.qpos, A, B)
        closed = np.stack((left, right), axis=1).reshape(-1)
        assert np.abs(d.ten_length - closed).max() <= 1e-9


@pytest.mark.parametrize("n", [1, 4, 8])
def test_rest_lengths_hold_joints_at_target_in_mujoco(n):
    """Commands from inverse statics settle every hinge within 0.05 deg of its target.

    A step change of the command is a dynamic shock that swings a lightly damped hinge past the
    tension limit (the tracker exists for that); statics is checked on a critically damped robot.
    """
    robot = Robot(n, A, B, damping_ratio=1.0)
    m = model.compile_model(Scenario.for_robot(robot))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(n)
    for _ in range(2):
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        q = rng.uniform(-LIM, LIM, n)
        d.ctrl[:] = statics.inverse(q, A, B, K, P).interleaved()
        while d.time < 8.0:
            mujoco.mj_step(m, d)
        assert np.degrees(np.abs(d.qpos - q).max()) < 0.05


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.floats(-LIM, LIM), st.floats(-3.0, 3.0)), min_size=1, max_size=8))
def test_torque_commands_exert_the_torque_within_the_tension_range_and_flag_the_rest(pairs):
    q, tau = (np.array(v) for v in zip(*pairs, strict=True))
    c, saturated = statics.torque_commands(q, tau, A, B, K, P, min_tension=0.1, max_tension=3.0)
    exerted = statics.torque(q, c.left, c.right, A, B, K)
    np.testing.assert_allclose(exerted[~saturated], tau[~saturated], atol=1e-9)
    assert np.all(np.abs(exerted[saturated]) < np.abs(tau[saturated]))
    assert np.all(c.tension_left >= 0.1 * P - 1e-9) and np.all(c.tension_right >= 0.1 * P - 1e-9)
    assert np.all(c.tension_left <= 3.0 * P + 1e-9) and np.all(c.tension_right <= 3.0 * P + 1e-9)
    assert np.all(c.stiffness > 0)


def test_zero_torque_commands_are_the_inverse_statics():
    q = np.linspace(-LIM, LIM, 11)
    c, saturated = statics.torque_commands(q, np.zeros_like(q), A, B, K, P)
    ref = statics.inverse(q, A, B, K, P)
    assert not saturated.any()
    np.testing.assert_allclose(c.left, ref.left, atol=1e-15)
    np.testing.assert_allclose(c.right, ref.right, atol=1e-15)
