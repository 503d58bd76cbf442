"""The kinematic reference: exact floors hold at every step, and the check is what holds them."""

from pathlib import Path

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.control.reference import Reference
from tenseg_sim.redundancy import Step, make_solver
from tenseg_sim.robot import body, kinematics
from tenseg_sim.studies.generators import generate

CREEP = Path(__file__).parent / "data" / "creep-20.toml"


def _towards_obstacles(ref, rng):
    """A 1 mm end-effector displacement towards the nearest obstacle, with some noise."""
    ee = kinematics.forward(ref.q, ref.scenario.robot.b)[1]
    c = ref.scenario.centers[np.argmin(np.linalg.norm(ref.scenario.centers - ee, axis=1))]
    d = (c - ee) / np.linalg.norm(c - ee) + 0.5 * rng.normal(size=2)
    return 0.001 * d / np.linalg.norm(d)


def _drive(sc, solver, steps, rng):
    """Step a reference; yield (gaps before, gaps after, clearances before, clearances after, dq)."""
    ref = Reference(sc, Step(), make_solver(solver))
    for _ in range(steps):
        before = ref.gaps(ref.q)[0], ref.clearances(ref.q)
        report = ref.advance(_towards_obstacles(ref, rng))
        yield before[0], ref.gaps(ref.q)[0], before[1], ref.clearances(ref.q), report


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), solver=st.sampled_from(["daqp", "paper", "osqp"]))
@example(seed=4061, solver="daqp")  # DAQP called a relaxed step infeasible at 1e-11 (see daqp_solver)
def test_reference_steps_keep_every_exact_distance_at_or_above_its_floor(seed, solver):
    sc = generate("dense", seed)
    rng = np.random.default_rng(seed)
    margin = Step().margin
    for gaps0, gaps1, clear0, clear1, _ in _drive(sc, solver, 60, rng):
        assert np.all(gaps1 >= np.minimum(gaps0, 0.0))
        assert np.all(clear1 >= np.minimum(clear0, margin))


def test_without_the_exact_check_linear_steps_cross_the_floors():
    """The check fires: the plain linearised steps of the same problems do go below their floors."""
    sc = Scenario.load(CREEP)
    rng = np.random.default_rng(0)
    solver = make_solver("daqp")
    ref = Reference(sc, Step(), solver)
    crossed = corrected = 0
    for _ in range(300):
        dp = _towards_obstacles(ref, rng)
        linear = solver.solve(ref.step.build(ref.current._replace(dp=dp))).dq
        floors = np.minimum(ref.gaps(ref.q)[0], 0.0)
        crossed += bool((ref.gaps(ref.q + linear)[0] < floors).any())
        report = ref.advance(dp)
        corrected += report.corrections > 0 or report.scale < 1.0
    assert crossed > 0 and corrected >= crossed


def test_no_step_moves_a_body_point_more_than_point_step():
    sc = generate("dense", 3)
    rng = np.random.default_rng(3)
    ref = Reference(sc, Step(), make_solver("daqp"))
    r = sc.robot
    for _ in range(100):
        q0 = ref.q.copy()
        ref.advance(_towards_obstacles(ref, rng) * 5.0)
        assert body.displacements(q0, ref.q, r.a, r.b).max() <= Step().point_step * (1 + 1e-9)


def test_the_pinv_baseline_reference_is_not_checked_and_enters_obstacles():
    sc = Scenario.load("default")
    ref = Reference(sc, Step(), make_solver("pinv"))
    goal = np.asarray(sc.goal)
    for _ in range(800):
        ee = kinematics.forward(ref.q, sc.robot.b)[1]
        ref.advance(0.001 * (goal - ee) / max(np.linalg.norm(goal - ee), 1e-3))
        if ref.clearances(ref.q).min() <= 0:
            break
    assert ref.clearances(ref.q).min() <= 0
