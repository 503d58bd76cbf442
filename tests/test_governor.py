"""The acceleration governor and the velocity dampers: reference accelerations the hinges can follow."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.settings import TrackingSettings
from tenseg_sim.control import adaptation, drivers
from tenseg_sim.control.controller import Controller
from tenseg_sim.control.governor import Governor
from tenseg_sim.control.reference import Reference, within_authority
from tenseg_sim.errors import ScenarioError
from tenseg_sim.redundancy import Step, make_solver
from tenseg_sim.redundancy.limits import JointWorkingLimit, ObstacleDistance
from tenseg_sim.robot import statics
from tenseg_sim.sim import model, simulation

WHIP = Path(__file__).parent / "data" / "whip-45.toml"


def governor(sc: Scenario, authority: float = 0.5) -> Governor:
    return Governor(model.build(sc).compile(), sc.robot, TrackingSettings(authority=authority), 0.01)


def test_the_share_is_the_largest_that_keeps_every_hinge_within_its_capacity():
    sc = Scenario.load(WHIP)
    gov = governor(sc)
    rng = np.random.default_rng(0)
    q = np.asarray(sc.start)
    mass = gov.mass(q)
    allowed = gov.capacity(q) * 0.01 ** 2
    # capacity: half the restoring torque of statics, weakest at the hinge nearest its limit
    back = statics.restoring_torque(q, sc.robot.a, sc.robot.b, sc.robot.stiffness, sc.robot.preload)
    assert np.allclose(gov.capacity(q), 0.5 * back) and np.argmin(gov.capacity(q)) == np.argmax(np.abs(q))
    for _ in range(20):
        change = rng.normal(scale=1e-4, size=q.size)
        s = gov.share(q, change)
        demand = np.abs(mass @ (s * change))
        assert 0.0 < s < 1.0 and np.all(demand <= allowed * (1 + 1e-9))
        assert np.isclose(np.max(demand / allowed), 1.0)  # the largest: one hinge at its capacity
    assert gov.share(q, 1e-3 * allowed / np.abs(mass).sum(axis=1).max()) == 1.0


def test_a_governed_reference_changes_its_increment_within_the_bound_where_an_ungoverned_one_jumps():
    """Hard limits and rows stop a motion within one step: the governor spreads that out where it is safe."""
    sc = Scenario.load(WHIP)
    step = Step(limits=(JointWorkingLimit(), ObstacleDistance()))
    gov = governor(sc)
    worst = {}
    for name, g in (("governed", gov), ("free", None)):
        ref = Reference(sc, step, make_solver("daqp"), g)
        ratios, forced = [], []
        for _ in range(150):
            q, prev = ref.q.copy(), ref.dq.copy()
            report = ref.advance(np.array([0.0, 2e-3]))  # 0.2 m/s sideways at once
            demand = np.abs(gov.mass(q) @ (ref.dq - prev))
            ratios.append(float(np.max(demand / (gov.capacity(q) * 0.01 ** 2))))
            forced.append(report.forced)
        ratios, forced = np.array(ratios), np.array(forced)
        worst[name] = ratios[~forced].max()
        if g is not None:
            assert 0 < forced.sum() <= 10  # a row reached at speed: safety first, and counted
    assert worst["governed"] <= 1.0 + 1e-6
    assert worst["free"] > 100.0


def test_a_jump_of_the_reference_snaps_a_long_chain_through_without_the_governor(monkeypatch):
    """The check fires: from step 50 on every step asks for three times the displacement.

    45 segments, hinge 1 at 0.95 of the working limit (only 0.14 N m to pull it back): ungoverned
    and without the authority limit, the reference's velocity jumps and hinge 1 runs away past the
    tension limit; governed, the reference accelerates as fast as hinge 1 can follow and nothing
    snaps or touches; nor with the authority limit alone.
    """
    sc = Scenario.load(WHIP)
    ctl = Controller.load("paper")
    ctl = replace(ctl, loop=replace(ctl.loop, timeout=2.0))
    command = drivers.EndEffectorDriver.command

    def jumpy(self, reference, scale):
        self.calls = getattr(self, "calls", 0) + 1
        dp, target = command(self, reference, scale)
        return (3.0 * dp if self.calls > 50 else dp), target

    monkeypatch.setattr(drivers.EndEffectorDriver, "command", jumpy)
    governed = simulation.run(sc, ctl).metrics
    assert governed["snap_throughs"] == 0 and governed["contacts"] == 0, governed["reason"]
    assert governed["governed_steps"] > 0
    ungoverned = replace(ctl, tracking=replace(ctl.tracking, authority=0.0))
    free = simulation.run(sc, ungoverned.without_limit("authority")).metrics
    assert free["first_snap_through"] is not None and free["first_snap_through"][1] == "hinge_1"
    assert free["governed_steps"] == 0
    held = simulation.run(sc, ungoverned).metrics  # the authority limit alone keeps it too
    assert held["snap_throughs"] == 0 and held["contacts"] == 0, held["reason"]


def test_a_damped_limit_lets_one_step_close_the_gain_times_its_gap():
    sc = Scenario.load(Path(__file__).parent / "data" / "creep-20.toml")
    ref = Reference(sc, Step(), make_solver("daqp"))
    state = ref.current._replace(dp=np.zeros(2))
    lim, q = sc.robot.working_limit, state.q
    for gain in (1.0, 0.05):
        lb, ub = np.full(q.size, -1.0), np.full(q.size, 1.0)
        JointWorkingLimit(gain=gain).bounds(state, lb, ub)
        assert np.allclose(ub, np.minimum(1.0, gain * (lim - q)))
        assert np.allclose(lb, np.maximum(-1.0, -gain * (lim + q)))
        rows = ObstacleDistance(gain=gain)
        qp = Step(limits=(rows,)).build(state, activation=False)
        gaps = rows.gaps(state)[qp.slots]
        clear = gaps >= 0
        assert clear.any() and (~clear).any()  # the fixture starts inside some rows' margin
        assert np.allclose(qp.h[clear], -gain * gaps[clear])
        assert np.allclose(qp.h[~clear], np.minimum(-gaps[~clear], rows.recovery))


@pytest.mark.parametrize("value", [0.0, -0.1, 1.5, float("nan")])
def test_a_gain_outside_zero_one_is_refused_with_its_field(value):
    with pytest.raises(ScenarioError, match="limits.obstacle_distance.gain"):
        ObstacleDistance(gain=value)
    with pytest.raises(ScenarioError, match="limits.joint_working.gain"):
        JointWorkingLimit(gain=value)


@pytest.mark.parametrize("value", [-0.1, 1.5, float("nan"), "half"])
def test_an_authority_outside_zero_one_is_refused_with_its_field(value):
    with pytest.raises(ScenarioError, match="tracking.authority"):
        TrackingSettings(authority=value)


def test_the_dampers_push_outs_and_step_bound_of_a_slowed_long_chain_scale_with_its_speed():
    sc = Scenario.load(WHIP)
    ctl = Controller.load("global")
    slow = adaptation.held_back(ctl, sc)
    f = slow.loop.accel / ctl.loop.accel
    assert f < 1.0 and slow.loop.speed == pytest.approx(np.sqrt(f) * ctl.loop.speed)
    for before, after in zip(ctl.step.limits, slow.step.limits, strict=True):
        gain = getattr(before, "gain", None)
        if gain is not None:
            assert after.gain == pytest.approx(gain * np.sqrt(f) if gain < 1 else gain)
        if hasattr(before, "recovery"):
            assert after.recovery == pytest.approx(np.sqrt(f) * before.recovery) and after.recovery > 0
    assert slow.step.point_step == pytest.approx(np.sqrt(f) * ctl.step.point_step)


def test_the_pace_scales_the_whole_step():
    """At pace p the reference takes p times the solver's step, push-outs and self-motion included."""
    sc = Scenario.load(Path(__file__).parent / "data" / "creep-20.toml")  # starts inside rows' margins
    step = Step(limits=(JointWorkingLimit(), ObstacleDistance()))
    full, slow = (Reference(sc, step, make_solver("daqp")) for _ in range(2))
    dp = np.array([1e-3, 0.0])
    a, b = full.advance(dp), slow.advance(dp, pace=0.25)
    assert (a.problem.h > 0).any()  # rows asking for push-outs
    assert np.allclose(slow.dq, 0.25 * full.dq, atol=1e-12) and np.abs(full.dq).max() > 1e-5
    assert b.scale == pytest.approx(a.scale)  # a paced step is not counted as shortened


