import numpy as np
import pytest

from tenseg_sim.robot import kinematics, spatial_kinematics

B = 0.05


def _fd(fun, q, eps=1e-6):
    """Central finite differences of ``fun(q) -> (3,)``, shape (3, n)."""
    cols = []
    for s in range(q.size):
        dq = np.zeros(q.size)
        dq[s] = eps
        cols.append((fun(q + dq) - fun(q - dq)) / (2 * eps))
    return np.array(cols).T


def _link_point(q, link, local):
    """A point rigid with ``link`` given by its coordinates in the link frame (origin at its base centre)."""
    joints, rot, ee, _, _ = spatial_kinematics.kernel(q, B)
    origin = np.array([B, 0.0, 0.0]) if link == 0 else joints[link - 1] + B * rot[link][:, 0]
    return origin + rot[link] @ local


@pytest.mark.parametrize("n", [1, 2, 3, 8, 40])
def test_ee_jacobian_equals_finite_differences(n):
    """The compiled end-effector Jacobian is the derivative of the forward kinematics."""
    rng = np.random.default_rng(n)
    for _ in range(3):
        q = rng.uniform(-1.0, 1.0, n)
        jac = spatial_kinematics.kernel(q, B)[4]
        fd = _fd(lambda x: spatial_kinematics.forward(x, B)[1], q)
        assert np.abs(jac - fd).max() <= 1e-8


@pytest.mark.parametrize("n", [1, 3, 9])
def test_point_jacobian_equals_finite_differences_on_every_link(n):
    """A point fixed in any link (the base included) moves as point_jacobian says."""
    rng = np.random.default_rng(10 + n)
    q = rng.uniform(-1.0, 1.0, n)
    joints, _, _, axes, _ = spatial_kinematics.kernel(q, B)
    for link in range(n + 1):
        local = rng.normal(size=3) * B
        jac = spatial_kinematics.point_jacobian(joints, axes, _link_point(q, link, local), link)
        fd = _fd(lambda x, link=link, local=local: _link_point(x, link, local), q)
        assert np.abs(jac - fd).max() <= 1e-8
        assert not jac[:, link:].any()


def test_rotations_are_orthonormal_and_axes_are_their_columns():
    """Every R_k is a proper rotation and the world axes are R_{k-1} e_k."""
    q = np.random.default_rng(1).uniform(-2.0, 2.0, 11)
    _, rot, _, axes, _ = spatial_kinematics.kernel(q, B)
    np.testing.assert_allclose(rot[0], np.eye(3))
    for r in rot:
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
    np.testing.assert_allclose(axes, np.einsum("kij,kj->ki", rot[:-1], spatial_kinematics.hinge_axes(11)))


def test_hinge_axes_alternate_yaw_and_pitch():
    """Module 1 turns about z, module 2 about y, and so on."""
    np.testing.assert_array_equal(spatial_kinematics.hinge_axes(4), [[0, 0, 1], [0, 1, 0], [0, 0, 1], [0, 1, 0]])


@pytest.mark.parametrize("n", [1, 2, 5, 12])
def test_zero_pitch_reproduces_the_planar_chain(n):
    """With every pitch (even-k) angle 0, the chain is the planar chain of the yaw angles in z = 0."""
    q = np.random.default_rng(n).uniform(-1.0, 1.0, n)
    q[1::2] = 0.0
    joints, ee = spatial_kinematics.forward(q, B)
    pj, pe = kinematics.forward(q, B)
    np.testing.assert_allclose(joints[:, :2], pj, atol=1e-14)
    np.testing.assert_allclose(ee[:2], pe, atol=1e-14)
    assert not joints[:, 2].any() and ee[2] == 0.0


def test_pure_pitch_motion_stays_in_the_xz_plane():
    """With every yaw angle 0 the chain bends in the xz-plane, a positive pitch turning x towards -z."""
    q = np.zeros(6)
    q[1::2] = [0.3, -0.5, 0.7]
    joints, ee = spatial_kinematics.forward(q, B)
    assert np.abs(joints[:, 1]).max() == 0.0 and ee[1] == 0.0
    assert joints[2, 2] < 0.0  # p_3 = p_2 + 2b R_2 x with R_2 = Rot(y, 0.3)
    pj, pe = kinematics.forward(q, B)  # the same chain in the (x, w = -z) plane
    np.testing.assert_allclose(joints[:, [0, 2]] * [1, -1], pj, atol=1e-14)
    np.testing.assert_allclose(ee[[0, 2]] * [1, -1], pe, atol=1e-14)


def test_straight_chain_reaches_2bn_along_x():
    """At q = 0 the joints are at b, 3b, 5b, ... on the x axis and the end effector at 2bn."""
    joints, ee = spatial_kinematics.forward(np.zeros(4), B)
    np.testing.assert_allclose(joints, [[0.05, 0, 0], [0.15, 0, 0], [0.25, 0, 0], [0.35, 0, 0]])
    np.testing.assert_allclose(ee, [0.4, 0, 0])
    assert spatial_kinematics.reach(4, B) == pytest.approx(np.linalg.norm(ee))
