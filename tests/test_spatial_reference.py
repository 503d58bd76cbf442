"""The spatial reference: the acceleration governor and the pace of the planar long chains, in 3D."""

import numpy as np
import pytest

from tenseg_sim.config.settings import TrackingSettings
from tenseg_sim.config.spatial_scenario import SpatialScenario
from tenseg_sim.control.governor import Governor
from tenseg_sim.control.spatial_reference import SpatialReference
from tenseg_sim.redundancy import make_solver
from tenseg_sim.redundancy.limits import JointWorkingLimit, ObstacleDistance, SelfDistance
from tenseg_sim.redundancy.spatial_step import SpatialStep
from tenseg_sim.robot import spatial_body, spatial_kinematics
from tenseg_sim.sim import spatial_model

pytestmark = pytest.mark.xdist_group("spatial")

#: 40 modules in a gentle 3D curl, a ball on the way sideways.
LONG = {
    "name": "long-40",
    "robot": {"kind": "spatial", "segments": 40, "a": 0.03, "b": 0.05},
    "start": {"q": [0.04, -0.03] * 20},
    "goal": {"position": [2.5, 1.5, -0.5]},
    "obstacles": [{"center": [3.2, 1.4, -0.4], "radius": 0.1}],
}


@pytest.fixture(scope="module")
def scene():
    sc = SpatialScenario.from_dict(LONG)
    gov = Governor(spatial_model.build(sc).compile(), sc.robot, TrackingSettings(authority=0.5), 0.01)
    return sc, gov


def _run(sc, governor, gov, steps=120):
    """Demand ratios of every step's change, and which steps were forced, at 0.2 m/s sideways from rest."""
    step = SpatialStep(limits=(JointWorkingLimit(), ObstacleDistance(), SelfDistance()))
    ref = SpatialReference(sc.start, make_solver("daqp"), governor, sc.arrays(), sc.robot.a, sc.robot.b)
    ratios, forced, clear = [], [], []
    for _ in range(steps):
        q, prev = ref.q.copy(), ref.dq.copy()
        out = ref.advance(step, np.array([0.0, 2e-3, 0.0]), None)
        ratios.append(float(gov.excess(q, ref.dq - prev)))
        forced.append(out.forced)
        clear.append(spatial_body.clearance(ref.q, sc.robot.a, sc.robot.b, *sc.arrays()))
    return np.array(ratios), np.array(forced), ref, np.array(clear)


def test_a_governed_spatial_reference_changes_its_increment_within_the_bound_where_an_ungoverned_one_jumps(scene):
    sc, gov = scene
    governed, forced, ref, clear = _run(sc, gov, gov)
    free = _run(sc, None, gov)[0]
    assert free.max() > 10.0  # at once from rest: far beyond what the weakest hinge's springs exert back
    assert np.all(governed[~forced] <= 1.0 + 1e-6) and governed[~forced].size > 0.9 * governed.size
    assert np.linalg.norm(ref.q - np.asarray(sc.start)) > 0.0  # it moves, gently
    assert clear.min() > 0.0


def test_a_forced_spatial_step_slows_the_reference_down(scene):
    """An increment heading into a ball: no governed change passes the exact check, so the step is forced."""
    sc, gov = scene
    _, _, ee, _, jacobian = spatial_kinematics.kernel(np.asarray(sc.start, dtype=float), sc.robot.b)
    ball = {"center": list(ee + [0.0, 0.06, 0.0]), "radius": 0.03}
    near = SpatialScenario.from_dict({**LONG, "obstacles": [ball]})
    ref = SpatialReference(near.start, make_solver("daqp"), gov, near.arrays(), sc.robot.a, sc.robot.b)
    step = SpatialStep(limits=(JointWorkingLimit(), ObstacleDistance()))
    ref.dq = np.linalg.pinv(jacobian) @ np.array([0.0, 0.05, 0.0])  # 5 cm a step towards the ball
    out = ref.advance(step, np.zeros(3), None)
    assert out.forced and out.governed < 1.0 and ref.pace < 1.0
    assert spatial_body.clearance(ref.q, sc.robot.a, sc.robot.b, *near.arrays()) > 0.0


def test_a_spatial_reference_brakes_within_what_its_springs_exert_back_where_holding_at_once_would_not(scene):
    sc, gov = scene
    step = SpatialStep(limits=(JointWorkingLimit(), ObstacleDistance(), SelfDistance()))
    ref = SpatialReference(sc.start, make_solver("daqp"), gov, sc.arrays(), sc.robot.a, sc.robot.b)
    for _ in range(100):  # up to speed, sideways
        ref.advance(step, np.array([0.0, 2e-3, 0.0]), None)
    assert gov.excess(ref.q, -ref.dq) > 3.0  # a stop at once: three times what the springs exert back
    ratios = []
    for _ in range(200):
        q, prev = ref.q.copy(), ref.dq.copy()
        out = ref.brake(step)
        ratios.append(float(gov.excess(q, ref.dq - prev)))
        assert out.status == "held" and not out.forced
        if not ref.dq.any():
            break
    assert max(ratios) <= 1.0 + 1e-6 and len(ratios) > 3  # gently, over several steps
    assert not ref.dq.any()  # to a stop
