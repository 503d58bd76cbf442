"""The wall time's split in metrics.json, and the per-step work done once (issue 29, issue 25 item 6)."""

import time

import numpy as np
import pytest

from tenseg_sim.control.reference import Reference, StepLog
from tenseg_sim.errors import PlanningError, SolverError
from tenseg_sim.motion import strategy as strategy_module
from tenseg_sim.redundancy import make_solver
from tenseg_sim.robot import body, nearest, statics
from tenseg_sim.sim import simulation
from tenseg_sim.sim.resolve import resolve
from tenseg_sim.studies.generators import generate

PARTS = ("plan_time", "rollout_time", "control_time", "physics_time", "record_time", "other_time")


@pytest.fixture(scope="module")
def small():
    """A short global run: 4 segments, one obstacle."""
    return simulation.run(*resolve(generate("random", 0, 4, 1), "global", []))


def test_the_wall_time_is_the_sum_of_its_parts_and_the_rest_is_small(small):
    m = small.metrics
    assert sum(m[k] for k in PARTS) == pytest.approx(m["wall_time"], abs=1e-9)
    assert all(m[k] >= 0.0 for k in PARTS)
    assert m["other_time"] < 0.25 * m["wall_time"]
    assert m["rollout_time"] == m["strategy"]["rollout"]["time_s"] > 0.0
    assert m["motion_plan_time"] == 0.0  # the rollout reached the goal: no joint-space plan


def test_plan_time_counts_the_joint_space_planning(monkeypatch):
    from tenseg_sim.motion import motion_planning

    def planner(*args, **kwargs):
        time.sleep(0.05)
        raise PlanningError("no plan (a stand-in planner)")

    monkeypatch.setattr(strategy_module, "rollout", lambda *args: (False, "told to plan"))
    monkeypatch.setattr(motion_planning, "plan_motion", planner)
    m = simulation.run(*resolve(generate("random", 0, 4, 1), "global", [])).metrics
    plans = m["strategy"]["plans"]
    assert len(plans) == 1 and m["motion_plan_time"] >= plans[0]["time_s"] >= 0.05
    assert m["plan_time"] > m["motion_plan_time"]  # the end-effector path, and the plan
    assert sum(m[k] for k in PARTS) == pytest.approx(m["wall_time"], abs=1e-9)


def test_the_reference_computes_the_exact_values_of_a_pose_once(monkeypatch):
    sc, ctl = resolve(generate("random", 3, 8, 4), "global", [])
    ref = Reference(sc, ctl.step, make_solver(ctl.solver))
    calls = []
    gaps = body.obstacle_gaps
    monkeypatch.setattr(body, "obstacle_gaps", lambda *args: calls.append(args[0].copy()) or gaps(*args))
    first = ref.clearances(ref.q)
    assert ref.clearances(ref.q.copy()) is first and len(calls) == 1
    np.testing.assert_array_equal(first, gaps(ref.q, sc.robot.a, sc.robot.b, sc.centers, sc.radii,
                                              2.0 * ctl.step.margin))
    ref.advance(np.array([0.001, 0.0]))
    assert list(ref._memo) == [ref.q.tobytes()]  # only the new reference's values are kept
    before = len(calls)
    ref.clearances(ref.q)  # the step's exact check computed it: the next step's floors reuse it
    assert len(calls) == before


