import mujoco
import numpy as np
import pytest

from tenseg_sim.config.spatial_scenario import Capsule, SpatialRobot, SpatialScenario, Sphere
from tenseg_sim.robot import segment, spatial_body, spatial_kinematics, spatial_statics
from tenseg_sim.sim import spatial_model

A, B = 0.03, 0.05
H = 0.5 * segment.THICKNESS


def _scenario(n=8, obstacles=(), gravity=False, start=()):
    return SpatialScenario("t", SpatialRobot(n, A, B, gravity=gravity), (0.2 * n * B, 0.3 * n * B, 0.2 * n * B),
                           start, obstacles)


def _random_q(n, rng, scale=1.0):
    lim = segment.working_limit(A, B)
    return rng.uniform(-scale * lim, scale * lim, n)


@pytest.mark.parametrize("n", [1, 2, 3, 12, 40])
def test_every_segment_count_compiles_with_its_names(n):
    m = spatial_model.compile_model(_scenario(n) if n > 2 else SpatialScenario(
        "t", SpatialRobot(n, A, B), (1.5 * n * B, 0.0, 0.0)))
    assert (m.njnt, m.ntendon, m.nu, m.nsite) == (n, 2 * n, 2 * n, 4 * n + 1)
    assert m.body(f"link_{n}").id and m.site("end_effector").id and m.key("home").id == 0
    assert m.nexclude == n


def test_hinges_alternate_yaw_and_pitch_and_gravity_follows_the_robot():
    m = spatial_model.compile_model(_scenario(4))
    np.testing.assert_array_equal(m.jnt_axis, [[0, 0, 1], [0, 1, 0], [0, 0, 1], [0, 1, 0]])
    np.testing.assert_array_equal(m.opt.gravity, [0, 0, 0])
    np.testing.assert_array_equal(spatial_model.compile_model(_scenario(4, gravity=True)).opt.gravity, [0, 0, -9.81])


def test_bodies_sites_and_meshes_follow_the_forward_kinematics():
    """Random poses: link frames, end effector, base-vertex sites and mesh vertices against the kinematics and body."""
    n = 9
    m = spatial_model.compile_model(_scenario(n))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    tris_of_geom = {f"link_{(t + 1) // 2}_{'lower' if t % 2 == 0 else 'upper'}": t for t in range(2 * n)}
    for _ in range(5):
        q = _random_q(n, rng)
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        joints, rot, ee, _, _ = spatial_kinematics.kernel(q, B)
        tris = spatial_body.triangles(q, A, B)
        np.testing.assert_allclose([d.body(f"link_{k}").xpos for k in range(1, n + 1)], joints, atol=1e-12)
        np.testing.assert_allclose([d.body(f"link_{k}").xmat.reshape(3, 3) for k in range(n + 1)], rot, atol=1e-12)
        np.testing.assert_allclose(d.site("end_effector").xpos, ee, atol=1e-12)
        for name, t in tris_of_geom.items():
            for v, side in ((1, "left"), (2, "right")):
                np.testing.assert_allclose(d.site(f"{name}_{side}").xpos, tris[t, v], atol=1e-12)
            g = m.geom(name).id
            verts = m.mesh_vert[m.mesh_vertadr[m.geom_dataid[g]]:][:6]
            world = d.geom_xpos[g] + verts @ d.geom_xmat[g].reshape(3, 3).T
            normal = np.cross(tris[t, 1] - tris[t, 0], tris[t, 2] - tris[t, 0])
            normal /= np.linalg.norm(normal)
            want = np.vstack([tris[t] + s * H * normal for s in (-1, 1)])  # the prism: the triangle +- half thickness
            dist = np.linalg.norm(world[:, None] - want[None], axis=2)
            assert dist.min(axis=1).max() < 1e-6 and dist.min(axis=0).max() < 1e-6, name


