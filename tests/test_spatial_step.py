"""The spatial step QP: the planar tasks and limits with 3D kinematics and exact distances."""

from dataclasses import dataclass

import numpy as np
import pytest

from tenseg_sim.errors import ScenarioError, SolverError
from tenseg_sim.redundancy import kkt_residuals, make_solver, max_violation
from tenseg_sim.redundancy.limits import (
    JointWorkingLimit,
    Limit,
    ObstacleClearance,
    ObstacleDistance,
    SelfDistance,
    StepBound,
)
from tenseg_sim.redundancy.spatial_rows import lever_reach, lever_sums
from tenseg_sim.redundancy.spatial_state import SpatialStepState
from tenseg_sim.redundancy.spatial_step import SpatialStep
from tenseg_sim.redundancy.tasks import EndEffector, JointTarget, MinimumMotion, Posture
from tenseg_sim.robot import spatial_body, spatial_kinematics

A, B = 0.03, 0.05
MARGIN = 0.01
BOUND = StepBound()
PAPER_TASKS = (MinimumMotion(), EndEffector())


def step_of(gain=1.0, self_margin=MARGIN, bound=BOUND, tasks=PAPER_TASKS):
    return SpatialStep(tasks, (JointWorkingLimit(), bound, ObstacleDistance(MARGIN, gain=gain),
                               SelfDistance(self_margin, gain=gain)))


def state_at(q, spheres=(), dp=(0.0, 0.0, 0.0), q_target=None):
    """The state with spheres ``(centre, radius)``."""
    centres = np.array([c for c, _ in spheres], dtype=float).reshape(-1, 3)
    radii = np.array([r for _, r in spheres], dtype=float)
    return SpatialStepState.evaluate(q, A, B, centres, centres, radii, dp, q_target)


def curled(n, seed):
    return np.random.default_rng(seed).uniform(-0.4, 0.4, n)


def near_body(q, rng, m, clearance=(0.001, 0.006)):
    """``m`` spheres ``clearance`` beyond random triangle vertices, outside the body."""
    tris = spatial_body.triangles(q, A, B)
    spheres = []
    while len(spheres) < m:
        t = rng.integers(2, tris.shape[0])
        v = tris[t, rng.integers(3)]
        u = rng.normal(size=3)
        r = rng.uniform(0.01, 0.04)
        c = v + (r + rng.uniform(*clearance) + spatial_body.HALF_THICKNESS + 0.01) * u / np.linalg.norm(u)
        gaps = spatial_body.obstacle_distances(tris, c[None], c[None], np.array([r]))[0]
        if gaps.min() > MARGIN + 0.0005:
            spheres.append((c, r))
    return spheres


def feasible_dp(state, rng, scale=0.002):
    """A desired displacement the end effector can follow: that of a random admissible-looking step."""
    return state.ee_jacobian @ rng.uniform(-1.0, 1.0, state.n) * scale / np.sqrt(state.n)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kkt_conditions_hold_and_daqp_and_osqp_give_the_same_step(seed):
    rng = np.random.default_rng(seed)
    q = curled(10, seed)
    spheres = near_body(q, rng, 4)
    state = state_at(q, spheres)
    state = state._replace(dp=0.004 * rng.normal(size=3))
    qp = step_of(gain=0.5).build(state, activation=False)
    assert qp.h.size > 0
    steps = {}
    for name in ("daqp", "osqp"):
        result = make_solver(name).solve(qp)
        problem = result.problem if result.status != "relaxed" else result.problem.relaxed()
        kkt = kkt_residuals(problem, result.dq)
        assert kkt["primal_ineq"] <= 1e-9 and kkt["stationarity"] < 1e-6 * max(1.0, np.abs(problem.c).max())
        steps[name] = result.dq
    assert np.allclose(steps["daqp"], steps["osqp"], atol=1e-6)


def _exact_obstacle_gap(q, spheres, t, j):
    tris = spatial_body.triangles(q, A, B)
    c, r = spheres[j]
    return spatial_body.obstacle_distances(tris[t:t + 1], c[None], c[None], np.array([r]))[0][0, 0]


def _exact_self_gap(q, ti, tj):
    pairs, gaps, *_ = spatial_body.self_distances(spatial_body.triangles(q, A, B), spatial_body.triangle_links(q.size))
    return gaps[(pairs[:, 0] == ti) & (pairs[:, 1] == tj)][0]