@pytest.mark.parametrize("n", [3, 10, 30])
def test_the_nearest_pairs_are_those_of_the_full_distance_matrices_at_few_exact_distances(n):
    """:mod:`tenseg_sim.robot.nearest` against every pair's exact distance (``body.obstacle_gaps``, ``self_gaps``)."""
    rng, a, b, prune = np.random.default_rng(n), 0.03, 0.05, 0.002
    evaluated = []
    for _ in range(60):
        q = rng.uniform(0.0, 0.5) * np.ones(n) + rng.normal(scale=0.1, size=n)  # curls: pairs near and far
        m = int(rng.integers(0, 10))
        centers, radii = rng.uniform(-0.6, 0.6, (m, 2)), rng.uniform(0.02, 0.1, m)
        least, near, count = nearest.near_obstacles(q, a, b, centers, radii, prune)
        gaps = body.obstacle_gaps(q, a, b, centers, radii)
        assert (least == gaps.min() and np.array_equal(near, gaps <= gaps.min() + prune)) if m else least == np.inf
        least, near, count = nearest.near_links(q, a, b, prune)
        gaps = body.self_gaps(q, a, b)
        assert least == gaps.min() and np.array_equal(near, np.triu(gaps <= gaps.min() + prune))
        evaluated.append(count / max(1, np.isfinite(gaps).sum() // 2))
    assert n < 10 or np.median(evaluated) < 0.5  # the bounds spare most exact distances of a long chain


def _torque_commands_in_numpy(q, tau, a, b, k, preload, min_tension, max_tension):
    """The formulas of :func:`statics.torque_commands` as numpy expressions (its documented steps)."""
    h = 0.5 * q
    c, s = np.cos(h), np.sin(h)
    arm_l, arm_r = b * s + a * c, a * c - b * s
    ll, lr = 2.0 * (b * c - a * s), 2.0 * (b * c + a * s)
    low = min_tension * preload
    t_l = (2.0 * preload * arm_r + tau) / (2.0 * a * c)
    t_r = 2.0 * preload - t_l
    spring = 3.0 * k * (arm_l ** 2 + arm_r ** 2)
    push_l, push_r = t_r < low, t_l < low
    t_l = np.where(push_l, (tau + low * arm_r) / arm_l, np.where(push_r, low, t_l))
    t_r = np.where(push_r, (low * arm_l - tau) / arm_r, np.where(push_l, low, t_r))
    cap_l = np.minimum(max_tension * preload, (spring - low * lr) / ll)
    cap_r = np.minimum(max_tension * preload, (spring - low * ll) / lr)
    saturated = (t_l > cap_l) | (t_r > cap_r)
    t_l, t_r = np.minimum(t_l, cap_l), np.minimum(t_r, cap_r)
    stiff = k * (arm_l ** 2 + arm_r ** 2) - (t_l * ll + t_r * lr) / 4.0
    return (ll - t_l / k, lr - t_r / k, t_l, t_r, stiff), saturated


def test_the_compiled_torque_commands_give_the_numpy_formulas_bit_for_bit():
    rng = np.random.default_rng(7)
    for scale in (0.01, 0.5, 5.0, 1e9):
        q, tau = rng.uniform(-1.1, 1.1, 40), rng.normal(0.0, scale, 40)
        cmd, saturated = statics.torque_commands(q, tau, 0.03, 0.05, 2000.0, 8.0, 0.1, 3.0)
        want, want_saturated = _torque_commands_in_numpy(q, tau, 0.03, 0.05, 2000.0, 8.0, 0.1, 3.0)
        for got, expected in zip(cmd, want, strict=True):
            np.testing.assert_array_equal(got, expected)
        np.testing.assert_array_equal(saturated, want_saturated)


def test_a_reference_retracing_a_logged_one_takes_its_steps_until_they_part():
    sc, ctl = resolve(generate("random", 3, 8, 4), "global", [])

    def fresh() -> Reference:
        return Reference(sc, ctl.step, make_solver(ctl.solver))

    leader, follower, solving = fresh(), fresh(), fresh()
    leader.log = follower.replay = StepLog()
    dps = [0.001 * np.array([np.cos(0.1 * k), np.sin(0.1 * k)]) for k in range(12)]
    for dp in dps:
        leader.advance(dp)
    solves = []
    solve = follower.solver.solve
    follower.solver.solve = lambda problem: solves.append(1) or solve(problem)
    for dp in dps[:8]:
        taken, solved = follower.advance(dp), solving.advance(dp)
        np.testing.assert_array_equal(follower.q, solving.q)
        assert taken.status == solved.status and taken.problem is None
        # what the gate and the driver read of a replayed pose, brought by the log, is what solving computes
        assert follower._current is None and all(("state",) not in values for values in follower._memo.values())
        np.testing.assert_array_equal(follower.ee, solving.current.ee)
        np.testing.assert_array_equal(follower.link_clearances(follower.q),
                                      body.obstacle_gaps(solving.q, sc.robot.a, sc.robot.b, sc.centers, sc.radii,
                                                         2.0 * ctl.step.margin).min(axis=1))
    for got, want in zip(follower.current, solving.current, strict=True):  # the state, evaluated on demand
        assert got is want or np.array_equal(got, want)
    assert not solves  # every step so far came from the log
    problem = follower.last_problem(taken)
    np.testing.assert_array_equal(problem.G, solved.problem.G)
    np.testing.assert_array_equal(problem.h, solved.problem.h)
    taken, solved = follower.advance(0.5 * dps[8]), solving.advance(0.5 * dps[8])  # the references part
    np.testing.assert_array_equal(follower.q, solving.q)
    assert solves and taken.problem is not None
    follower.advance(dps[9])  # and stay parted: the log is done
    assert len(solves) >= 2


def test_a_failed_solve_where_the_references_part_leaves_the_logged_step_to_the_diagnosis():
    sc, ctl = resolve(generate("random", 3, 8, 4), "global", [])
    leader, follower = (Reference(sc, ctl.step, make_solver(ctl.solver)) for _ in range(2))
    leader.log = follower.replay = StepLog()
    dps = [0.001 * np.array([np.cos(0.1 * k), np.sin(0.1 * k)]) for k in range(4)]
    for dp in dps:
        leader.advance(dp)
    for dp in dps[:3]:
        taken = follower.advance(dp)
    assert taken.problem is None  # from the log

    def fail(problem):
        raise SolverError("infeasible (forced)")

    follower.solver.solve = fail
    with pytest.raises(SolverError):
        follower.advance(0.5 * dps[3])  # the references part, and the solve fails
    assert follower.last_problem(taken).G.shape[1] == sc.robot.segments  # the logged step's QP, solved again
