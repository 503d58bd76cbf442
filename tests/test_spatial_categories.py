"""Spatial success-benchmark cases: valid, seeded, reproducible; witnesses hold at dense states; the check fires."""

import tomllib

import numpy as np
import pytest

from tenseg_sim.config.spatial_scenario import SpatialRobot, SpatialScenario, Sphere
from tenseg_sim.errors import UnknownNameError
from tenseg_sim.robot import spatial_body, spatial_kinematics
from tenseg_sim.studies import spatial_benchmark
from tenseg_sim.studies.spatial_benchmark import SPATIAL_CATEGORIES, WITNESS_MARGIN, spatial_witness_ok
from tenseg_sim.studies.spatial_witness import displacement

#: Seeds per category (few: generation takes seconds); tube seed 2 is narrow, seed 0 wide.
SEEDS = {"clutter": (0, 1), "blocking": (0,), "tube": (0, 2), "curled": (0,), "long": (0,)}


@pytest.fixture(scope="module")
def cases():
    return {name: [SPATIAL_CATEGORIES[name].make(s) for s in seeds] for name, seeds in SEEDS.items()}


def _dense(witness, robot, step=0.003):
    """States along the witness's straight motions, at most ``step`` of triangle-vertex travel apart [m]."""
    out = [witness[:1]]
    for q1, q2 in zip(witness[:-1], witness[1:], strict=True):
        k = max(1, int(np.ceil(displacement(q1, q2, robot.a, robot.b) / step)))
        out.append(q1 + np.linspace(0.0, 1.0, k + 1)[1:, None] * (q2 - q1))
    return np.vstack(out)


def test_every_category_makes_valid_witnessed_cases(cases):
    for name, made in cases.items():
        for case in made:
            sc = case.scenario
            assert case.category == name and case.witness is not None, (name, case.facts)
            again = SpatialScenario.from_dict(tomllib.loads(sc.to_toml()))  # validation of the written file
            assert again == sc
            assert again.check_reachable() is again
            assert spatial_witness_ok(sc, case.witness)
            assert np.allclose(case.witness[0], sc.start)
            ee = spatial_kinematics.forward(case.witness[-1], sc.robot.b)[1]
            assert np.linalg.norm(ee - np.asarray(sc.goal)) < 1e-9


def test_witnesses_keep_half_the_margin_at_dense_states(cases):
    """Independent of the advancement: exact clearances (``spatial_body``) every 3 mm of vertex travel."""
    for name in ("clutter", "blocking", "curled", "tube"):
        for case in cases[name]:
            sc, r = case.scenario, case.scenario.robot
            starts, ends, radii = sc.arrays()
            states = _dense(case.witness, r)
            obstacle = min(spatial_body.clearance(q, r.a, r.b, starts, ends, radii) for q in states)
            assert obstacle >= 0.5 * WITNESS_MARGIN - 0.003, (case.scenario.name, obstacle)
            itself = min(spatial_body.self_clearance(q, r.a, r.b) for q in states[::5])
            assert itself >= 0.5 * WITNESS_MARGIN, (case.scenario.name, itself)


def test_cases_are_seeded_and_reproducible(cases):
    first = cases["curled"][0]  # SPATIAL_CATEGORIES["curled"].make(0)
    again = spatial_benchmark.spatial_cases(1, categories=["curled"])[0]  # made afresh, from seed 0 again
    assert again.seed == first.seed == 0
    assert again.scenario == first.scenario and np.array_equal(again.witness, first.witness)
    assert again.facts == first.facts
    assert cases["clutter"][0].scenario != cases["clutter"][1].scenario
    with pytest.raises(UnknownNameError):
        spatial_benchmark.spatial_cases(1, categories=["maze"])


