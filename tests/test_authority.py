"""The authority limit (issue 26 section 1): outward hinge speeds the softest declared springs can stop.

References: MuJoCo's mass matrix for the distal inertia, scipy's quadrature for the springs' work, and
MuJoCo's dynamics for the stopping speed itself (a hinge below it is caught, one above it runs away).
"""

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from scipy.integrate import quad

from tenseg_sim.config.scenario import Robot, Scenario
from tenseg_sim.config.settings import LoopSettings, TrackingSettings
from tenseg_sim.control.controller import Controller
from tenseg_sim.control.drivers import JointPathDriver, joint_step
from tenseg_sim.errors import ScenarioError
from tenseg_sim.motion import strategy
from tenseg_sim.motion.motion_planning import goal_configurations
from tenseg_sim.redundancy import Step, StepState, make_solver
from tenseg_sim.redundancy.limits import AuthorityLimit
from tenseg_sim.redundancy.tasks import JointTarget, MinimumMotion
from tenseg_sim.robot import authority, kinematics, statics
from tenseg_sim.sim import model, simulation
from tenseg_sim.studies.generators import generate

A, B, K, P = 0.025, 0.05, 2000.0, 20.0


def mass_matrix(robot: Robot, q: np.ndarray) -> np.ndarray:
    spec = mujoco.MjSpec()
    model.PLANAR.add_robot(spec, robot)
    m = spec.compile()
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_forward(m, d)
    out = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, out)
    return out


@pytest.mark.parametrize("n", [1, 3, 12])
def test_the_distal_inertia_is_mujocos_in_the_straight_pose_and_bounds_it_elsewhere(n):
    robot = Robot(n, A, B)
    inertia = authority.distal_inertia(n, A, B)
    straight = np.diag(mass_matrix(robot, np.zeros(n)))
    np.testing.assert_allclose(inertia, straight, rtol=1e-6)  # MuJoCo's mesh inertia in float32 vertices
    rng = np.random.default_rng(n)
    for _ in range(5):
        q = rng.uniform(-robot.working_limit, robot.working_limit, n)
        assert np.all(np.diag(mass_matrix(robot, q)) <= straight * (1 + 1e-9))


@pytest.mark.parametrize("n", [1, 2, 7, 20])
def test_the_mass_matrix_is_mujocos(n):
    robot = Robot(n, 0.03, 0.05)
    q = np.random.default_rng(n).uniform(-0.9, 0.9, n)
    joints, ee, _, _ = kinematics.kernel(q, robot.b)
    reference = mass_matrix(robot, q)
    error = np.abs(authority.mass_matrix(joints, ee, robot.a, robot.b) - reference).max()
    assert error <= 1e-6 * np.abs(reference).max()  # MuJoCo's mesh inertia from float32 vertices


def test_the_work_table_is_the_integral_of_the_restoring_torque_to_its_zero():
    top, table, back_table = authority.work_table(A, B, K, P)
    back = lambda x: float(statics.restoring_torque(x, A, B, K, P))  # noqa: E731
    assert back(top - 1e-6) > 0.0 > back(top + 1e-6)  # the point of no return
    assert 0.8346 < top < 0.9273  # between the working and the tension limit
    grid = np.linspace(0.0, top, table.size)
    for x in (0.0, 0.4, 0.8, 0.86):
        exact = quad(back, x, top, limit=200)[0]
        assert np.interp(x, grid, table) ** 2 == pytest.approx(exact, rel=1e-5, abs=1e-9)


def stop_overshoot(speed_factor: float, q0: float, uncertainty: float = 0.4) -> float:
    """MuJoCo: one hinge at ``q0`` turning outwards at ``speed_factor`` times its stopping speed, its springs
    ``1 - uncertainty`` as stiff as the statics assume, pulled back with all the statics command (updated every
    10 us, so that the commands keep up with the fast light link): the largest angle."""
    nominal = Robot(1, A, B, K, P, damping=1e-9)
    soft = replace(nominal, stiffness=(1.0 - uncertainty) * K)
    spec = mujoco.MjSpec()
    model.PLANAR.add_robot(spec, soft)
    spec.option.timestep = 1e-5
    m = spec.compile()
    d = mujoco.MjData(m)
    inertia = authority.distal_inertia(1, A, B)
    w = float(authority.stopping_speed(np.array([q0]), inertia, uncertainty, A, B, K, P)[0])
    d.qpos[0], d.qvel[0] = q0, speed_factor * w
    most = q0
    for _ in range(200_000):
        commands, _ = statics.torque_commands(d.qpos[:1], -1e9, A, B, K, P)  # the most it can pull back
        d.ctrl[:] = commands.interleaved()
        mujoco.mj_step(m, d)
        most = max(most, float(d.qpos[0]))
        if d.qvel[0] < 0.0 or d.qpos[0] > 1.2:
            break
    return most