def test_rows_are_the_linearisation_of_the_exact_distances():
    """G v equals the central difference of the exact gap along v, for obstacle and self rows."""
    rng = np.random.default_rng(3)
    q = np.array([0.6, 0.5, 0.6, 0.6, 0.5, 0.6, 0.6, 0.5, 0.6, 0.6, 0.6, 0.6])  # curled: links come close
    spheres = near_body(q, rng, 3)
    step = step_of(gain=0.02)
    qp = step.build(state_at(q, spheres), activation=False)
    off, n, m = step.offsets(q.size, 3), q.size, 3
    v, eps = rng.normal(size=n), 1e-6
    checked = {"obstacle_distance": 0, "self_distance": 0}
    for row, slot in zip(qp.G, qp.slots, strict=True):
        name, key = qp.row(slot)
        if name == "obstacle_distance":
            t, j = divmod(key, m)
            fd = (_exact_obstacle_gap(q + eps * v, spheres, t, j) - _exact_obstacle_gap(q - eps * v, spheres, t, j))
        else:
            ti, tj = divmod(key, 2 * n)
            fd = _exact_self_gap(q + eps * v, ti, tj) - _exact_self_gap(q - eps * v, ti, tj)
        assert row @ v == pytest.approx(fd / (2 * eps), abs=1e-6)
        checked[name] += 1
    assert min(checked.values()) >= 3 and off[-1] == 2 * n * m + (2 * n) ** 2


def test_a_step_into_a_sphere_stops_at_the_margin():
    """The end effector driven sideways at a sphere: the obstacle row fires and holds the gap at the margin."""
    q = np.zeros(6)
    ee = state_at(q).ee
    radius = 0.02
    centre = ee + np.array([0.0, radius + spatial_body.HALF_THICKNESS + MARGIN + 0.008, 0.0])
    step, solver, fired = step_of(), make_solver("daqp"), []
    for _ in range(8):  # 3 mm per step towards the sphere, 8 mm of room
        state = state_at(q, [(centre, radius)], dp=(0.0, 0.003, 0.0))
        result = step.solve(solver, state)
        fired.append(any(result.problem.row(s)[0] == "obstacle_distance" for s in result.active))
        q = q + result.dq
    gap = state_at(q, [(centre, radius)]).obstacle_gaps().min()
    assert not fired[0] and fired[-1] and result.ee_error > 1e-3
    assert gap == pytest.approx(MARGIN, abs=2e-4)


def test_the_end_effector_equality_is_met_when_free():
    rng = np.random.default_rng(4)
    q = curled(12, 4)
    state = state_at(q)
    state = state._replace(dp=feasible_dp(state, rng))
    result = step_of().solve(make_solver("daqp"), state)
    assert result.status == "optimal" and result.ee_error < 1e-9
    moved = spatial_kinematics.forward(q + result.dq, B)[1] - state.ee
    assert np.allclose(moved, state.dp, atol=1e-5)  # second order in the step


@pytest.mark.parametrize(("q", "gain"), [(np.full(10, 0.45), 0.5), (np.tile([0.95, 0.1], 6), 0.02)])
def test_activation_never_changes_the_solution(q, gain):
    rng = np.random.default_rng(5)
    spheres = near_body(q, rng, 5)
    state = state_at(q, spheres)
    state = state._replace(dp=0.003 * rng.normal(size=3))
    step = step_of(gain=gain)
    some, every = step.build(state), step.build(state, activation=False)
    assert 0 < some.h.size < every.h.size
    assert np.allclose(make_solver("daqp").solve(some).dq, make_solver("daqp").solve(every).dq, atol=1e-10)


def test_slots_are_stable_ascending_and_name_their_rows():
    rng = np.random.default_rng(6)
    q = np.tile([0.95, 0.1], 6)  # curled: non-adjacent links 90 mm apart
    spheres = near_body(q, rng, 3)
    step = step_of(gain=0.02)
    first = step.build(state_at(q, spheres))
    second = step.build(state_at(q + 1e-4, spheres))
    assert (np.diff(first.slots) > 0).all() and first.total_slots == second.total_slots
    common = np.intersect1d(first.slots, second.slots)
    assert common.size >= 0.9 * first.slots.size
    assert {first.row(s)[0] for s in first.slots} == {"obstacle_distance", "self_distance"}


def test_the_exact_check_keeps_half_the_margin_where_the_rows_linearise_too_coarsely():
    """A long swing past a sphere inside the arc: the linear rows allow a collision, the exact check does not."""
    q = np.zeros(6)
    ee = state_at(q).ee
    spheres = [(np.array([ee[0] - 0.05, A + 0.02 + spatial_body.HALF_THICKNESS + 0.012, 0.0]), 0.02)]
    step = step_of(bound=StepBound(dq_max=0.5, point_step=1.0))
    state = state_at(q, spheres, dp=(0.0, 0.1, 0.0))
    raw = make_solver("daqp").solve(step.build(state))
    checked = step.solve(make_solver("daqp"), state)
    floor = np.minimum(state.obstacle_gaps(), MARGIN / 2)
    assert (state_at(q + raw.dq, spheres).obstacle_gaps() < 0.0).any()  # the linear rows alone: a collision
    assert (state_at(q + checked.dq, spheres).obstacle_gaps() >= floor).all()
    assert "exact check" in checked.detail and np.abs(checked.dq).max() > 0.05