def test_categories_keep_their_word(cases):
    for case in cases["clutter"]:
        assert 6 <= case.scenario.robot.segments <= 24 and 6 <= case.facts["obstacles"] <= 12
        assert not case.facts["straight_motion_clear"]
    assert 30 <= cases["long"][0].scenario.robot.segments <= 50
    assert not cases["blocking"][0].facts["ee_segment_clear"]  # the straight way is blocked
    assert cases["blocking"][0].facts["blockers"] >= 1
    curled = cases["curled"][0]
    q0 = np.abs(curled.scenario.start)
    assert q0.sum() >= 0.7 * curled.scenario.robot.segments * curled.scenario.robot.working_limit
    assert np.abs(q0[0::2]).max() > 0.5 and np.abs(q0[1::2]).max() > 0.5  # curled in yaw and in pitch
    for case in cases["tube"]:
        assert case.facts["wall_spheres"] >= 20
        assert case.facts["narrow"] == (case.seed % 3 == 2)


def test_narrow_tube_passes_exact_geometry_but_not_the_sphere_cover(cases):
    """The narrowest passage is below the sphere cover of the links; the exact witness still passes."""
    narrow = next(c for c in cases["tube"] if c.facts["narrow"])
    facts, sc, r = narrow.facts, narrow.scenario, narrow.scenario.robot
    cover = float(np.hypot(r.a, r.b)) + 0.005  # sphere about a hinge holding its links' triangles [m]
    assert facts["cover_radius"] == pytest.approx(cover)
    assert facts["passage_radius"] < cover
    # at the goal, a sphere about a hinge inside the tube overlaps its wall; the exact body keeps the margin
    starts, _, radii = sc.arrays()
    joints = spatial_kinematics.forward(narrow.witness[-1], r.b)[0]
    to_wall = np.linalg.norm(joints[:, None] - starts[None], axis=2) - radii[None]
    assert to_wall[-3:].min() < cover
    assert spatial_body.clearance(narrow.witness[-1], r.a, r.b, *sc.arrays()) >= WITNESS_MARGIN
    assert spatial_witness_ok(sc, narrow.witness)
    wide = next(c for c in cases["tube"] if not c.facts["narrow"])
    assert wide.facts["passage_radius"] > wide.facts["cover_radius"]


def test_a_witness_moved_through_an_obstacle_between_clear_waypoints_is_rejected():
    robot = SpatialRobot(6, 0.03, 0.05)
    q1 = np.zeros(6)
    q2 = np.array([0.9, 0.0, 0.0, 0.0, 0.0, 0.0])  # the chain sweeps sideways in the horizontal plane
    mid = spatial_kinematics.forward(0.5 * (q1 + q2), robot.b)[1]
    ball = Sphere(tuple(float(v) for v in mid), 0.02)
    goal = tuple(float(v) for v in spatial_kinematics.forward(q2, robot.b)[1])
    sc = SpatialScenario("through", robot, goal, tuple(q1), (ball,))
    for q in (q1, q2):  # both waypoints are clear by far more than the margin
        assert spatial_body.clearance(q, robot.a, robot.b, *sc.arrays()) > 3 * WITNESS_MARGIN
    assert not spatial_witness_ok(sc, np.array([q1, q2]))
    lift = np.array([0.45, -0.6, 0.0, 0.0, 0.0, 0.0])  # over the ball: pitch hinge 2 raises the chain
    assert spatial_witness_ok(sc, np.array([q1, lift, q2]))
    assert spatial_witness_ok(SpatialScenario("free", robot, goal, tuple(q1)), np.array([q1, q2]))


def test_a_witness_must_start_at_the_start_and_end_on_the_goal(cases):
    case = cases["clutter"][0]
    w = case.witness
    assert not spatial_witness_ok(case.scenario, None)
    assert not spatial_witness_ok(case.scenario, w[1:])  # not from the start
    assert not spatial_witness_ok(case.scenario, w[:-1])  # not onto the goal
    assert not spatial_witness_ok(case.scenario, w[:, :-1])  # wrong shape
