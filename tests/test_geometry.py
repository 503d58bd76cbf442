import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tenseg_sim.robot import geometry, kinematics


def test_triangle_apexes_are_joint_centres():
    q = np.array([0.3, -0.2, 0.5, 0.1])
    tris = geometry.triangles(q, 0.03, 0.05)
    joints, _ = kinematics.forward(q, 0.05)
    np.testing.assert_allclose(tris[0::2, 0], joints)
    np.testing.assert_allclose(tris[1::2, 0], joints)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=1, max_size=10))
def test_disks_about_joint_centres_cover_the_body(q):
    """Every triangle vertex lies within sqrt(a^2+b^2) of its apex joint."""
    a, b = 0.03, 0.05
    tris = geometry.triangles(q, a, b)
    d = np.linalg.norm(tris[:, 1:] - tris[:, :1], axis=-1)
    assert np.all(d <= geometry.body_radius(a, b) + 1e-12)


def test_triangle_distance_inside_edge_and_outside():
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    pts = np.array([[0.2, 0.2], [0.5, -0.5], [1.0, 1.0]])
    np.testing.assert_allclose(geometry.triangle_distance(pts, tri), [0.0, 0.5, np.sqrt(0.5)])


def test_segment_circle_clear_detects_crossing():
    c, r = np.array([[0.5, 0.0]]), np.array([0.1])
    assert not geometry.segment_circle_clear(np.array([0.0, 0.0]), np.array([1.0, 0.0]), c, r)
    assert geometry.segment_circle_clear(np.array([0.0, 0.2]), np.array([1.0, 0.2]), c, r)