def test_posture_and_joint_target_are_the_planar_cost_blocks():
    q = curled(6, 7)
    target = q + 0.01
    state = state_at(q, q_target=target)
    qp = step_of(tasks=(MinimumMotion(), EndEffector(), Posture(weight=0.5), JointTarget(weight=2.0))).build(state)
    assert np.allclose(qp.H, 2 * (1 + 0.5 + 2.0) * np.eye(6))
    assert np.allclose(qp.c, 2 * 0.5 * q + 2 * 2.0 * (q - target))
    with pytest.raises(SolverError, match="joint_target"):
        step_of(tasks=(JointTarget(),)).build(state._replace(q_target=None))


@dataclass(frozen=True)
class _Floor(Limit):
    name = "floor"


@pytest.mark.parametrize(("kind", "tables", "named"), [
    ("tasks", {"singularity": {}}, "singularity"),
    ("limits", {"obstacle_clearance": {}}, None),
])
def test_unsupported_tasks_and_limits_are_refused_by_name(kind, tables, named):
    if named is None:  # obstacle_clearance is supported: the same exact rows
        step = SpatialStep.from_tables(limits=tables)
        assert isinstance(step.limit("obstacle_clearance"), ObstacleClearance)
        return
    with pytest.raises(ScenarioError, match=f"{kind}.{named}: not supported for spatial robots"):
        SpatialStep.from_tables(**{kind: tables})


def test_a_limit_of_its_own_is_refused_by_name():
    with pytest.raises(ScenarioError, match="limits.floor: not supported for spatial robots"):
        SpatialStep(limits=(JointWorkingLimit(), _Floor()))


def test_bad_state_input_names_the_field():
    with pytest.raises(ScenarioError, match="dp"):
        SpatialStepState.evaluate(np.zeros(4), A, B, np.zeros((0, 3)), np.zeros((0, 3)), [], dp=(0.0, 0.0))
    with pytest.raises(ScenarioError, match="obstacles"):
        SpatialStepState.evaluate(np.zeros(4), A, B, np.zeros((2, 3)), np.zeros((1, 3)), [0.1, 0.1])


def test_every_returned_step_keeps_its_rows_and_box():
    rng = np.random.default_rng(8)
    for seed in range(5):
        q = curled(9, 10 + seed)
        state = state_at(q, near_body(q, rng, 3))
        state = state._replace(dp=0.005 * rng.normal(size=3))
        result = step_of(gain=0.02).solve(make_solver("daqp"), state)
        assert max_violation(result.problem, result.dq) <= 1e-9 or "exact check" in result.detail


def test_the_lever_bound_covers_every_triangle_displacement():
    """lever_reach bounds how far a step moves each link's triangles (the basis of activation and the check)."""
    rng = np.random.default_rng(9)
    links = spatial_body.triangle_links(10)
    for _ in range(20):
        q, dq = rng.uniform(-0.9, 0.9, 10), rng.uniform(-0.2, 0.2, 10)
        moved = np.abs(spatial_body.triangles(q + dq, A, B) - spatial_body.triangles(q, A, B))
        sums = lever_sums(np.abs(dq))
        for t, link in enumerate(links):
            bound = lever_reach(sums, B, 0, link, link)
            assert np.linalg.norm(moved[t], axis=1).max() <= bound + 1e-12


def test_a_row_violated_now_asks_for_at_most_the_recovery():
    q = np.zeros(6)
    ee = state_at(q).ee
    centre = ee + np.array([0.0, 0.02 + spatial_body.HALF_THICKNESS + 0.004, 0.0])  # 4 mm: inside the margin
    state = state_at(q, [(centre, 0.02)])
    qp = step_of().build(state)
    fired = [h for h, s in zip(qp.h, qp.slots, strict=True) if qp.row(s)[0] == "obstacle_distance" and h > 0]
    assert fired and max(fired) == pytest.approx(ObstacleDistance().recovery)
    result = step_of().solve(make_solver("daqp"), state)
    assert state_at(q + result.dq, [(centre, 0.02)]).obstacle_gaps().min() > state.obstacle_gaps().min()


@pytest.mark.parametrize("name", ["paper", "osqp", "daqp"])
def test_every_registered_safe_solver_solves_the_spatial_step(name):
    rng = np.random.default_rng(11)
    q = curled(8, 11)
    state = state_at(q, near_body(q, rng, 3))
    state = state._replace(dp=feasible_dp(state, rng))
    result = step_of(gain=0.5).solve(make_solver(name), state)
    assert result.solver == name and max_violation(result.problem, result.dq) <= 1e-9


def test_rows_name_the_obstacle_and_links_they_keep_apart():
    step = step_of()
    n, m = 6, 2
    off = step.offsets(n, m)
    assert step.describe(off[2] + 7 * m + 1, n, m) == ("obstacles[1]", "link_4")  # triangle 7 is on link 4
    assert step.describe(off[3] + 2 * (2 * n) + 9, n, m) == ("link_1", "link_5")
