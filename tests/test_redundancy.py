import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tenseg_sim import redundancy
from tenseg_sim.config.scenario import Robot
from tenseg_sim.errors import SolverError, UnknownNameError
from tenseg_sim.redundancy import SAFETY_TOL, Step, StepState, kkt_residuals, make_solver, max_violation
from tenseg_sim.redundancy.limits import JointWorkingLimit, ObstacleDistance, StepBound
from tenseg_sim.redundancy.tasks import EndEffector, MinimumMotion
from tenseg_sim.robot import kinematics
from tenseg_sim.robot.segment import working_limit

A, B = 0.03, 0.05
RB = np.hypot(A, B)
QMAX = working_limit(A, B)
EXACT = ("daqp", "osqp")
BOUND = StepBound()


def step_of(margin=0.01, recovery=0.0002):
    """The paper's step with the given obstacle margin and recovery."""
    return Step((MinimumMotion(), EndEffector()), (JointWorkingLimit(), BOUND, ObstacleDistance(margin, recovery)))


def build(q, dp, centers, radii, step=None, activation=True):
    state = StepState.evaluate(q, Robot(len(q), A, B), centers, radii, dp)
    return (step or step_of()).build(state, activation)


def _obstacles_near(q, rng, m, margin=0.01):
    """``m`` obstacles 0-20 mm outside the disk rows of ``q`` (no row violated at ``q``)."""
    joints, ee = kinematics.forward(q, B)
    pts = np.vstack((joints[1:], ee)) if len(q) > 1 else ee[None]
    centers, radii = [], []
    while len(centers) < m:
        p, r, ang = pts[rng.integers(len(pts))], rng.uniform(0.01, 0.05), rng.uniform(0, 2 * np.pi)
        c = p + (r + RB + margin + rng.uniform(0.0, 0.02)) * np.array([np.cos(ang), np.sin(ang)])
        if np.all(np.linalg.norm(pts - c, axis=1) >= r + RB + margin):
            centers.append(c)
            radii.append(r)
    return np.array(centers).reshape(-1, 2), np.array(radii)


def random_problem(rng, n, m, dp_scale=None, activation=True, step=None):
    """Random pose with obstacles placed just outside the body disks.

    ``dp_scale=None`` draws ``dp = J_e dq0`` for a ``dq0`` that satisfies every
    row and limit (a feasible problem); a number draws ``dp ~ N(0, dp_scale^2)``
    (maybe infeasible).
    """
    step = step or step_of()
    q = rng.uniform(-0.6 * QMAX, 0.6 * QMAX, n)
    args = (*_obstacles_near(q, rng, m, step.margin), step, activation)
    if dp_scale is not None:
        return build(q, rng.normal(size=2) * dp_scale, *args)
    probe = build(q, np.zeros(2), *args)
    dq0 = rng.uniform(-0.5, 0.5, n) * BOUND.bound(n, A, B)
    slope = probe.G @ dq0
    shrink = np.min(probe.h[slope < 0] / slope[slope < 0], initial=1.0)  # rows hold for alpha <= shrink
    dq0 *= min(1.0, shrink)
    return build(q, probe.A @ dq0, *args)


@pytest.mark.parametrize("n", [3, 5, 10, 20, 50])
@pytest.mark.parametrize("m", [0, 1, 5, 20])
def test_kkt_conditions_hold_on_random_feasible_problems(n, m):
    rng = np.random.default_rng(100 * n + m)
    solved = osqp_failures = 0
    for _ in range(8):
        p = random_problem(rng, n, m)
        for name in EXACT:
            r = make_solver(name).solve(p)
            if r.status == "held":  # OSQP may not converge on a relaxed step; it holds and says so
                assert name == "osqp" and not r.dq.any()
                osqp_failures += 1
                continue
            if r.status != "optimal":
                continue
            solved += 1
            k = kkt_residuals(r.problem, r.dq)
            assert k["primal_eq"] <= 1e-9 and k["primal_ineq"] <= 1e-9 and k["stationarity"] <= 1e-9, (name, k)
    assert solved >= 8  # most random problems are feasible
    assert osqp_failures <= 1