@pytest.mark.parametrize("q0", [0.5, 0.8])
def test_mujoco_stops_a_hinge_below_its_stopping_speed_and_not_above_it(q0):
    """The bound is tight to a few per cent, and the check fires: 5 % over the stopping speed the hinge passes
    the point of no return and runs away (to the geometric limit)."""
    top = authority.work_table(A, B, K, P)[0]
    assert stop_overshoot(0.95, q0) < top
    assert stop_overshoot(1.05, q0) > 1.1


def _limit(robot: Robot) -> AuthorityLimit:
    return AuthorityLimit().resolved(robot, TrackingSettings(), LoopSettings())


def test_the_limit_bounds_outward_steps_by_the_stopping_speed_and_leaves_inward_ones_free():
    robot = Robot(20, A, B)
    limit = _limit(robot)
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.9, 0.9, 20)
    state = StepState.evaluate(q, robot, np.empty((0, 2)), np.empty(0))
    lb, ub = np.full(20, -np.inf), np.full(20, np.inf)
    limit.bounds(state, lb, ub)
    inertia = authority.distal_inertia(20, A, B)
    outward = np.where(q > 0, ub, -lb)
    start = authority.stopping_speed(q, inertia, 0.4, A, B, K, P)
    end = authority.stopping_speed(np.abs(q) + outward, inertia, 0.4, A, B, K, P)
    slightly_more = authority.stopping_speed(np.abs(q) + outward * (1 + 1e-6) + 1e-12, inertia, 0.4, A, B, K, P)
    # the step's speed is the stopping speed where it ends (the largest such step), within the one at its start
    assert np.all(outward <= 0.01 * end * (1 + 1e-9)) and np.all(outward * (1 + 1e-6) + 1e-12 > 0.01 * slightly_more)
    assert np.all(outward <= 0.01 * start * (1 + 1e-9))
    assert np.all(np.where(q > 0, lb, ub) == np.where(q > 0, -np.inf, np.inf))
    assert np.all(outward >= 0.0) and np.all(outward[np.abs(q) >= authority.work_table(A, B, K, P)[0]] == 0.0)


def test_no_outward_step_ends_past_the_point_of_no_return_or_faster_than_is_caught_there():
    """Bug (review): bounded by the stopping speed where it starts, the last hinge of a 10-segment chain
    at 0.80 rad could step 0.29 rad, to 1.09 rad, past the point of no return (0.875 rad)."""
    robot = Robot(10, A, B)
    limit, top = _limit(robot), authority.work_table(A, B, K, P)[0]
    inertia = authority.distal_inertia(10, A, B)
    for x in (0.3, 0.6, 0.8, 0.85, 0.87):
        q = np.full(10, x)
        state = StepState.evaluate(q, robot, np.empty((0, 2)), np.empty(0))
        lb, ub = np.full(10, -np.inf), np.full(10, np.inf)
        limit.bounds(state, lb, ub)
        assert np.all(x + ub < top) and np.all(lb == -np.inf)
        assert np.all(ub <= 0.01 * authority.stopping_speed(x + ub, inertia, 0.4, A, B, K, P) * (1 + 1e-9))
    old = 0.01 * authority.stopping_speed(np.array([0.8]), inertia[-1:], 0.4, A, B, K, P)[0]  # the start's bound
    assert old > top - 0.8


def test_the_stop_rows_allow_the_restoring_torque_where_the_step_may_end():
    """Row i: -sigma_i (M dq)_i >= -(1 - s) R(|q_i| + o_i) h / (2 w), o_i the box's outward reach (MuJoCo's M)."""
    robot = Robot(12, A, B)
    limit = _limit(robot)
    q = np.random.default_rng(3).uniform(-0.83, 0.83, 12)
    state = StepState.evaluate(q, robot, np.empty((0, 2)), np.empty(0))
    lb, ub = np.full(12, -0.01), np.full(12, 0.01)
    limit.bounds(state, lb, ub)
    G, h = np.zeros((12, 12)), np.zeros(12)
    keys, groups = np.zeros(12, np.int64), np.zeros(12, np.int64)
    count = limit.rows(state, lb, ub, G, h, keys, groups, False)
    outward = np.where(q >= 0, ub, -lb)
    allowed = 0.6 * statics.restoring_torque(np.abs(q) + outward, A, B, K, P) * 0.01 / (2 * TrackingSettings.bandwidth)
    sign = np.where(q >= 0, -1.0, 1.0)
    assert count == 12 and list(keys) == list(range(12))
    np.testing.assert_allclose(h, -allowed, rtol=1e-3)  # the tabulated torque, interpolated
    np.testing.assert_allclose(G, sign[:, None] * mass_matrix(robot, q), rtol=1e-6, atol=1e-12)
    assert np.all(-h < 0.6 * statics.restoring_torque(q, A, B, K, P) * 0.01 / (2 * TrackingSettings.bandwidth))


