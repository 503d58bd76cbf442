import shlex
from pathlib import Path

import mujoco
import numpy as np
import pytest

from tenseg_sim import cli
from tenseg_sim.cli import commands
from tenseg_sim.config.scenario import Obstacle, Robot, Scenario
from tenseg_sim.robot import statics
from tenseg_sim.sim import model

MODELS = Path(__file__).resolve().parents[1] / "models"
SCENES = sorted(MODELS.glob("*/scene.xml"))


def _scenario(n):
    robot = Robot(n, 0.03, 0.05)
    return Scenario.for_robot(robot)


def test_every_segment_count_up_to_50_compiles():
    for n in range(1, 51):
        m = model.compile_model(_scenario(n))
        assert (m.njnt, m.ntendon, m.nu) == (n, 2 * n, 2 * n)
        assert m.nsite == 2 * (n + 1) + 1


def test_models_folder_holds_shipped_scenarios_and_4_8_16():
    names = {p.parent.name for p in SCENES}
    assert {"default", "narrow-gap", "free", "spatial-default", "tenseg_4", "tenseg_8", "tenseg_16"} <= names


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.parent.name)
def test_model_files_are_not_stale(scene):
    """Each file equals what the command in its header writes today."""
    command = scene.read_text().splitlines()[1].strip()
    argv = shlex.split(command)[1:]
    sc = commands._scenario_for_model(cli.parser().parse_args(argv))
    generator = commands._model_module(sc)  # the planar or the spatial generator
    robot_xml, scene_xml = generator.scene_xml(sc, command)
    assert scene.read_text() == scene_xml, f"stale; run: make models ({command})"
    assert (scene.parent / generator.robot_filename(sc.robot)).read_text() == robot_xml


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.parent.name)
def test_shipped_model_steps_one_second_under_random_commands_without_warnings(scene):
    m = mujoco.MjModel.from_xml_path(str(scene))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    home = d.ctrl.copy()
    rng = np.random.default_rng(0)
    while d.time < 1.0:
        d.ctrl[:] = home + rng.uniform(-1e-3, 1e-3, m.nu)
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning)
    assert np.all(np.isfinite(d.qpos))


def test_scene_file_equals_in_memory_model(tmp_path):
    sc = Scenario.load("default")
    files = model.write(sc, tmp_path / "scene.xml", "test")
    from_file = mujoco.MjModel.from_xml_path(str(files.scene))
    in_memory = model.compile_model(sc)
    for attr in ("nbody", "ngeom", "ntendon", "nu", "nkey"):
        assert getattr(from_file, attr) == getattr(in_memory, attr)
    np.testing.assert_allclose(from_file.geom_size, in_memory.geom_size)
    np.testing.assert_allclose(from_file.dof_damping, in_memory.dof_damping, rtol=1e-5)


def test_home_keyframe_is_start_pose_with_its_commands():
    sc = Scenario.load("default")
    m = model.compile_model(sc)
    key = m.key("home")
    np.testing.assert_allclose(key.qpos, sc.start)
    cmd = statics.inverse(sc.start, sc.robot.a, sc.robot.b, sc.robot.stiffness, sc.robot.preload)
    np.testing.assert_allclose(key.ctrl, cmd.interleaved())


def _contacts(m, d):
    geoms = [(m.geom(c.geom1).name, m.geom(c.geom2).name) for c in d.contact[: d.ncon]]
    return geoms


def test_links_collide_with_obstacles_and_with_non_adjacent_links_only():
    """Random poses: links are in contact exactly when two non-adjacent ones touch; an obstacle is reported."""
    from tenseg_sim.robot import body

    robot = Robot(8, 0.03, 0.05)
    m = model.compile_model(Scenario.for_robot(robot))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    lim = robot.working_limit
    touching = 0
    for _ in range(300):
        curl = rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 1.0, robot.segments)  # the same way: may fold over
        d.qpos[:] = lim * (curl if rng.random() < 0.5 else rng.uniform(-1, 1, robot.segments))
        mujoco.mj_forward(m, d)
        apart = body.self_clearance(d.qpos, robot.a, robot.b)
        links = {tuple(sorted(int(m.body(int(m.geom_bodyid[g])).name.rsplit("_", 1)[1]) for g in c.geom))
                 for c in d.contact[: d.ncon]}
        assert all(b - a >= 2 for a, b in links)  # never adjacent links
        assert (d.ncon > 0) == (apart <= 1e-9), apart
        touching += d.ncon > 0
    assert touching > 0  # some random poses do fold over
    # an obstacle overlapping the body is reported too
    sc = Scenario("t", robot, (0.6, 0.3), (0.3,) * 8)
    spec = model.build(sc)
    spec.worldbody.add_geom(name="obstacle_hit", default=spec.find_default("obstacle"),
                            size=[0.03, 0.05, 0], pos=[0.45, 0.0, 0])
    m2 = spec.compile()
    d2 = mujoco.MjData(m2)
    d2.qpos[:] = 0.0
    mujoco.mj_forward(m2, d2)
    pairs = _contacts(m2, d2)
    assert pairs and all("obstacle_hit" in p for p in pairs)


def test_mesh_geometry_matches_planar_triangles():
    """mj_geomDistance to an obstacle equals the analytic triangle clearance."""
    from tenseg_sim.robot import geometry

    sc = Scenario("t", Robot(5, 0.03, 0.05), (0.3, 0.3), (0.2,) * 5,
                  (Obstacle((0.3, -0.1), 0.04),))
    m = model.compile_model(sc)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    ob = m.geom("obstacle_0").id
    robot_geoms = [g for g in range(m.ngeom) if m.geom_group[g] == 3]
    mj = min(mujoco.mj_geomDistance(m, d, g, ob, 1.0, None) for g in robot_geoms)
    analytic = geometry.body_clearance(sc.start, 0.03, 0.05, sc.centers, sc.radii)[0]
    assert mj == pytest.approx(analytic, abs=1e-6)


def test_hinge_damping_is_the_robots_physical_value_or_its_ratio_of_critical():
    robot = Robot(10, 0.03, 0.05, damping=0.07)
    m = model.compile_model(Scenario.for_robot(robot))
    np.testing.assert_allclose(m.dof_damping, 0.07)
    ratio = Robot(10, 0.03, 0.05, damping_ratio=0.5)
    spec = model.build(Scenario.for_robot(ratio))
    np.testing.assert_allclose(spec.compile().dof_damping, 0.5 * model.critical_damping(spec, ratio))


@pytest.mark.parametrize(("field", "value", "fragment"), [
    ("damping", 0.0, "robot.damping: must be > 0"), ("damping_ratio", -1.0, "robot.damping_ratio: must be >= 0")])
def test_bad_damping_is_refused(field, value, fragment):
    from tenseg_sim.errors import ScenarioError

    with pytest.raises(ScenarioError, match=fragment):
        Robot(10, 0.03, 0.05, **{field: value})