@pytest.mark.parametrize("n", [3, 10, 30])
def test_paper_osqp_and_daqp_agree_where_the_paper_method_converges(n):
    rng = np.random.default_rng(n)
    compared = 0
    for _ in range(30):
        p = random_problem(rng, n, 6)
        paper = make_solver("paper").solve(p)
        if paper.status != "optimal":
            continue
        compared += 1
        for name in EXACT:
            np.testing.assert_allclose(make_solver(name).solve(p).dq, paper.dq, atol=1e-6)
    assert compared >= 10


def test_paper_method_reports_non_optimal_end_points():
    """The paper never releases a row, so it can end feasible but not optimal; it says so."""
    rng = np.random.default_rng(7)
    statuses = set()
    for _ in range(300):
        p = random_problem(rng, 10, 8, dp_scale=0.01)
        r = make_solver("paper").solve(p)
        statuses.add(r.status)
        if r.status == "not_optimal":
            exact = make_solver("daqp").solve(p)
            assert np.sum(exact.dq**2) < np.sum(r.dq**2) - 1e-12  # a strictly better step exists
            assert max_violation(p, r.dq) <= 1e-9 and "negative multipliers" in r.detail
    assert "not_optimal" in statuses


def test_row_activation_never_changes_the_solution():
    rng = np.random.default_rng(3)
    for _ in range(30):
        seed = rng.integers(1 << 30)
        p = random_problem(np.random.default_rng(seed), 15, 10)
        full = random_problem(np.random.default_rng(seed), 15, 10, activation=False)
        assert full.h.size >= p.h.size
        np.testing.assert_allclose(make_solver("daqp").solve(p).dq, make_solver("daqp").solve(full).dq, atol=1e-9)


def conflict_problem():
    """End effector asked to move 10 mm straight into an obstacle 1 mm beyond its safety distance."""
    q = np.full(6, 0.3)
    k = kinematics.evaluate(q, B)
    dp = k.ee_jacobian @ (0.5 * BOUND.bound(6, A, B))
    dp *= 0.01 / np.linalg.norm(dp)
    r = 0.03
    center = k.ee + (r + RB + 0.01 + 0.001) * dp / np.linalg.norm(dp)
    return build(q, dp, center[None], np.array([r]))


@pytest.mark.parametrize("name", ["daqp", "osqp", "paper"])
def test_conflict_is_relaxed_keeping_every_safety_row_and_reporting_the_error(name):
    p = conflict_problem()
    r = make_solver(name).solve(p)
    assert r.status in ("relaxed", "fallback")
    assert max_violation(p, r.dq) <= 1e-9
    assert r.ee_error > 1e-3  # it could not follow: it says by how much


def test_pinv_ignores_safety_rows_and_the_check_sees_it():
    p = conflict_problem()
    r = make_solver("pinv").solve(p)
    assert r.status == "unsafe" and max_violation(p, r.dq) > 1e-4


def test_safe_solver_refuses_to_return_a_violating_step():
    class Broken(redundancy.DaqpSolver):
        def _solve(self, p):
            dq, status, iterations, detail = super()._solve(p)
            return dq * 0 + 1.0, status, iterations, detail

    with pytest.raises(SolverError, match="violates a safety row") as info:
        Broken().solve(conflict_problem())
    assert info.value.problem is not None


def test_rows_already_violated_ask_only_for_bounded_recovery():
    q = np.zeros(5)
    joints, _ = kinematics.forward(q, B)
    centre = joints[2] + np.array([0.0, RB + 0.02 + 0.005])  # inside d0 = r + RB + margin
    state = StepState.evaluate(q, Robot(5, A, B), centre[None], [0.02], np.zeros(2))
    p = step_of(recovery=0.0).build(state)
    assert np.any(ObstacleDistance().gaps(state) < 0) and np.all(p.h <= 0)
    r = make_solver("daqp").solve(p)
    assert r.status == "optimal" and max_violation(p, r.dq) <= 1e-9