def test_every_module_is_the_planar_segment():
    """The tendon lengths are the planar spring lengths of each hinge angle, whatever the others do."""
    n = 10
    m = spatial_model.compile_model(_scenario(n))
    d = mujoco.MjData(m)
    q = _random_q(n, np.random.default_rng(1))
    d.qpos[:] = q
    mujoco.mj_forward(m, d)
    left, right = segment.spring_lengths(q, A, B)
    np.testing.assert_allclose(d.ten_length, np.stack((left, right), axis=1).reshape(-1), atol=1e-12)


def test_home_keyframe_holds_the_start_pose_with_its_commands():
    sc = _scenario(8, gravity=True, start=tuple(0.3 * np.sin(np.arange(8))))
    m = spatial_model.compile_model(sc)
    np.testing.assert_allclose(m.key("home").qpos, sc.start)
    np.testing.assert_allclose(m.key("home").ctrl, spatial_statics.commands(sc.start, sc.robot).interleaved())


OBSTACLES = (Sphere((0.3, 0.25, 0.1), 0.05), Capsule((0.5, -0.3, -0.2), (0.2, -0.2, 0.3), 0.04),
             Sphere((-0.2, 0.1, 0.3), 0.08))


def test_obstacles_are_static_spheres_and_capsules_in_their_pose():
    m = spatial_model.compile_model(_scenario(8, OBSTACLES))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    types = [m.geom(f"obstacle_{j}").type for j in range(3)]
    assert types == [mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE]
    cap = m.geom("obstacle_1")
    start, end = np.array(OBSTACLES[1].start), np.array(OBSTACLES[1].end)
    np.testing.assert_allclose(d.geom("obstacle_1").xpos, 0.5 * (start + end), atol=1e-12)
    axis = d.geom("obstacle_1").xmat.reshape(3, 3)[:, 2]
    np.testing.assert_allclose(np.abs(axis @ (end - start)), np.linalg.norm(end - start), rtol=1e-9)
    np.testing.assert_allclose(cap.size[:2], [0.04, 0.5 * np.linalg.norm(end - start)])
    for j in range(3):
        assert (m.geom(f"obstacle_{j}").contype, m.geom(f"obstacle_{j}").conaffinity) == (0, 1)
    assert d.geom("floor").xpos[2] < spatial_model.framed_points(_scenario(8, OBSTACLES))[:, 2].min()


def test_mesh_distances_to_obstacles_bracket_the_exact_body_distances():
    """mj_geomDistance (the printed prism) is the swept-ball distance, larger by at most the half thickness."""
    n = 8
    sc = _scenario(n, OBSTACLES)
    m = spatial_model.compile_model(sc)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(2)
    geoms = [f"link_{(t + 1) // 2}_{'lower' if t % 2 == 0 else 'upper'}" for t in range(2 * n)]
    exact_faces = 0
    for _ in range(20):
        q = _random_q(n, rng, 0.7)
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        gaps = spatial_body.obstacle_distances(spatial_body.triangles(q, A, B), *sc.arrays())[0]
        for t, name in enumerate(geoms):
            for j in range(3):
                mj = mujoco.mj_geomDistance(m, d, m.geom(name).id, m.geom(f"obstacle_{j}").id, 10.0, None)
                assert gaps[t, j] - 1e-6 <= mj <= gaps[t, j] + H + 1e-6
                exact_faces += abs(mj - gaps[t, j]) < 1e-6
    assert exact_faces > 0  # where the nearest point lies on a face the two agree


def test_mesh_distances_between_links_bracket_the_exact_self_distances():
    n = 10
    m = spatial_model.compile_model(_scenario(n))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    links = spatial_body.triangle_links(n)
    geoms = [f"link_{(t + 1) // 2}_{'lower' if t % 2 == 0 else 'upper'}" for t in range(2 * n)]
    for _ in range(10):
        q = _random_q(n, rng)
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        pairs, gaps = spatial_body.self_distances(spatial_body.triangles(q, A, B), links)[:2]
        for (i, j), gap in zip(pairs, gaps, strict=True):
            mj = mujoco.mj_geomDistance(m, d, m.geom(geoms[i]).id, m.geom(geoms[j]).id, 10.0, None)
            assert gap - 1e-6 <= mj <= gap + 2 * H + 1e-6


