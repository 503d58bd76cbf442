"""The closed loop in MuJoCo: :func:`run` plans, then drives the simulated robot along a kinematic reference.

Main types: :func:`run` and its :class:`RunResult`; the loop wires the plant (:mod:`.plant`), the
supervisor's rules (:mod:`tenseg_sim.control.supervisor`), the recorder (:mod:`.recorder`), the
reference (:mod:`tenseg_sim.control.reference`), the tracker and the strategy's drivers. Each control
period it measures each link's tracking error against the clearance the reference leaves it, advances
the reference by one QP step (slowed, then held, as that share grows), sets the rest lengths that
track it and steps the physics, counting contacts; it succeeds when the reference has finished, the
end effector is within ``goal_tolerance`` and the joints have settled, else it stops safely, saying
why. Why the body cannot touch: *The closed loop* (``docs/closed-loop.md``); faults: *Faults*.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import mujoco
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.control import braking
from tenseg_sim.control.adaptation import adapted, pace
from tenseg_sim.control.controller import Controller
from tenseg_sim.control.diagnosis import diagnose
from tenseg_sim.control.drivers import Driver
from tenseg_sim.control.governor import make_governor
from tenseg_sim.control.kalman import HingeFilter
from tenseg_sim.control.reference import Reference
from tenseg_sim.control.supervisor import Seen, Supervisor, clearance_share
from tenseg_sim.control.tracking import Tracker
from tenseg_sim.errors import PlanningError, SolverError
from tenseg_sim.motion.strategy import Progress, Strategy, quiet, strategy_class
from tenseg_sim.path import planning
from tenseg_sim.redundancy import make_solver
from tenseg_sim.robot import body, kinematics
from tenseg_sim.sim import spatial_simulation
from tenseg_sim.sim.plant import Plant
from tenseg_sim.sim.recorder import Recorder, Trajectory, document

__all__ = ["RunResult", "Trajectory", "run"]

#: The parts of ``wall_time`` that are measured; ``other_time`` is the rest.
_PARTS = ("plan_time", "rollout_time", "control_time", "physics_time", "record_time")

#: The margin the gate measures against where the step has no obstacle rows (``step.margin`` 0),
#: the default obstacle-distance margin of the step [m]; it is not raised by the faults' clearance.
DEFAULT_MARGIN = 0.01


@dataclass(frozen=True)
class RunResult:
    """Everything a run produced.

    Attributes:
        scenario: The task.
        controller: The preset used.
        path: The planned end-effector path (``None`` if the planner found none and the
            strategy went on without it).
        targets: The resampled path, shape (k, 2) [m] (``None`` likewise).
        trajectory: Per-control-step records.
        metrics: The ``metrics.json`` document (plain JSON values, :data:`~tenseg_sim.sim.recorder.METRICS`).
        spec: The exact model simulated.
    """

    scenario: Scenario
    controller: Controller
    path: planning.PlannedPath | None
    targets: NDArray | None
    trajectory: Trajectory
    metrics: dict
    spec: mujoco.MjSpec

    @property
    def planned(self) -> NDArray:
        """The planned end-effector path's waypoints, shape (k, 2) [m] (empty without a path)."""
        return np.empty((0, 2)) if self.path is None else self.path.waypoints