def test_unknown_solver_lists_the_choices():
    with pytest.raises(UnknownNameError, match="unknown solver 'pinvv'; available: daqp, osqp, paper, pinv"):
        make_solver("pinvv")


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(3, 25), m=st.integers(0, 12), scale=st.floats(1e-4, 0.03))
def test_no_returned_step_violates_a_safety_row_or_limit(seed, n, m, scale):
    p = random_problem(np.random.default_rng(seed), n, m, dp_scale=scale)
    for name in ("daqp", "osqp", "paper"):
        r = make_solver(name).solve(p)
        assert max_violation(p, r.dq) <= 1e-9
        assert np.all(np.abs(r.dq) <= BOUND.bound(n, A, B) + SAFETY_TOL)


def test_paper_fallback_on_conflicting_push_outs_keeps_the_rows_it_reports():
    """Rows already violated push out against each other: the step is re-solved asking for no approach."""
    q = np.full(4, 0.3)
    joints, ee = kinematics.forward(q, B)
    # two obstacles pressing joint 3 from opposite sides, both inside its safety distance
    centres = np.array([joints[2] + [0.0, RB + 0.012], joints[2] - [0.0, RB + 0.012]])
    p = build(q, np.array([0.005, 0.0]), centres, np.array([0.01, 0.01]), step_of(recovery=0.01))
    assert np.sum(p.h > 0) >= 2
    for name in ("paper", "daqp", "osqp"):
        r = make_solver(name).solve(p)
        assert max_violation(r.problem, r.dq) <= 1e-9
        assert np.all(r.problem.h <= 0) and "no approach" in r.detail


def test_a_reused_osqp_solver_gives_the_exact_steps_along_a_motion():
    # one OSQP solver over a motion: workspaces per shape (the rows present change from step to
    # step) and warm starts by slot must not change the answer; DAQP, cold, is the reference
    rng = np.random.default_rng(7)
    n = 12
    q = rng.uniform(-0.6 * QMAX, 0.6 * QMAX, n)
    centers, radii = _obstacles_near(q, rng, 8)
    reused, shapes, compared = make_solver("osqp"), set(), 0
    for k in range(60):
        angle = 2 * np.pi * k / 60
        p = build(q, 0.004 * np.array([np.cos(angle), np.sin(angle)]), centers, radii)
        shapes.add(p.h.size)
        exact = make_solver("daqp").solve(p)
        r = reused.solve(p)
        assert r.status in (exact.status, "held"), k
        if r.status == exact.status and r.iterations < 4000:
            np.testing.assert_allclose(r.dq, exact.dq, atol=1e-6)
            compared += 1
        q = q + exact.dq
    assert len(shapes) >= 3 and compared >= 45  # 49 of the 60: the rest stopped at OSQP's iteration limit


def test_osqp_solves_again_a_step_that_misses_a_row_by_more_than_half_the_safety_tolerance():
    # where polishing fails, ADMM's rows hold only to its tolerance (dense seeds 807 and 943 missed by
    # 1.1e-9 and 6.8e-9, and their runs stopped); an answer moved 5e-9 into its active rows is re-solved
    from types import SimpleNamespace

    from tenseg_sim.redundancy import OsqpSolver
    from tenseg_sim.redundancy.osqp_solver import stacked

    rng = np.random.default_rng(11)
    for _ in range(200):  # a feasible step with an active row, which OSQP solves
        p = random_problem(rng, 10, 6)
        exact = make_solver("daqp").solve(p)
        if exact.status != "optimal" or not p.h.size or np.min(p.G @ exact.dq - p.h) > 1e-10:
            continue
        solver = OsqpSolver(shortcut=False)
        res = solver._run(p, 0.5 * p.H, 0.5 * p.c)
        if res.info.status == "solved":
            break
    assert max_violation(p, res.x) <= 0.5 * SAFETY_TOL
    row = p.G[np.argmin(p.G @ res.x - p.h)]
    missed = SimpleNamespace(x=res.x - 5e-9 * row / (row @ row), y=res.y, info=res.info)
    assert max_violation(p, missed.x) > 2 * SAFETY_TOL
    workspace = solver._workspaces[p.n, p.b.size, p.rows.shape[0] + p.n]
    _, lo, hi = stacked(p)
    again = solver._within_tolerance(workspace, p, missed, lo, hi)
    assert max_violation(p, again.x) <= SAFETY_TOL
    np.testing.assert_allclose(again.x, exact.dq, atol=1e-6)