def test_a_forced_step_demands_no_more_than_standing_still(monkeypatch):
    """When the checks admit only a sharp slow-down, the step taken is the admissible one of least torque demand."""
    sc = Scenario.load(WHIP)
    gov = governor(sc)
    ref = Reference(sc, Step(limits=(JointWorkingLimit(), ObstacleDistance())), make_solver("daqp"), gov)
    for _ in range(30):
        ref.advance(np.array([0.0, 1e-3]))
    prev, q = ref.dq.copy(), ref.q.copy()
    small = 0.3 * float(np.abs(prev).max())
    admissible = Reference._admissible
    monkeypatch.setattr(Reference, "_admissible",
                        lambda self, floors, body_floors, dq: float(np.abs(dq).max()) <= small
                        and admissible(self, floors, body_floors, dq))
    report = ref.advance(np.array([0.0, -1e-3]))  # reverse at once
    assert report.forced and float(np.abs(ref.dq).max()) <= small
    assert gov.excess(q, ref.dq - prev) <= gov.excess(q, -prev) + 1e-12
    assert gov.share(q, ref.dq - prev) == pytest.approx(min(1.0, 1.0 / gov.excess(q, ref.dq - prev)))


def test_every_change_within_the_governors_bound_is_one_the_springs_can_answer():
    """``stoppable`` is the looser bound (``2 w h authority <= 1 - s``), so runs without forced steps are unchanged."""
    sc = Scenario.load(WHIP)
    gov = governor(sc)
    bold = Governor(gov.model, sc.robot, TrackingSettings(authority=1.0, stiffness_uncertainty=0.9), 0.01)
    rng, unanswered = np.random.default_rng(1), 0
    for _ in range(50):
        q = np.asarray(sc.start) * rng.uniform(0.5, 1.5)
        change = rng.normal(scale=1e-3, size=q.size)
        assert gov.stoppable(q, gov.share(q, change) * change)
        unanswered += not bold.stoppable(q, bold.share(q, change) * change)
    assert unanswered > 0  # where 2 w h authority > 1 - s (0.24 against 0.1) the governor's bound is the looser


