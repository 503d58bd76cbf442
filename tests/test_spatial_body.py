import mujoco
import numpy as np
import pytest

from tenseg_sim.robot import body, gjk, segment, spatial_kinematics
from tenseg_sim.robot import spatial_body as sb

A, B = 0.03, 0.05
H = sb.HALF_THICKNESS


def _random_triangle(rng, scale=0.05):
    """A well-shaped random triangle (no angle below about 15 degrees)."""
    while True:
        tri = rng.normal(size=(3, 3)) * scale
        e = [tri[(i + 1) % 3] - tri[i] for i in range(3)]
        area = np.linalg.norm(np.cross(e[0], -e[2]))
        if area > 0.25 * max(np.dot(x, x) for x in e):
            return tri


def _mujoco_distances(tris, starts, ends, radii, eps=1e-7):
    """mj_geomDistance of thin prisms (the triangles, 2 eps thick) to capsules, and of consecutive prisms."""
    spec = mujoco.MjSpec()
    spec.option.ccd_tolerance = 1e-13
    spec.option.ccd_iterations = 500
    for k, tri in enumerate(tris):
        nrm = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        nrm /= np.linalg.norm(nrm)
        spec.add_mesh(name=f"m{k}", uservert=np.concatenate([tri + eps * nrm, tri - eps * nrm]).ravel().tolist())
        spec.worldbody.add_geom(name=f"t{k}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"m{k}")
    for k, (p0, p1, r) in enumerate(zip(starts, ends, radii, strict=True)):
        if np.array_equal(p0, p1):
            spec.worldbody.add_geom(name=f"o{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=p0.tolist(), size=[r, 0, 0])
        else:
            spec.worldbody.add_geom(name=f"o{k}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                                    fromto=np.concatenate([p0, p1]).tolist(), size=[r, 0, 0])
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    fromto = np.zeros(6)
    obstacle = np.array([[mujoco.mj_geomDistance(m, d, m.geom(f"t{t}").id, m.geom(f"o{o}").id, 10.0, fromto)
                          for o in range(len(radii))] for t in range(len(tris))])
    pairs = np.array([mujoco.mj_geomDistance(m, d, m.geom(f"t{t}").id, m.geom(f"t{t + 1}").id, 10.0, fromto)
                      for t in range(len(tris) - 1)])
    return obstacle, pairs


def test_gaps_equal_mujoco_geom_distance():
    """Triangle-capsule, triangle-sphere and triangle-triangle gaps equal MuJoCo's distances of the hulls."""
    rng = np.random.default_rng(0)
    tris = np.array([_random_triangle(rng) + rng.normal(size=3) * 0.06 for _ in range(12)])
    starts = rng.normal(size=(6, 3)) * 0.08
    ends = starts + rng.normal(size=(6, 3)) * 0.05
    ends[3:] = starts[3:]  # three spheres
    radii = rng.uniform(0.005, 0.03, 6)
    gaps, points, normals = sb.obstacle_distances(tris, starts, ends, radii)
    mj_obstacle, mj_pairs = _mujoco_distances(tris, starts, ends, radii)
    apart = mj_obstacle > 1e-4
    assert apart.sum() > 40
    np.testing.assert_allclose(gaps[apart], mj_obstacle[apart] - H, atol=1e-6)
    pair_gaps = np.array([gjk.distance(tris[t], tris[t + 1])[0] - 2 * H for t in range(len(tris) - 1)])
    apart = mj_pairs > 1e-4
    assert apart.sum() > 5
    np.testing.assert_allclose(pair_gaps[apart], mj_pairs[apart] - 2 * H, atol=1e-6)
    overlap = mj_obstacle < -1e-4  # penetration: negative, and never below MuJoCo's signed distance
    assert overlap.any()
    assert (gaps[overlap] < 0.0).all() and (gaps[overlap] >= mj_obstacle[overlap] - H - 1e-6).all()
    np.testing.assert_allclose(np.linalg.norm(normals, axis=2), 1.0)


def test_gjk_equals_dense_sampling_of_both_hulls():
    """The hull distance is the minimum over densely sampled points of both hulls (within the sampling step)."""
    rng = np.random.default_rng(1)
    w = np.array([(i, j) for i in range(41) for j in range(41 - i)]) / 40.0
    bary = np.column_stack((1 - w.sum(1), w))
    for _ in range(10):
        P, Q = _random_triangle(rng), _random_triangle(rng) + rng.normal(size=3) * 0.08
        d, pa, pb = gjk.distance(P, Q)
        diff = (bary @ P)[:, None, :] - (bary @ Q)[None, :, :]
        sampled = np.sqrt((diff ** 2).sum(-1)).min()
        assert d <= sampled + 1e-12
        assert sampled - d <= 0.06 * 2 / 40  # two triangles' sampling steps at most
        assert np.linalg.norm(pa - pb) == pytest.approx(d, abs=1e-12)


def test_gjk_equals_a_qp_and_an_lp_on_random_point_sets():
    """On random sets of 1-4 points the distance is the hull QP's (SLSQP), 0 exactly when an LP says they meet."""
    from scipy.optimize import linprog, minimize

    rng = np.random.default_rng(8)
    met = 0
    for _ in range(60):
        na, nb = rng.integers(1, 5, 2)
        P, Q = rng.normal(size=(na, 3)), rng.normal(size=(nb, 3)) + rng.normal(size=3) * rng.uniform(0, 2)
        d, pa, pb = gjk.distance(P, Q)
        lp = linprog(np.zeros(na + nb), A_eq=np.vstack([np.hstack([P.T, -Q.T]), np.r_[np.ones(na), np.zeros(nb)],
                                                         np.r_[np.zeros(na), np.ones(nb)]]),
                     b_eq=np.r_[np.zeros(3), 1.0, 1.0], bounds=(0, None))
        met += lp.status == 0
        assert (d == 0.0) == (lp.status == 0)
        qp = minimize(lambda x, na=na, P=P, Q=Q: np.sum((x[:na] @ P - x[na:] @ Q) ** 2),
                      np.r_[np.full(na, 1 / na), np.full(nb, 1 / nb)], method="SLSQP", bounds=[(0, 1)] * (na + nb),
                      constraints=[{"type": "eq", "fun": lambda x, na=na: x[:na].sum() - 1},
                                   {"type": "eq", "fun": lambda x, na=na: x[na:].sum() - 1}],
                      options={"ftol": 1e-16, "maxiter": 500})
        assert d <= np.sqrt(qp.fun) + 1e-9 and d == pytest.approx(np.sqrt(qp.fun), abs=1e-6)
        assert np.linalg.norm(pa - pb) == pytest.approx(d, abs=1e-12)
    assert 5 <= met <= 55


@pytest.fixture
def equilateral():
    """An equilateral triangle in z = 0 with its centroid at the origin, side about 0.087 m."""
    ang = np.pi / 2 + np.array([0, 2, 4]) * np.pi / 3
    return np.column_stack((0.05 * np.cos(ang), 0.05 * np.sin(ang), np.zeros(3)))


def _one(tri, p0, p1, r):
    gaps, points, normals = sb.obstacle_distances(tri[None], np.array([p0], float), np.array([p1], float),
                                                  np.array([r]))
    return gaps[0, 0], points[0, 0], normals[0, 0]


def test_capsule_parallel_to_an_edge_has_the_offset_gap(equilateral):
    """A capsule along an edge, offset in the triangle's plane, is as far as the offset (a whole edge is closest)."""
    a, b = equilateral[1], equilateral[2]  # the edge opposite the apex at +y, along x at y = -0.025
    off = np.array([0.0, -0.04, 0.0])
    gap, point, normal = _one(equilateral, a + off - [0.02, 0, 0], b + off + [0.02, 0, 0], 0.01)
    assert gap == pytest.approx(0.04 - H - 0.01, abs=1e-12)
    np.testing.assert_allclose(normal, [0, 1, 0], atol=1e-12)
    assert point[1] == pytest.approx(a[1], abs=1e-12)


def test_sphere_touching_a_vertex_has_zero_gap(equilateral):
    """A sphere whose swept ball just touches a vertex from outside has gap 0 and the outward normal."""
    u = equilateral[0] / np.linalg.norm(equilateral[0])
    centre = equilateral[0] + (H + 0.02) * u
    gap, point, normal = _one(equilateral, centre, centre, 0.02)
    assert gap == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(point, equilateral[0], atol=1e-12)
    np.testing.assert_allclose(normal, -u, atol=1e-12)


def test_sphere_above_the_face_is_along_the_normal(equilateral):
    """A sphere above the triangle's interior is separated along the plane normal."""
    gap, point, normal = _one(equilateral, [0.01, 0.0, 0.05], [0.01, 0.0, 0.05], 0.02)
    assert gap == pytest.approx(0.05 - H - 0.02, abs=1e-12)
    np.testing.assert_allclose(point, [0.01, 0, 0], atol=1e-12)
    np.testing.assert_allclose(normal, [0, 0, -1], atol=1e-12)


def test_capsule_piercing_the_triangle_reports_penetration(equilateral):
    """A capsule through the face: gap -H - r (hull overlap), never a clearance, with a unit normal."""
    gap, _, normal = _one(equilateral, [0.0, 0.0, -0.1], [0.0, 0.0, 0.1], 0.01)
    assert gap == pytest.approx(-H - 0.01)
    assert np.linalg.norm(normal) == pytest.approx(1.0)


def test_coplanar_triangles(equilateral):
    """Coplanar triangles: apex 0.03 below the other's edge are 0.03 apart; overlapping ones report -2H."""
    d, _, _ = gjk.distance(equilateral, equilateral - [0, 0.105, 0])  # apex at y = -0.055, edge at y = -0.025
    assert d == pytest.approx(0.03, abs=1e-12)
    tris = np.array([equilateral, equilateral - [0, 0.06, 0]])  # apex at y = -0.01, inside the first one
    assert gjk.distance(tris[0], tris[1])[0] == 0.0
    _, gaps, _, _, normals = sb.self_distances(tris, [0, 2])
    assert gaps[0] == -2 * H
    assert np.linalg.norm(normals[0]) == pytest.approx(1.0)


def test_module_springs_have_the_planar_lengths():
    """In any spatial pose, the left and right base vertices of module k are the planar spring lengths apart."""
    q = np.random.default_rng(2).uniform(-0.8, 0.8, 7)
    tris = sb.triangles(q, A, B)
    left = np.linalg.norm(tris[0::2, 1] - tris[1::2, 1], axis=1)
    right = np.linalg.norm(tris[0::2, 2] - tris[1::2, 2], axis=1)
    ll, lr = segment.spring_lengths(q, A, B)
    np.testing.assert_allclose(left, ll, atol=1e-14)
    np.testing.assert_allclose(right, lr, atol=1e-14)


def test_yaw_triangles_are_the_planar_links():
    """With every pitch angle 0 the yaw modules' triangles are the planar links' vertices, in z = 0."""
    q = np.random.default_rng(3).uniform(-0.6, 0.6, 5)
    q[1::2] = 0.0
    tris = sb.triangles(q, A, B)
    poly = body.polygons(q, A, B)
    np.testing.assert_allclose(tris[0, :, :2], poly[0][[1, 0, 2]], atol=1e-14)
    for k in (1, 3, 5):  # distal triangle of yaw module k
        np.testing.assert_allclose(tris[2 * k - 1, :, :2], poly[k][[0, 1, 3]], atol=1e-14)
    for k in (2, 4):  # proximal triangle of yaw module k + 1
        np.testing.assert_allclose(tris[2 * k, :, :2], poly[k][[2, 1, 3]], atol=1e-14)
    assert not tris[0::4, :, 2].any() and not tris[1::4, :, 2].any()


def test_triangle_vertices_move_with_their_links():
    """Every vertex moves as point_jacobian of its triangle's link says (the link assignment is right)."""
    rng = np.random.default_rng(4)
    q, dq = rng.uniform(-0.7, 0.7, 6), rng.normal(size=6)
    joints, _, _, axes, _ = spatial_kinematics.kernel(q, B)
    eps = 1e-7
    fd = (sb.triangles(q + eps * dq, A, B) - sb.triangles(q - eps * dq, A, B)) / (2 * eps)
    links = sb.triangle_links(6)
    np.testing.assert_array_equal(links, [0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6])
    for t, link in enumerate(links):
        for v in range(3):
            jac = spatial_kinematics.point_jacobian(joints, axes, sb.triangles(q, A, B)[t, v], link)
            np.testing.assert_allclose(jac @ dq, fd[t, v], atol=1e-7)


def _scene(rng, n=8):
    q = rng.uniform(-0.9, 0.9, n)
    tris = sb.triangles(q, A, B)
    centre = tris.reshape(-1, 3).mean(0)
    starts = centre + rng.normal(size=(6, 3)) * 0.15
    ends = starts + rng.normal(size=(6, 3)) * 0.06
    ends[4:] = starts[4:]
    return q, starts, ends, rng.uniform(0.01, 0.04, 6)


@pytest.mark.parametrize("within", [np.inf, 0.03])
def test_gap_derivatives_are_normal_times_point_jacobians(within):
    """FD of every gap along a random dq equals normal . J_point dq (exact entries and prefilter bounds)."""
    rng = np.random.default_rng(5)
    q, starts, ends, radii = _scene(rng)
    dq, eps = rng.normal(size=q.size), 1e-7
    links = sb.triangle_links(q.size)
    joints, _, _, axes, _ = spatial_kinematics.kernel(q, B)
    gaps, points, normals = sb.obstacle_distances(sb.triangles(q, A, B), starts, ends, radii, within)
    fd = (sb.obstacle_distances(sb.triangles(q + eps * dq, A, B), starts, ends, radii, within)[0]
          - sb.obstacle_distances(sb.triangles(q - eps * dq, A, B), starts, ends, radii, within)[0]) / (2 * eps)
    pred = np.array([[normals[t, o] @ spatial_kinematics.point_jacobian(joints, axes, points[t, o], links[t]) @ dq
                      for o in range(radii.size)] for t in range(links.size)])
    assert (gaps > 0).all()
    np.testing.assert_allclose(pred, fd, atol=1e-6)
    pairs, gaps, pi, pj, normals = sb.self_distances(sb.triangles(q, A, B), links, within)
    fd = (sb.self_distances(sb.triangles(q + eps * dq, A, B), links, within)[1]
          - sb.self_distances(sb.triangles(q - eps * dq, A, B), links, within)[1]) / (2 * eps)
    pred = [normals[r] @ (spatial_kinematics.point_jacobian(joints, axes, pi[r], links[i])
                          - spatial_kinematics.point_jacobian(joints, axes, pj[r], links[j])) @ dq
            for r, (i, j) in enumerate(pairs)]
    assert (gaps > 0).all()
    np.testing.assert_allclose(pred, fd, atol=1e-6)


def test_prefilter_reports_lower_bounds_and_exact_near_entries():
    """With ``within``, every gap is at most the exact one, and the entries below ``within`` are exact."""
    rng = np.random.default_rng(6)
    q, starts, ends, radii = _scene(rng, n=20)
    tris, links = sb.triangles(q, A, B), sb.triangle_links(20)
    exact = sb.obstacle_distances(tris, starts, ends, radii)[0]
    fast = sb.obstacle_distances(tris, starts, ends, radii, 0.02)[0]
    assert (fast <= exact + 1e-15).all() and (fast < exact - 1e-3).any()
    np.testing.assert_array_equal(fast[exact < 0.02], exact[exact < 0.02])
    tris = sb.triangles(np.full(20, 0.46), A, B)  # a curl whose tip comes back to the chain
    exact = sb.self_distances(tris, links)[1]
    fast = sb.self_distances(tris, links, 0.02)[1]
    assert (fast <= exact + 1e-15).all() and (fast < exact - 1e-3).any()
    assert (exact < 0.02).any()
    np.testing.assert_array_equal(fast[exact < 0.02], exact[exact < 0.02])
    pairs = sb.self_pairs(links)
    near, gaps, pi, _, _ = sb.self_distances(tris, links, 0.02, near_only=True)
    rows = [np.flatnonzero((pairs == p).all(1))[0] for p in near]
    np.testing.assert_array_equal(gaps, exact[rows])  # near pairs are exact ...
    assert set(np.flatnonzero(exact < 0.02)) <= set(rows) and len(rows) < len(pairs) / 10  # ... and few
    np.testing.assert_array_equal(pi, sb.self_distances(tris, links)[2][rows])


def test_self_pairs_are_every_pair_of_links_two_apart_once():
    """Pairs join triangles of links at least two apart, each pair once, the lower link first."""
    links = sb.triangle_links(5)
    pairs = sb.self_pairs(links)
    assert (links[pairs[:, 0]] + 2 <= links[pairs[:, 1]]).all()
    every = {(i, j) for i in range(10) for j in range(i + 1, 10) if abs(links[i] - links[j]) >= 2}
    assert len(pairs) == len(every) and {tuple(p) for p in pairs} == every
    shuffled = np.random.default_rng(9).permutation(links)  # any order of the triangles
    assert {tuple(sorted(shuffled[p])) for p in sb.self_pairs(shuffled)} == {tuple(links[list(p)]) for p in every}


def test_clearances_are_the_smallest_gaps():
    """clearance and self_clearance are the minima of the exact gaps; none to measure gives inf."""
    rng = np.random.default_rng(7)
    for n in (3, 12, 40):
        q, starts, ends, radii = _scene(rng, n)
        tris = sb.triangles(q, A, B)
        assert sb.clearance(q, A, B, starts, ends, radii) == sb.obstacle_distances(tris, starts, ends, radii)[0].min()
        assert sb.self_clearance(q, A, B) == pytest.approx(sb.self_distances(tris, sb.triangle_links(n))[1].min(),
                                                           abs=1e-15)
    assert sb.self_clearance([0.3], A, B) == np.inf
    assert sb.clearance([0.3, 0.1], A, B, np.empty((0, 3)), np.empty((0, 3)), []) == np.inf


def test_curled_chain_touching_itself_reports_penetration():
    """A chain curled until its links overlap has a self clearance of at most -2H (and the planar chain agrees)."""
    q = np.zeros(16)
    q[0::2] = 0.9  # yaw only: a planar curl that closes on itself
    assert body.self_clearance(q, A, B) <= 0.0
    assert sb.self_clearance(q, A, B) <= -2 * H
