import numpy as np
import pytest

from tenseg_sim.robot import segment


def test_both_springs_measure_2b_when_straight():
    left, right = segment.spring_lengths(0.0, 0.03, 0.05)
    assert left == pytest.approx(0.1) and right == pytest.approx(0.1)


def test_spring_lengths_match_vertex_distance():
    """Closed form equals the distance between the base vertices it stands for."""
    a, b = 0.03, 0.05
    for q in np.linspace(-2.0, 2.0, 41):
        rot = np.array([[np.cos(q), -np.sin(q)], [np.sin(q), np.cos(q)]])
        left = np.linalg.norm(rot @ [b, a] - np.array([-b, a]))
        right = np.linalg.norm(rot @ [b, -a] - np.array([-b, -a]))
        ll, lr = segment.spring_lengths(q, a, b)
        assert ll == pytest.approx(left, abs=1e-14) and lr == pytest.approx(right, abs=1e-14)


def test_moment_arms_equal_finite_differences():
    a, b, eps = 0.03, 0.05, 1e-6
    q = np.linspace(-1.5, 1.5, 31)
    dl, dr = segment.moment_arms(q, a, b)
    lp, rp = segment.spring_lengths(q + eps, a, b)
    lm, rm = segment.spring_lengths(q - eps, a, b)
    np.testing.assert_allclose(dl, (lp - lm) / (2 * eps), atol=1e-9)
    np.testing.assert_allclose(dr, (rp - rm) / (2 * eps), atol=1e-9)


def test_left_spring_vanishes_at_geometric_limit():
    a, b = 0.03, 0.05
    lim = segment.geometric_limit(a, b)
    assert lim == pytest.approx(2 * np.arctan(b / a))
    assert segment.spring_lengths(lim, a, b)[0] == pytest.approx(0.0, abs=1e-15)
    assert segment.spring_lengths(-lim, a, b)[1] == pytest.approx(0.0, abs=1e-15)


def test_working_limit_is_inside_tension_and_geometric_limits():
    for a, b in [(0.03, 0.05), (0.05, 0.03), (0.04, 0.04)]:
        w, t, g = segment.working_limit(a, b), segment.tension_limit(a, b), segment.geometric_limit(a, b)
        assert 0 < w < t <= g
        # the right spring's moment arm changes sign exactly at the tension limit when a < b
        if a < b:
            assert segment.moment_arms(t, a, b)[1] == pytest.approx(0.0, abs=1e-15)