def test_a_forced_step_the_springs_cannot_answer_gives_way_to_no_step():
    """The candidate of least governor excess asks hinge 1 inwards for more than its springs give: no step instead."""
    sc = Scenario.load(WHIP)
    gov, q = governor(sc), np.full(sc.robot.segments, 0.5)
    inverse = np.linalg.inv(gov.mass(q))
    back = (1.0 - gov.settings.stiffness_uncertainty) * gov.capacity(q) / gov.settings.authority
    answer = 2.0 * gov.settings.bandwidth / gov.period  # the tracker's torque per unit change
    prev = -inverse @ (40.0 * back / answer)  # standing still from here asks outwards only: answerable
    dq = prev - inverse @ (2.0 * back[0] / answer * np.eye(q.size)[0])  # asks hinge 1 inwards for twice its torque
    assert not gov.stoppable(q, dq - prev) and gov.stoppable(q, -prev)
    assert gov.excess(q, dq - prev) < gov.excess(q, -prev)  # by the governor's measure, dq is the gentler
    none = np.full(q.size, -np.inf), np.full(q.size, np.inf)
    only_no_step = lambda step: not step.any()  # noqa: E731 - the exact check admits only standing still
    taken, _, forced = within_authority(gov, q, prev, dq, *none, only_no_step)
    assert forced and taken is dq  # without the bound: the change the springs cannot answer
    taken, _, forced = within_authority(gov, q, prev, dq, *none, only_no_step, lambda c: gov.stoppable(q, c))
    assert forced and not taken.any()  # with it: a stop at once, which the stop rows cover


def test_the_driver_slows_down_while_steps_are_forced_and_speeds_up_after():
    class Report:
        def __init__(self, forced):
            self.forced = forced

    pace = 1.0
    for _ in range(100):
        pace = adaptation.pace(pace, Report(True))
    assert pace == adaptation.MIN_PACE
    assert adaptation.pace(0.5, Report(True)) == pytest.approx(0.5 * adaptation.SLOW_DOWN)
    for _ in range(int(1 / adaptation.SPEED_UP) + 1):
        pace = adaptation.pace(pace, Report(False))
    assert pace == 1.0