def test_a_reference_driven_outwards_keeps_the_stopping_speed_only_with_the_limit():
    """The check fires: the joint-target task pulls hinge 1 of a 20-segment chain past its working limit."""
    robot = Robot(20, A, B)
    target = np.zeros(20)
    target[0] = 0.9
    for limits, keeps in (((_limit(robot),), True), ((), False)):
        step = Step((MinimumMotion(), JointTarget(1.0)), limits)
        q, worst = np.zeros(20), 0.0
        inertia = authority.distal_inertia(20, A, B)
        for _ in range(400):
            state = StepState.evaluate(q, robot, np.empty((0, 2)), np.empty(0), q_target=target)
            dq = make_solver("daqp").solve(step.build(state)).dq
            dq[0] = min(dq[0], 0.002)  # the step bound of hinge 1
            w = authority.stopping_speed(q, inertia, 0.4, A, B, K, P)[0]
            worst = max(worst, dq[0] / (0.01 * w) if w > 0 else np.inf * (dq[0] > 0))
            q = q + dq
        assert (worst <= 1.0 + 1e-6) == keeps, worst


def test_the_planning_range_is_where_a_full_speed_step_ends_within_the_stopping_speed():
    """On a 50-segment chain, where it binds for the base hinges (the check could fail on either side)."""
    robot = Robot(50, A, B)
    ctl = Controller.load("global").resolved(robot)
    speed = ctl.step.limit("step_bound").bound(robot.segments, A, B) / 0.01
    usable = ctl.step.limit("authority").planning_range(robot, speed)
    inertia = authority.distal_inertia(robot.segments, A, B)
    binds = usable < robot.working_limit
    assert binds[0] and np.all(usable >= 0.0)

    def end(u):
        return authority.stopping_speed(u + 0.01 * speed, inertia, 0.4, A, B, K, P)

    assert np.all(end(usable)[binds] >= speed[binds]) and np.all(end(usable + 3e-4)[binds] < speed[binds])


def test_a_preset_sets_only_the_share():
    with pytest.raises(ScenarioError, match="limits.authority.share"):
        AuthorityLimit(share=0.0)
    with pytest.raises(ScenarioError, match="limits.authority.declared"):
        Step.from_tables(None, {"authority": {"declared": [1.0, 2.0]}})
    ctl = Controller.load("daqp")
    assert ctl.override("limits.authority.share", 0.5).step.limit("authority").share == 0.5


def test_a_chain_held_at_once_near_a_hinge_limit_snaps_through_without_the_stop_rows():
    """The check fires, in MuJoCo: hinge 1 of a 20-segment chain (springs at 0.7) driven to its working
    limit at 0.2 m/s without the joint limit's damper. The reference comes to rest there, the tracker
    asks hinge 1 for more than its springs can pull back and the other hinges push it out: it snaps
    through. With the authority limit the stop is within its springs' authority, and nothing snaps."""
    n = 20
    sc = generate("random", 0, n, 0)
    start = np.zeros(n)
    start[0] = 0.5
    target = start.copy()
    target[0] = sc.robot.working_limit
    sc = replace(sc, start=tuple(start), faults=replace(sc.faults, stiffness_scale=0.7))

    def begin(self, reference):
        ctl = self.controller
        self.stats["drivers"].append("joint_path")
        return JointPathDriver(np.vstack((reference.q, target)), self.scenario.robot, joint_step(ctl.step), ctl.loop,
                               ctl.loop.rate)

    ctl = Controller.load("global").overridden([("limits.joint_working.gain", 1.0), ("loop.timeout", 8.0),
                                                 ("loop.speed", 0.2)])
    without = ctl.without_limit("authority")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(strategy.Global, "begin", begin)
        held = simulation.run(sc, ctl).metrics
        free = simulation.run(sc, without).metrics
    assert held["snap_throughs"] == 0 and held["contacts"] == 0, held["reason"]
    assert free["first_snap_through"] is not None and free["first_snap_through"][1] == "hinge_1"


def test_goal_configurations_keep_the_usable_range_and_the_same_solves():
    sc = Scenario.load("default")
    settings = Controller.load("global").motion
    free = goal_configurations(sc, settings, 0)
    everything = free.take(6)
    spread = np.abs(np.array(everything))
    j = int(np.argmax(spread.max(axis=0) - spread.min(axis=0)))  # the joint the solutions differ in most
    narrow = np.full(sc.robot.segments, sc.robot.working_limit)
    narrow[j] = 0.5 * (spread[:, j].max() + spread[:, j].min())
    kept = goal_configurations(sc, settings, 0, within=narrow).take(6)
    assert kept and all(np.all(np.abs(q) <= narrow) for q in kept)
    assert any(np.any(np.abs(q) > narrow) for q in everything)  # the range did drop some
    assert all(any(np.array_equal(q, g) for g in free.found + free.take(20)) for q in kept)  # the same solves
