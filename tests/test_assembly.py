"""Tasks, limits and their assembly into one QP (issue 10)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tenseg_sim.config.scenario import Robot, Scenario
from tenseg_sim.control.controller import Controller
from tenseg_sim.errors import ScenarioError, SolverError
from tenseg_sim.redundancy import (
    SOLVERS,
    DaqpSolver,
    Step,
    StepState,
    Unsupported,
    kkt_residuals,
    make_solver,
    register_solver,
)
from tenseg_sim.redundancy.assembly import DEFAULT_LIMITS
from tenseg_sim.redundancy.limits import AuthorityLimit, ObstacleClearance, ObstacleDistance, SelfDistance
from tenseg_sim.redundancy.tasks import EndEffector, JointTarget, MinimumMotion, Posture
from tenseg_sim.sim import simulation
from tenseg_sim.studies.generators import generate

ALL = Step((MinimumMotion(0.5), EndEffector(), Posture(1e-2, ()), JointTarget(0.1)),
           (*DEFAULT_LIMITS, ObstacleClearance(), AuthorityLimit(0.5)))


def _state(seed, q_target=True):
    sc = generate("dense", seed)
    rng = np.random.default_rng(seed)
    q = np.asarray(sc.start) + rng.normal(scale=0.05, size=sc.robot.segments)
    target = q + rng.normal(scale=0.1, size=q.size) if q_target else None
    return StepState.evaluate(q, sc.robot, sc.centers, sc.radii, rng.normal(scale=0.002, size=2), target)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), activation=st.booleans())
def test_compiled_and_python_assembly_agree(seed, activation):
    state = _state(seed)
    fast, slow = ALL.build(state, activation), ALL.build_in_python(state, activation)
    for name in fast._fields:
        a, b = getattr(fast, name), getattr(slow, name)
        assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, name


def test_posture_and_joint_target_give_the_kkt_optimum_of_their_objective():
    state = _state(3)
    qp = ALL.build(state)
    r = make_solver("daqp").solve(qp)
    k = kkt_residuals(r.problem, r.dq)
    assert r.status in ("optimal", "relaxed")
    if r.status == "optimal":
        assert k["primal_eq"] <= 1e-9 and k["primal_ineq"] <= 1e-9 and k["stationarity"] <= 1e-8, k
    # the objective really contains the tasks: with no rows active, dq solves H dq + c = A^T lam
    free = Step((MinimumMotion(), Posture(0.1)), ()).build(state._replace(centers=state.centers[:0]))
    dq = make_solver("daqp").solve(free).dq
    np.testing.assert_allclose(dq, -0.1 * state.q / 1.1, atol=1e-9)  # argmin |dq|^2 + 0.1 |q + dq|^2


def test_a_joint_target_task_without_a_target_is_a_clear_error():
    with pytest.raises(SolverError, match="joint_target task needs a joint target"):
        ALL.build(_state(1, q_target=False))


@pytest.mark.parametrize("solver", ["paper", "pinv"])
def test_the_paper_method_and_pinv_refuse_other_objectives_and_say_which(solver):
    with pytest.raises(Unsupported, match=f"{solver} solves only the paper's objective.*posture"):
        make_solver(solver).solve(ALL.build(_state(2)))


def test_presets_choose_tasks_and_limits_and_unknown_names_and_keys_are_errors(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('solver = "daqp"\n[tasks.posture]\nweight = 0.01\n[limits]\nobstacle_distance = false\n')
    ctl = Controller.load(f)
    assert [t.name for t in ctl.step.tasks] == ["minimum_motion", "end_effector", "posture"]
    assert ctl.step.limit("obstacle_distance") is None and ctl.step.tasks[2].weight == 0.01
    for text, match in (('[tasks.postur]\nweight = 1.0\n', r"tasks.postur: unknown task 'postur'; available"),
                        ('[tasks.posture]\nwieght = 1.0\n', r"tasks.posture.wieght: unknown key"),
                        ('[limits.step_bound]\ndq_max = -1.0\n', r"limits.step_bound.dq_max: must be > 0")):
        f.write_text('solver = "daqp"\n' + text)
        with pytest.raises(ScenarioError, match=match):
            Controller.load(f)


def test_a_registered_solver_is_selectable_from_a_preset(tmp_path):
    calls = []

    class Counting(DaqpSolver):
        name = "counting"

        def _solve(self, p):
            calls.append(1)
            return super()._solve(p)

    register_solver(Counting)
    try:
        f = tmp_path / "counting.toml"
        f.write_text('solver = "counting"\n')
        m = simulation.run(Scenario.load("free"), Controller.load(f)).metrics
        assert m["success"] and len(calls) > 100
    finally:
        SOLVERS.pop("counting")


def test_overrides_reach_every_table_task_and_limit():
    ctl = Controller.load("daqp")
    assert ctl.override("limits.obstacle_distance.margin", 0.02).step.margin == 0.02
    assert ctl.override("tasks.posture.weight", 0.5).step.tasks[-1].weight == 0.5
    assert ctl.override("loop.speed", 0.2).loop.speed == 0.2
    with pytest.raises(ScenarioError, match="step.margin: unknown field"):
        ctl.override("step.margin", 0.02)
    with pytest.raises(ScenarioError, match="loop.sped: unknown key"):
        ctl.override("loop.sped", 0.2)


@pytest.mark.parametrize("limit", [ObstacleDistance(), ObstacleClearance(), SelfDistance()], ids=lambda x: x.name)
def test_every_row_is_the_derivative_of_its_exact_distance(limit):
    """Rows against central finite differences of the limit's own exact gaps, on curled poses near obstacles."""
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(40):
        n = int(rng.integers(6, 14))
        robot = Robot(n, 0.03, 0.05)
        q = rng.uniform(0.4, 0.95, n) * robot.working_limit * rng.choice([-1, 1])
        joints = StepState.evaluate(q, robot, np.zeros((0, 2)), []).joints
        centers = joints[rng.integers(1, n, 6)] + rng.normal(scale=0.07, size=(6, 2))
        state = StepState.evaluate(q, robot, centers, np.full(6, 0.03))
        qp = Step((MinimumMotion(), EndEffector()), (limit,)).build(state, activation=False)
        gaps = limit.gaps(state)
        for row, slot in enumerate(qp.slots):
            if not np.isfinite(gaps[slot]) or gaps[slot] > 0.9 * limit.margin:
                continue  # far rows: the exact check needs (and gaps gives) only a lower bound
            direction = rng.normal(size=n) * 1e-6
            plus = limit.gaps(StepState.evaluate(q + direction, robot, centers, np.full(6, 0.03)))[slot]
            minus = limit.gaps(StepState.evaluate(q - direction, robot, centers, np.full(6, 0.03)))[slot]
            assert qp.G[row] @ direction == pytest.approx((plus - minus) / 2, abs=1e-10), (limit.name, slot)
            checked += 1
    assert checked > 30


