import mujoco
import numpy as np

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.robot import body, geometry
from tenseg_sim.sim import model
from tenseg_sim.sim.monitor import SELF_PRUNE, ContactMonitor


def _robot_and_obstacle_geoms(m):
    names = [m.body(int(m.geom_bodyid[g])).name for g in range(m.ngeom)]
    robot = [g for g in range(m.ngeom) if names[g].startswith("link_") and m.geom_group[g] == 3]
    obstacles = [g for g in range(m.ngeom) if names[g].startswith("obstacle_")]
    return names, robot, obstacles


def test_pruned_clearance_equals_brute_force_and_the_analytic_body_distance():
    sc = Scenario.load("default")
    m = model.compile_model(sc)
    d = mujoco.MjData(m)
    mon = ContactMonitor(m)
    _, robot, obstacles = _robot_and_obstacle_geoms(m)
    rng = np.random.default_rng(0)
    near = 0
    for _ in range(40):  # poses clear of the obstacles (pairs pruned) and touching them (every pair measured)
        d.qpos[:] = rng.uniform(-0.5, 0.5, m.nq)
        mujoco.mj_forward(m, d)
        brute = min(mujoco.mj_geomDistance(m, d, r, o, 10.0, None) for r in robot for o in obstacles)
        assert mon.clearance(d, sc.robot.a, sc.robot.b) == brute
        analytic = geometry.body_clearance(d.qpos, sc.robot.a, sc.robot.b, sc.centers, sc.radii).min()
        near += analytic < SELF_PRUNE
        if brute > 0:  # (penetration depths are defined differently)
            assert abs(brute - analytic) < 1e-6
        else:
            assert analytic <= 0
    assert 0 < near < 40


def test_self_clearance_equals_mujoco_over_all_non_adjacent_pairs_and_the_analytic_distance():
    sc = Scenario.load("curl")
    m = model.compile_model(sc)
    d = mujoco.MjData(m)
    mon = ContactMonitor(m)
    names, robot, _ = _robot_and_obstacle_geoms(m)
    link = {g: int(names[g].rsplit("_", 1)[1]) for g in robot}
    rng = np.random.default_rng(1)
    for _ in range(20):
        d.qpos[:] = np.asarray(sc.start) * rng.uniform(0.8, 1.6) + rng.normal(scale=0.05, size=m.nq)
        mujoco.mj_forward(m, d)
        brute = min(mujoco.mj_geomDistance(m, d, g1, g2, 10.0, None)
                    for g1 in robot for g2 in robot if link[g2] >= link[g1] + 2)
        assert mon.self_clearance(d, sc.robot.a, sc.robot.b) == brute
        analytic = body.self_clearance(d.qpos, sc.robot.a, sc.robot.b)
        if brute > 0:
            assert abs(brute - analytic) < 1e-6
        else:
            assert analytic <= 0


def test_contacts_are_counted_and_the_first_one_named():
    sc = Scenario.load("default")
    m = model.compile_model(sc)
    d = mujoco.MjData(m)
    mon = ContactMonitor(m)
    d.qpos[:] = 0.0
    d.qpos[0] = np.arctan2(0.165, 0.81 - sc.robot.b)  # aim the straight chain at obstacles[0]
    mujoco.mj_step(m, d)
    mon.count(d)
    assert mon.contacts > 0 and mon.self_contacts == 0
    assert mon.first_contact[2] == "obstacle_0" and mon.first_contact[1].startswith("link_")


def test_a_body_folded_into_itself_is_counted_as_self_contact_and_named():
    """The monitor fires: a 10-segment chain at 0.9 rad per joint overlaps itself."""
    sc = Scenario.load("free")
    m = model.compile_model(sc)
    d = mujoco.MjData(m)
    mon = ContactMonitor(m)
    d.qpos[:] = 0.9
    mujoco.mj_step(m, d)
    mon.count(d)
    assert mon.self_contacts > 0 and mon.contacts == 0
    t, first, second = mon.first_self_contact
    assert first.startswith("link_") and second.startswith("link_")
    assert abs(int(first.rsplit("_", 1)[1]) - int(second.rsplit("_", 1)[1])) >= 2
    assert mon.self_clearance(d, sc.robot.a, sc.robot.b) < 0


def test_adjacent_links_never_count_as_contacts():
    """They touch at the hinge by design; the model excludes each such pair."""
    sc = Scenario.load("free")
    m = model.compile_model(sc)
    d = mujoco.MjData(m)
    mon = ContactMonitor(m)
    d.qpos[:] = 0.0
    for _ in range(200):
        mujoco.mj_step(m, d)
        mon.count(d)
    assert mon.self_contacts == 0 and m.nexclude == sc.robot.segments