def test_adjacent_links_never_collide_and_non_adjacent_ones_do():
    """Folded random poses: contacts only between links two or more apart; hulls crossing always report one."""
    n = 12
    m = spatial_model.compile_model(_scenario(n))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(4)
    lim = segment.working_limit(A, B)
    touching = 0
    for _ in range(200):
        d.qpos[:] = lim * rng.choice([-1.0, 1.0]) * rng.uniform(0.6, 1.0, n)  # curled one way: folds over
        mujoco.mj_forward(m, d)
        pairs = {tuple(sorted(int(m.body(int(m.geom_bodyid[g])).name.rsplit("_", 1)[1]) for g in c.geom))
                 for c in d.contact[: d.ncon]}
        assert all(j - i >= 2 for i, j in pairs)
        gap = spatial_body.self_clearance(d.qpos, A, B)
        if d.ncon:
            assert gap <= 1e-9
        if gap <= -2 * H + 1e-9:  # the triangles themselves cross: the prisms overlap
            assert d.ncon > 0
        touching += d.ncon > 0
    assert touching > 10


def test_robot_touching_an_obstacle_is_a_contact():
    sc = _scenario(6)
    spec = spatial_model.build(sc)
    spec.worldbody.add_geom(name="obstacle_hit", default=spec.find_default("obstacle"),
                            type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.02, 0, 0], pos=[0.3, 0.0, 0.02])
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert d.ncon > 0 and all("obstacle_hit" in (m.geom(c.geom1).name, m.geom(c.geom2).name)
                              for c in d.contact[: d.ncon])


def _in_view(m, d, camera, points, aspect=4 / 3):
    cam = d.cam(camera)
    local = (points - cam.xpos) @ cam.xmat.reshape(3, 3)  # camera frame: looks along -z
    depth = -local[:, 2]
    tan_v = np.tan(np.radians(m.cam(camera).fovy[0]) / 2)
    return (depth > 0).all() and (np.abs(local[:, 1] / depth) <= tan_v).all() and \
        (np.abs(local[:, 0] / depth) <= aspect * tan_v).all()


@pytest.mark.parametrize("camera", ["oblique", "top"])
def test_cameras_frame_base_start_goal_and_obstacles(camera):
    sc = SpatialScenario.load("spatial-default")
    m = spatial_model.compile_model(sc)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    assert _in_view(m, d, camera, spatial_model.framed_points(sc))
    assert _in_view(m, d, camera, spatial_body.triangles(np.asarray(sc.start), A, B).reshape(-1, 3))


def test_scene_file_includes_the_robot_file_and_equals_the_model(tmp_path):
    sc = SpatialScenario.load("spatial-default")
    files = spatial_model.write(sc, tmp_path / "scene.xml", "test")
    assert files.robot.name == "tenseg_spatial_12.xml"
    from_file = mujoco.MjModel.from_xml_path(str(files.scene))
    in_memory = spatial_model.compile_model(sc)
    for attr in ("nbody", "ngeom", "ntendon", "nu", "nkey", "ncam", "nexclude"):
        assert getattr(from_file, attr) == getattr(in_memory, attr)
    np.testing.assert_allclose(from_file.geom_size, in_memory.geom_size)
    np.testing.assert_allclose(from_file.key_ctrl, in_memory.key_ctrl, rtol=1e-6)  # the XML keeps 7 digits


def test_shipped_model_steps_one_second_without_warnings_or_contacts():
    m = spatial_model.compile_model(SpatialScenario.load("spatial-default"))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    while d.time < 1.0:
        mujoco.mj_step(m, d)
        assert d.ncon == 0
    assert all(w.number == 0 for w in d.warning)
    assert np.abs(d.qpos - m.key("home").qpos).max() < 1e-6
