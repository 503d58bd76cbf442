import mujoco
import numpy as np
import pytest

from tenseg_sim.config.spatial_scenario import SpatialRobot
from tenseg_sim.errors import StaticsError
from tenseg_sim.robot import spatial_statics, statics
from tenseg_sim.sim import spatial_model

A, B = 0.03, 0.05


def _model(n, gravity=True):
    """The robot's model with gravity; its home keyframe is the straight chain without gravity (always holdable)."""
    spec = mujoco.MjSpec()
    spatial_model.add_robot(spec, SpatialRobot(n, A, B))
    if gravity:
        spec.option.gravity = [0.0, 0.0, -spatial_statics.GRAVITY]
    m = spec.compile()
    return m, mujoco.MjData(m)


def _random_poses(n, count, seed=0, scale=0.6):
    lim = SpatialRobot(n, A, B).working_limit
    return np.random.default_rng(seed).uniform(-scale * lim, scale * lim, (count, n))


def test_link_masses_and_centres_are_mujocos():
    n = 7
    m, d = _model(n)
    mass, offset = spatial_statics.link_masses(n, A, B)
    links = [m.body(f"link_{k}").id for k in range(1, n + 1)]
    np.testing.assert_allclose(m.body_mass[links], mass, rtol=1e-6)  # float32 mesh vertices
    d.qpos[:] = _random_poses(n, 1)[0]
    mujoco.mj_kinematics(m, d)
    for k, body in enumerate(links):
        want = d.xpos[body] + offset[k] * d.xmat[body].reshape(3, 3)[:, 0]
        np.testing.assert_allclose(d.xipos[body], want, atol=1e-8)


def test_gravity_torques_are_mujocos_bias_and_inverse_dynamics_at_rest():
    n = 9
    m, d = _model(n)
    for q in _random_poses(n, 5):
        d.qpos[:], d.qvel[:], d.qacc[:] = q, 0.0, 0.0
        mujoco.mj_forward(m, d)
        tau = spatial_statics.gravity_torques(q, A, B)
        assert np.abs(tau).max() > 1e-2
        np.testing.assert_allclose(d.qfrc_bias, -tau, atol=1e-8)
        d.qacc[:] = 0.0
        mujoco.mj_inverse(m, d)
        np.testing.assert_allclose(d.qfrc_inverse, -tau, atol=1e-8)


def test_gravity_stiffness_is_the_derivative_of_mujocos_bias():
    n, step = 6, 1e-6
    m, d = _model(n)
    q = _random_poses(n, 1, seed=3)[0]
    cols = []
    for j in range(n):
        bias = []
        for sign in (1, -1):
            d.qpos[:] = q + sign * step * np.eye(n)[j]
            mujoco.mj_forward(m, d)
            bias.append(d.qfrc_bias.copy())
        cols.append((bias[0] - bias[1]) / (2 * step))
    np.testing.assert_allclose(spatial_statics.gravity_stiffness(q, A, B), np.array(cols).T, atol=1e-6)


def test_without_gravity_the_commands_are_the_planar_statics():
    q = _random_poses(5, 1)[0]
    cmd = spatial_statics.commands(q, SpatialRobot(5, A, B))
    np.testing.assert_array_equal(cmd.interleaved(), statics.inverse(q, A, B, 2000.0, 20.0).interleaved())


def test_with_gravity_the_springs_balance_mujocos_gravity_exactly():
    """At the target, MuJoCo's actuator forces cancel its bias: no acceleration (the sign is right)."""
    n = 8
    m, d = _model(n)
    robot = SpatialRobot(n, A, B, gravity=True)
    for q in _random_poses(n, 3, seed=1):
        cmd = spatial_statics.commands(q, robot)
        d.qpos[:], d.qvel[:], d.ctrl[:] = q, 0.0, cmd.interleaved()
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(d.qfrc_actuator, d.qfrc_bias, atol=1e-8)
        assert np.abs(d.qacc).max() < 1e-5
        tau = statics.torque(q, cmd.left, cmd.right, A, B, 2000.0)
        np.testing.assert_allclose(tau, -spatial_statics.gravity_torques(q, A, B), atol=1e-10)


def _settle(n, q, ctrl, seconds=15.0, offset_deg=3.0):
    """Largest hinge error over the last second [deg], starting ``offset_deg`` off the target at rest."""
    m, d = _model(n)
    d.ctrl[:] = ctrl
    d.qpos[:] = q + np.radians(offset_deg) * np.random.default_rng(0).choice([-1.0, 1.0], n)
    worst = 0.0
    while d.time < seconds:
        mujoco.mj_step(m, d)
        if d.time > seconds - 1.0:
            worst = max(worst, float(np.degrees(np.abs(d.qpos - q)).max()))
    return worst


@pytest.mark.parametrize("n", [6, 9, 12])
def test_a_held_pose_settles_within_half_a_degree_against_gravity(n):
    robot = SpatialRobot(n, A, B, gravity=True)
    for q in _random_poses(n, 2, seed=n):
        assert _settle(n, q, spatial_statics.commands(q, robot).interleaved()) < 0.5


def test_without_the_gravity_term_the_same_pose_sags():
    n = 12
    q = _random_poses(n, 1, seed=n)[0]
    assert _settle(n, q, statics.inverse(q, A, B, 2000.0, 20.0).interleaved()) > 0.5


def _upright(n):
    """Two pitch hinges turn the chain up by 90 deg; the rest stands straight."""
    q = np.zeros(n)
    q[1] = q[3] = -np.pi / 4
    return q


def test_the_default_springs_hold_18_horizontal_segments_not_19():
    spatial_statics.commands(np.zeros(18), SpatialRobot(18, A, B, gravity=True))
    with pytest.raises(StaticsError, match="hinge 2 saturates"):
        spatial_statics.commands(np.zeros(19), SpatialRobot(19, A, B, gravity=True))


def test_the_default_springs_hold_a_column_of_16_segments_not_17():
    spatial_statics.commands(_upright(16), SpatialRobot(16, A, B, gravity=True))
    with pytest.raises(StaticsError, match="buckles at hinge 6"):
        spatial_statics.commands(_upright(17), SpatialRobot(17, A, B, gravity=True))


@pytest.mark.parametrize(("n", "pose", "holds"), [
    (16, _upright, True), (17, _upright, False), (18, np.zeros, True), (19, np.zeros, False)])
def test_mujoco_holds_exactly_the_poses_the_statics_accept(n, pose, holds):
    """Where the statics refuse, the best commands they have (clamped, unchecked) let the chain fall or sag."""
    q = pose(n)
    cmd, _ = statics.torque_commands(q, -spatial_statics.gravity_torques(q, A, B), A, B, 2000.0, 20.0)
    assert (_settle(n, q, cmd.interleaved(), seconds=10.0, offset_deg=0.5) < 0.5) == holds


def test_a_target_outside_the_working_limit_is_refused_naming_the_hinge():
    robot = SpatialRobot(4, A, B, gravity=True)
    with pytest.raises(StaticsError, match="hinge 3 target"):
        spatial_statics.commands([0.0, 0.0, 1.2, 0.0], robot)