class _Loop:
    """One closed-loop run: the plant, the supervisor's rules, the recorder, the reference and the tracker.

    Args:
        scenario: The task.
        controller: The preset, as :func:`~tenseg_sim.control.adaptation.adapted` makes it.
        strategy: Chooses the drivers.
        margin: The clearance ``B`` the declared faults cost [m].
        progress: Told of the simulated time against its budget, each control step (stage ``"run"``).
    """

    def __init__(self, scenario: Scenario, controller: Controller, strategy: Strategy, margin: float = 0.0,
                 progress: Progress = quiet) -> None:
        self.sc, self.ctl, self.strategy, self.margin, self.progress = scenario, controller, strategy, margin, progress
        lp, tracking = controller.loop, controller.tracking
        self.plant = Plant(scenario, lp.rate)
        self.faulty = scenario.faults.active
        self.estimator = HingeFilter(self.plant.m, scenario.robot, lp.rate, scenario.faults.sensor_noise,
                                     tracking.stiffness_uncertainty, scenario.faults.delay)
        self.rules = Supervisor(lp, scenario.faults, lp.rate, tracking.velocity_cutoff)
        self.h, m = 1.0 / lp.rate, self.plant.m
        self.reference = Reference(scenario, controller.step, make_solver(controller.solver),
                                   make_governor(m, scenario.robot, tracking, lp.rate))
        self.tracker = Tracker(m, scenario.robot, tracking, self.h)
        self.rec = Recorder(scenario)
        self.pace = 1.0  # speed factor of the reference from the governor (:func:`~.adaptation.pace`)
        self.last_report = None
        self.driver: Driver | None = None

    def deviation(self, q: NDArray) -> tuple[float, float, int]:
        """Tracking error and its share of the clearance at the measured pose ``q``.

        Returns:
            ``(e, rho, k)``: the largest distance of a body point from the reference body [m],
            ``rho = max_k e_k / (min(margin, c_k) - B)`` with ``c_k`` the clearance the reference
            leaves link ``k`` (to the obstacles, and to the other links where the step has self
            rows) and ``B`` the clearance the declared faults cost (0 without faults; the margins
            were raised by it), and the link that attains it (for ``pinv``, which has no safety
            rows, ``c_k`` is ignored). Without obstacle rows (``step.margin`` 0) the margin is
            :data:`DEFAULT_MARGIN` plus ``B``.
        """
        r, ref = self.sc.robot, self.reference
        margin = self.ctl.step.margin or DEFAULT_MARGIN + self.margin  # without obstacle rows it was not raised
        e, none = body.displacements(q, ref.q, r.a, r.b), np.empty((r.segments + 1, 0))
        safe = ref.solver.safe
        clearances = ref.link_clearances(ref.q).reshape(-1, 1) if safe and self.sc.obstacles else none
        # pairs at least ``margin`` apart by their bounding circles get that lower bound, which leaves
        # ``min(margin, .)`` as it is: the exact distances of the far pairs are not needed
        links = safe and r.segments > 1 and any(lim.guards == "links" for lim in ref.step.limits)
        gaps = body.self_gaps(ref.q, r.a, r.b, margin) if links else none
        error, share, k = clearance_share(e, clearances, gaps, margin, self.margin)
        return float(error), float(share), int(k)

    def sense(self, q: NDArray, v: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """What the controller sees of MuJoCo's state ``(q, v)``: ``(measured angles, velocities, pose)``.

        Without faults all three are the exact state; with faults the sensor's angles, and the velocities and
        the pose (tracker, gate, goal test) of the Kalman filter (:mod:`tenseg_sim.control.kalman`).
        """
        if not self.faulty:
            return q, v, q
        y = self.plant.sense(q)
        pose, v_hat = self.estimator.update(self.plant.time, y, self.plant.command_u)
        return y, v_hat, pose

    def observe(self) -> Seen:
        """Measure and estimate the state; the deviation of the pose the controller sees (control time)."""
        t0 = time.perf_counter()
        r, goal = self.sc.robot, np.asarray(self.sc.goal)
        q, v = self.plant.measure()
        y, v_seen, pose = self.sense(q, v)
        ee = kinematics.forward(q, r.b)[1]
        error, share, link = self.deviation(pose)
        true_error = float(body.displacements(q, self.reference.q, r.a, r.b).max()) if self.faulty else error
        true_dist = float(np.linalg.norm(ee - goal))
        dist = float(np.linalg.norm(kinematics.forward(pose, r.b)[1] - goal)) if self.faulty else true_dist
        seen = Seen(self.plant.time, q, v, y, pose, v_seen, ee, error, true_error, share, link, dist, true_dist,
                    self.estimator.surprise(), self.tracker.saturated)
        self.rec.observed(seen.t, true_error, true_dist, self.ctl.loop)
        self.rec.control_s += time.perf_counter() - t0
        return seen

    def step(self, share: float, q: NDArray, v: NDArray) -> tuple[str, float]:
        """One control step: advance the reference (unless the gate holds it) and command the tracker at ``(q, v)``."""
        t0 = time.perf_counter()
        scale = self.rules.gate(share)
        status, ee_error = "", 0.0
        if scale > 0.0:
            dp, q_target = self.driver.command(self.reference, scale)
            report = self.reference.advance(dp, q_target, self.pace)  # the whole step at the pace
            self.last_report = report
            status, ee_error = report.status, report.ee_error
            self.rec.count(report)
            self.pace = pace(self.pace, report)
        else:
            self.driver.stop()
            self.reference.hold()
        self._command(q, v)
        self.rec.control_s += time.perf_counter() - t0
        self.rec.control_steps += 1
        return status, ee_error

    def command(self, q: NDArray, v: NDArray) -> None:
        """:meth:`_command`, its wall time counted as control."""
        t0 = time.perf_counter()
        self._command(q, v)
        self.rec.control_s += time.perf_counter() - t0

    def _command(self, q: NDArray, v: NDArray) -> None:
        """Rest lengths that make the body, seen at ``(q, v)``, track the reference (through the actuation)."""
        ref = self.reference
        ctrl, saturated = self.tracker.command(q, v, ref.q - ref.dq, ref.dq / self.h)
        self.plant.actuate(ctrl)
        self.rec.saturated += int(saturated.any())

    def follow(self, driver: Driver | None) -> bool:
        """Make ``driver`` the one the reference follows, with a time budget of its own; ``False`` if none."""
        if driver is None:
            return False
        self.driver, self.reference.step = driver, driver.step
        self.rules.budget(driver, self.plant.time)
        return True

    def loop(self) -> tuple[bool, str]:
        """Run until the goal is reached or a rule stops the run: ``(success, reason)``."""
        lp, rules, stall = self.ctl.loop, self.rules, self.rules.stall
        if not self.follow(self.strategy.begin(self.reference)):
            return False, self.strategy.reason
        status, ee_error, settled = "", 0.0, not self.faulty
        while True:
            seen = self.observe()
            self.rec.record(self.plant, self.reference.q, seen.q, seen.v, (seen.y, seen.v_seen), seen.ee,
                            seen.true_error, status, ee_error)
            t, dist = seen.t, seen.dist
            self.progress("run", t, rules.deadline, "s simulated")
            settled = settled or rules.settled(seen, len(self.rec.traj.t))
            why = rules.fault(seen, settled, self.reference.q, self.plant.struck)
            if why:
                return False, why
            if self.driver.finished(self.reference):
                if self.follow(self.strategy.next(self.reference, self.driver)):
                    stall.reset(t)
                elif lp.within_goal(dist) and rules.at_rest(seen.v_seen):
                    if not lp.within_goal(seen.true_dist):
                        return False, (f"the end effector looks {1e3 * dist:.1f} mm from the goal but is "
                                       f"{1e3 * seen.true_dist:.1f} mm from it (sensor error)")
                    return True, "reached the goal"
            stall.update(t, self.driver.progress(), dist, force=not settled)
            if stall.stalled(t):
                if not self.follow(self.strategy.recover(self.reference)):
                    why = f"; {self.strategy.reason}" if self.strategy.reason else ""
                    return False, f"no progress for {lp.stall_time:g} s (goal {dist:.4f} m away){why}"
                stall.reset(t)
            why = rules.timeout(t, dist)
            if why:
                return False, why
            try:
                status, ee_error = self.step(seen.share if settled else np.inf, seen.pose, seen.v_seen)
            except SolverError as exc:
                return False, f"infeasible step at t = {t:.3f} s: {exc}"
            self.plant.step()

    def hold(self) -> None:
        """Hold the reference at once for ``hold_time`` with the tracker on, still counting contacts and recording.

        Held at once, the body's velocity is the torque demand of the stop; the authority limit's
        stop rows (in every safe preset) kept it within what the softest declared springs exert
        (:mod:`tenseg_sim.robot.authority`), so no hinge is whipped past its limit and no braking is
        needed (a long chain held at once without them snaps through: ``tests/test_simulation.py``).
        A segment found not following its command (:meth:`Supervisor.fault`) is held by the rules of
        :mod:`tenseg_sim.control.braking` instead: the spring pushing it further off is slackened, the
        other keeps the tracker's command, and the next hinge takes up the swing it is predicted to coast.
        """
        limp, r = self.rules.limp, self.sc.robot
        self.reference.hold()
        q_hold = self.reference.q
        if limp is not None:
            _, v_seen, pose = self.sense(*self.plant.measure())
            margin = self.ctl.step.margin or DEFAULT_MARGIN
            q_hold = braking.hold_pose(self.tracker.model, q_hold, pose, v_seen, limp, r, margin)
        for _ in range(max(1, round(self.ctl.loop.hold_time / self.h))):
            q, v = self.plant.measure()
            y, v_seen, pose = self.sense(q, v)
            self.note(q, v, (y, v_seen))
            if limp is None:
                self.command(pose, v_seen)
            else:
                self.plant.actuate(self.tracker.command(pose, v_seen, q_hold, np.zeros_like(y))[0])
                pushing = braking.pushing_spring(pose, self.reference.q, limp, r.a, r.b)
                if pushing is not None:
                    self.plant.slacken(limp, pushing)
            self.plant.step()

    def fault_report(self, stopped: float) -> dict | None:
        """The faults applied and what they did, for ``metrics.json`` (``None`` without faults).

        Every registered fault reports its entries (:meth:`~tenseg_sim.sim.faults.Fault.report`), then
        what the controller was told and saw.

        Args:
            stopped: When the loop ended (the hold began) [s].
        """
        if not self.faulty:
            return None
        rules, report = self.rules, {"settings": self.sc.faults.to_dict()}
        for fault in self.plant.faults.values():
            report.update(fault.report(stopped))
        return {**report, "margin": self.margin, "velocity_cutoff": self.ctl.tracking.velocity_cutoff,
                "bandwidth": self.tracker.settings.bandwidth, "follow_limit": rules.follow_limit,
                "max_hinge_error": rules.following, "limp_segment": None if rules.limp is None else rules.limp + 1}

    def note(self, q: NDArray, v: NDArray, seen: tuple[NDArray, NDArray]) -> None:
        """Record MuJoCo's ``(q, v)`` and what the controller ``seen`` in the hold, once a time.

        Phase ``hold``, no reference step counted (status ""); the loop's last row holds the time the hold began.
        """
        if not self.rec.traj.t or self.plant.time > self.rec.traj.t[-1]:
            self.rec.record(self.plant, self.reference.q, q, v, seen, kinematics.forward(q, self.sc.robot.b)[1],
                            self.deviation(q)[0], phase="hold")

    def finish(self) -> None:
        """Record the final state, after the hold."""
        q, v = self.plant.measure()
        self.note(q, v, self.sense(q, v)[:2])


def _plan(scenario: Scenario, ctl: Controller) -> tuple[planning.PlannedPath | None, NDArray | None, str]:
    """The end-effector path and its resampled targets, or ``(None, None, why)`` where a strategy can go on."""
    try:
        path = planning.plan(scenario, ctl.planner_for(scenario.planner))
    except PlanningError as exc:
        if ctl.strategy.name == "local":
            raise
        return None, None, f"no end-effector path ({exc})"
    return path, planning.resample(path.waypoints, ctl.loop.ee_step)[1:], ""


def run(scenario: Scenario | spatial_simulation.SpatialScenario, controller: Controller | str = "global",
        progress: Progress = quiet) -> RunResult | spatial_simulation.SpatialRunResult:
    """Plan the end-effector path, then drive the simulated robot along it.

    Args:
        scenario: The task; a spatial one runs :func:`tenseg_sim.sim.spatial_simulation.run`.
        controller: A :class:`Controller` or the name/path of a preset.
        progress: Called as ``progress(stage, done, total, unit)`` during each stage (``"plan"``, ``"rollout"``,
            ``"motion plan"``, ``"run"``; :mod:`tenseg_sim.outputs.progress` prints them); by default none.

    Returns:
        The :class:`RunResult` (``metrics``: whether it succeeded, why it stopped, MuJoCo's contacts).

    Raises:
        PlanningError: No end-effector path exists.
    """
    if isinstance(scenario, spatial_simulation.SpatialScenario):
        return spatial_simulation.run(scenario, controller, progress)
    ctl, margin = adapted(controller if isinstance(controller, Controller) else Controller.load(controller), scenario)
    wall = time.perf_counter()
    progress("plan", 0.0, 0.0, "")
    path, targets, why = _plan(scenario, ctl)
    plan_s = time.perf_counter() - wall
    strategy = strategy_class(ctl.strategy.name)(scenario, ctl, targets, why, progress)
    lp = _Loop(scenario, ctl, strategy, margin, progress)
    success, reason = lp.loop()
    lp.rec.loop_control_s = lp.rec.control_s
    diagnosis = None
    if not success:
        report = lp.last_report
        if report is not None and report.problem is None:  # taken from the rollout's log: solved again
            report = replace(report, problem=lp.reference.last_problem(report))
        diagnosis, reason = diagnose(reason, lp.reference, report, lp.rec.statuses, strategy.stats)
    stopped = lp.plant.time
    lp.hold()
    lp.finish()
    plant = lp.plant
    touched = [f"{plant.monitor.contacts} contacts"] * bool(plant.monitor.contacts) + [
        f"{plant.monitor.self_contacts} self-contacts"] * bool(plant.monitor.self_contacts) + [
        f"{plant.snaps} snap-through steps"] * bool(plant.snaps)
    motion = lp.rec.motion(plant)
    times = {"plan_time": plan_s + strategy.motion_plan_s, "motion_plan_time": strategy.motion_plan_s,
             "rollout_time": strategy.rollout_s, "wall_time": time.perf_counter() - wall}
    times["other_time"] = times["wall_time"] - sum({**motion, **times}[k] for k in _PARTS)
    metrics = document({
        **motion, **times,
        "success": bool(success and not touched),
        "reason": f"{reason}; but {' and '.join(touched)}" if touched else reason,
        "planned_length": None if path is None else path.length,
        "planner": None if path is None else {"method": path.method, "fallback": path.fallback},
        "strategy": strategy.stats, "diagnosis": diagnosis, "faults": lp.fault_report(stopped),
        "controller": ctl.name, "controller_preset": ctl.to_dict(),
        "segments": scenario.robot.segments, "scenario": scenario.name,
    })
    return RunResult(scenario, ctl, path, targets, lp.rec.traj, metrics, plant.spec)
