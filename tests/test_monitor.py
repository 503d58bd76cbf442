import mujoco
import numpy as np

from tenseg_sim import geometry, model
from tenseg_sim.monitor import ContactMonitor
from tenseg_sim.scenario import Scenario


def test_pruned_clearance_equals_brute_force_and_the_analytic_body_distance():
    sc = Scenario.load("default")
    m = model.compile_model(sc)
    d = mujoco.MjData(m)
    mon = ContactMonitor(m)
    robot = [g for g in range(m.ngeom) if m.geom_contype[g] == 1 and m.geom_conaffinity[g] == 0]
    obstacles = [g for g in range(m.ngeom) if m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 1]
    rng = np.random.default_rng(0)
    for _ in range(20):
        d.qpos[:] = rng.uniform(-0.5, 0.5, m.nq)
        mujoco.mj_forward(m, d)
        brute = min(mujoco.mj_geomDistance(m, d, r, o, 10.0, None) for r in robot for o in obstacles)
        assert mon.clearance(d) == brute
        analytic = geometry.body_clearance(d.qpos, sc.robot.a, sc.robot.b, sc.centers, sc.radii).min()
        if brute > 0:  # (penetration depths are defined differently)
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
    assert mon.contacts > 0
    assert mon.first_contact[2] == "obstacle_0" and mon.first_contact[1].startswith("link_")
