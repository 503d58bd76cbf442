"""The exact link geometry against independent references."""

import numpy as np

from tenseg_sim.robot import body


def _edge_points(poly, per_edge=400):
    t = np.linspace(0.0, 1.0, per_edge)[:, None]
    return np.vstack([poly[e] + t * (poly[(e + 1) % 4] - poly[e]) for e in range(4)])


def test_polygon_distance_matches_dense_edge_sampling():
    """Between links of random poses, the distance and its closest pair match a brute-force edge sampling."""
    rng = np.random.default_rng(3)
    a, b = 0.03, 0.05
    checked = 0
    for _ in range(60):
        polys = body.polygons(rng.uniform(-0.5, 0.5, 10), a, b)
        for k, ll in rng.integers(0, 11, size=(6, 2)):
            if abs(k - ll) < 2:
                continue
            P, Q = polys[k], polys[ll]
            d, px, py, qx, qy = body.polygon_polygon(P, Q)
            if d == 0.0:
                continue  # overlaps: checked against MuJoCo in test_model
            sp, sq = _edge_points(P), _edge_points(Q)
            dx, dy = sp[:, None, 0] - sq[None, :, 0], sp[:, None, 1] - sq[None, :, 1]
            brute = np.sqrt((dx ** 2 + dy ** 2).min())  # bit-identical to the min of the sqrt, 3x less work
            step = 2 * b / 400  # sample spacing bounds the sampling error
            assert brute - step <= d <= brute + 1e-12
            assert abs(np.hypot(px - qx, py - qy) - d) < 1e-12
            assert body.point_polygon(px, py, P)[0] < 1e-12 and body.point_polygon(qx, qy, Q)[0] < 1e-12
            checked += 1
    assert checked > 100


def test_polygon_distance_is_zero_for_crossing_links_without_a_vertex_inside():
    """Two thin links crossing like a plus sign (no vertex inside the other) overlap: distance 0."""
    P = np.array([[-1.0, -0.1], [1.0, -0.1], [1.0, 0.1], [-1.0, 0.1]])
    Q = P[:, ::-1].copy()
    assert body.polygon_polygon(P, Q)[0] == 0.0
    assert abs(body.polygon_polygon(P, Q + [0.0, 5.0])[0] - 3.9) < 1e-12


def _link_minima(q, a, b, centers, radii, cap=np.inf):
    return np.concatenate((body.obstacle_gaps(q, a, b, centers, radii, cap).min(axis=1),
                           body.self_gaps(q, a, b, cap).min(axis=1)))


def test_link_gaps_are_the_per_link_minima_and_their_gradients_match_finite_differences():
    """``link_gaps``: the minima of obstacle_gaps and self_gaps per link, capped alike; central differences."""
    rng = np.random.default_rng(5)
    a, b = 0.025, 0.05
    checked = 0
    for _ in range(40):
        n = int(rng.integers(3, 25))
        q = rng.uniform(-0.9, 0.9, n) * rng.uniform(0.3, 1.0)
        centers = rng.uniform([0.0, -1.0], [2 * b * n, 1.0], size=(8, 2))
        radii = rng.uniform(0.02, 0.1, 8)
        for cap in (0.05, np.inf):  # the gradients of the last, exact one are checked
            gaps, grads = body.link_gaps(q, a, b, centers, radii, cap)
            assert np.array_equal(gaps, _link_minima(q, a, b, centers, radii, cap))
        h = 1e-6
        fd = np.column_stack([(_link_minima(q + h * e, a, b, centers, radii)
                               - _link_minima(q - h * e, a, b, centers, radii)) / (2 * h) for e in np.eye(n)])
        smooth = np.isfinite(gaps) & (np.abs(gaps) > 1e-3)  # a centre inside a link or overlap: no gradient
        np.testing.assert_allclose(grads[smooth], fd[smooth], atol=1e-6)
        checked += int(smooth.sum())
    assert checked > 500
