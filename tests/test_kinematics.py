import mujoco
import numpy as np
import pytest

from tenseg_sim.config.scenario import Robot, Scenario
from tenseg_sim.robot import kinematics
from tenseg_sim.sim import model


def _finite_difference(q, b, eps=1e-6):
    n = q.size
    jac = np.zeros((n + 1, 2, n))
    for s in range(n):
        dq = np.zeros(n)
        dq[s] = eps
        jp, ep = kinematics.forward(q + dq, b)
        jm, em = kinematics.forward(q - dq, b)
        jac[:n, :, s] = (jp - jm) / (2 * eps)
        jac[n, :, s] = (ep - em) / (2 * eps)
    return jac


@pytest.mark.parametrize("n", [1, 2, 3, 7, 20, 50])
def test_jacobians_equal_finite_differences(n):
    rng = np.random.default_rng(n)
    for _ in range(3):
        q = rng.uniform(-1.0, 1.0, n)
        k = kinematics.evaluate(q, 0.05)
        fd = _finite_difference(q, 0.05)
        assert np.abs(k.joint_jacobians - fd[:n]).max() <= 1e-8
        assert np.abs(k.ee_jacobian - fd[n]).max() <= 1e-8


def test_straight_chain_reaches_2bn_along_x():
    joints, ee = kinematics.forward(np.zeros(5), 0.05)
    np.testing.assert_allclose(joints[:, 0], [0.05, 0.15, 0.25, 0.35, 0.45])
    np.testing.assert_allclose(ee, [0.5, 0.0])
    assert kinematics.reach(5, 0.05) == pytest.approx(0.5)


def test_evaluate_positions_match_forward():
    q = np.random.default_rng(0).uniform(-0.5, 0.5, 9)
    k = kinematics.evaluate(q, 0.04)
    joints, ee = kinematics.forward(q, 0.04)
    np.testing.assert_array_equal(k.joints, joints)
    np.testing.assert_array_equal(k.ee, ee)


@pytest.mark.parametrize("n", [1, 4, 13, 50])
def test_forward_kinematics_equals_mujoco(n):
    robot = Robot(n, 0.03, 0.05)
    m = model.compile_model(Scenario.for_robot(robot))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(n)
    for _ in range(5):
        d.qpos[:] = rng.uniform(-robot.working_limit, robot.working_limit, n)
        mujoco.mj_kinematics(m, d)
        joints, ee = kinematics.forward(d.qpos, robot.b)
        mj_joints = np.array([d.xpos[m.body(f"link_{k}").id][:2] for k in range(1, n + 1)])
        assert np.abs(joints - mj_joints).max() <= 1e-9
        assert np.abs(ee - d.site_xpos[m.site("end_effector").id][:2]).max() <= 1e-9