@pytest.mark.parametrize("gain", [1.0, 0.02])
def test_the_self_rows_cheap_test_drops_only_rows_the_exact_activation_rule_drops(gain):
    """Activation keeps a self row exactly when ``gain (d - margin) <= sum_s |G_s| box_s`` (its exact reach)."""
    from tenseg_sim.redundancy.limits import JointWorkingLimit, StepBound
    from tenseg_sim.robot import body

    robot = Robot(segments=30, a=0.03, b=0.05)
    step = Step((MinimumMotion(), EndEffector()), (JointWorkingLimit(), StepBound(), SelfDistance(gain=gain)))
    rng, checked = np.random.default_rng(4), 0
    for _ in range(12):
        q = rng.uniform(0.1, 0.45) * np.ones(30) + rng.normal(scale=0.05, size=30)  # curls: near and far pairs
        state = StepState.evaluate(q, robot, np.empty((0, 2)), np.empty(0), np.zeros(2))
        kept, full = step.build(state), step.build(state, activation=False)
        box = np.maximum(-full.lb, full.ub)
        gaps = body.self_gaps(q, robot.a, robot.b)
        n1 = robot.segments + 1
        exact = {int(key) for key, row in zip(full.slots, full.G, strict=True)
                 if gain * (gaps[key // n1, key % n1] - step.limits[-1].margin) <= np.abs(row) @ box}
        assert set(kept.slots.tolist()) == exact
        checked += len(exact) > 0 and len(exact) < full.slots.size
    assert checked  # poses where activation left rows out and kept others
