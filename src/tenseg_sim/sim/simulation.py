"""The closed loop in MuJoCo: a kinematic reference, a tracker, and the physics.

:func:`run` plans the end-effector path once, then at the control rate

1. measures the joint angles and velocities in MuJoCo,
2. measures the tracking error of every link, ``e_k``: the largest distance of a point of
   link ``k`` from where the reference puts it (:func:`tenseg_sim.robot.body.displacements`, exact
   for rigid links), and relates it to the clearance the reference leaves that link,
   ``rho = max_k e_k / min(margin, c_k)`` (``c_k`` the reference link's exact clearance),
3. advances the reference (:class:`~tenseg_sim.control.reference.Reference`) by one QP step towards a
   point ``lookahead`` ahead on the path, at a speed that ramps up to ``speed`` and brakes
   before the goal, and slows down (to a stop) as ``rho`` grows from ``slow_error`` to
   ``stop_error``,
4. sets the rest lengths that make the body track the reference
   (:class:`~tenseg_sim.control.tracking.Tracker`),
5. advances the physics, counting robot-obstacle and robot-robot contacts at every physics
   step (:class:`~tenseg_sim.sim.monitor.ContactMonitor`).

**Why the body cannot touch an obstacle.** Every reference pose keeps every link at least the
margin from every obstacle, or, where the start was closer, no closer than at the start
(:mod:`tenseg_sim.control.reference`). Link ``k`` of the real body is never farther than ``e_k`` from
the reference link, so it clears by ``c_k - e_k >= (1 - rho) c_k``. The reference stops
advancing at ``rho = stop_error`` and the run stops (a fault) at ``rho = fault_error < 1``;
while the reference stands still, the tracker pulls the body back onto it, i.e. away from the
obstacle. Between two control steps (10 ms) the body moves by its speed times the period,
which the slack ``1 - fault_error`` has to cover.

It succeeds when the reference has finished the path, the end effector is within
``goal_tolerance`` of the goal and every joint is slower than ``settle_speed``; otherwise it
stops safely -- the reference held, the tracker still on -- on a fault, on no progress for
``stall_time``, on an infeasible step, or when the time budget is spent, and says why.

**With faults** (a scenario's ``[faults]`` table, :mod:`tenseg_sim.config.faults`) the springs, the
sensors and the actuation are not the model's, and the loop reads only the measured angles:

* velocities and the pose the gate and the goal test see come from the measurements
  (:class:`~tenseg_sim.control.estimation.Estimator`: differences through a low-pass filter), never from
  MuJoCo's ``qvel``;
* every margin (the step's limits, the planners') is raised by the clearance the declared noise,
  bias and delay cost (:func:`~tenseg_sim.control.estimation.uncertainty_margin`), and the gate measures
  the tracking error against the clearance less it;
* the tracker's bandwidth is derated to keep its phase margin with the velocity estimate and the
  declared delay (:func:`~tenseg_sim.control.tracking.derated_bandwidth`), the reference slowed by the
  same factor, with integral action for the springs' mismatch (:func:`adapted`);
* the reference waits until the body has settled on the start pose (within ``stall_time``);
* a hinge whose measured angle is farther than
  :func:`~tenseg_sim.control.estimation.follow_limit` from its reference stops the run, naming the
  segment (a failed tendon); for the hold that segment is made limp (both rest lengths at the
  longest), so the spring left to it cannot swing the distal body into an obstacle;
* success is judged on MuJoCo's state: an end effector that only looks within
  ``goal_tolerance`` fails the run as a sensor error.

``metrics.json`` records the faults applied (``faults``: the table, the drawn factors and offsets,
the margin, the derated bandwidth, the follow limit, when a tendon failed, how long the stop took
and the contacts after it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.faults import Actuation, Sensor, apply_springs
from tenseg_sim.config.scenario import Scenario
from tenseg_sim.control.controller import Controller
from tenseg_sim.control.diagnosis import diagnose
from tenseg_sim.control.drivers import Driver
from tenseg_sim.control.estimation import K_SIGMA, Estimator, follow_limit, noise_left, uncertainty_margin
from tenseg_sim.control.governor import make_governor
from tenseg_sim.control.reference import Reference, StepReport
from tenseg_sim.control.tracking import Tracker, acceleration_limit, derated_bandwidth
from tenseg_sim.errors import PlanningError, SolverError
from tenseg_sim.motion.strategy import STRATEGIES, Strategy
from tenseg_sim.path import planning
from tenseg_sim.redundancy import make_solver
from tenseg_sim.robot import body, kinematics
from tenseg_sim.robot.segment import tension_limit
from tenseg_sim.sim import model
from tenseg_sim.sim.monitor import ContactMonitor


@dataclass
class Trajectory:
    """Per-control-step records.

    Attributes:
        t: Time [s].
        q: Joint angles in MuJoCo, shape (steps, n) [rad].
        qdot: Joint velocities in MuJoCo, shape (steps, n) [rad/s].
        q_measured: The angles the controller read (with the sensor faults), shape (steps, n) [rad].
        qdot_estimated: The velocities it used (MuJoCo's without faults, else estimated from the
            measured angles, :mod:`tenseg_sim.control.estimation`), shape (steps, n) [rad/s].
        ee: Measured end-effector position, shape (steps, 2) [m].
        q_ref: Reference (commanded) joint angles, shape (steps, n) [rad].
        u: Rest-length commands in force, ``u_1_left, u_1_right, ...`` [m].
        clearance: Minimum robot-obstacle signed distance measured by MuJoCo [m].
        self_clearance: Minimum distance between non-adjacent links measured by MuJoCo [m].
        ref_clearance: Exact clearance of the reference body [m].
        tracking_error: Largest distance of a body point from the reference body [m].
        status: Solver status of the reference step taken at that time ("" if none).
        ee_error: End-effector residual of that step [m].
    """

    t: list[float] = field(default_factory=list)
    q: list[NDArray] = field(default_factory=list)
    qdot: list[NDArray] = field(default_factory=list)
    q_measured: list[NDArray] = field(default_factory=list)
    qdot_estimated: list[NDArray] = field(default_factory=list)
    ee: list[NDArray] = field(default_factory=list)
    q_ref: list[NDArray] = field(default_factory=list)
    u: list[NDArray] = field(default_factory=list)
    clearance: list[float] = field(default_factory=list)
    self_clearance: list[float] = field(default_factory=list)
    ref_clearance: list[float] = field(default_factory=list)
    tracking_error: list[float] = field(default_factory=list)
    status: list[str] = field(default_factory=list)
    ee_error: list[float] = field(default_factory=list)

    def arrays(self) -> dict[str, NDArray]:
        """The records as numpy arrays."""
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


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
        metrics: The ``metrics.json`` document.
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


class _Seen(NamedTuple):
    """One control step's state: MuJoCo's, what the controller sees of it, and how far off the reference it is.

    ``q, v, ee, true_error, true_dist`` are MuJoCo's; ``y, v_seen`` the angles and velocities the
    controller uses; ``error, share, link`` the deviation (:meth:`_Loop.deviation`) and ``dist``
    the distance to the goal of the pose it sees [rad, rad/s, m].
    """

    t: float
    q: NDArray
    v: NDArray
    y: NDArray
    v_seen: NDArray
    ee: NDArray
    error: float
    true_error: float
    share: float
    link: int
    dist: float
    true_dist: float


class _Loop:
    """State of one closed-loop run (kept small: see :func:`run`; the controller as :func:`adapted` makes it)."""

    def __init__(self, scenario: Scenario, controller: Controller, strategy: Strategy, margin: float = 0.0) -> None:
        self.sc, self.ctl, self.strategy = scenario, controller, strategy
        faults = scenario.faults
        self.faulty, self.margin = faults.active, margin
        self.springs = faults.draw(scenario.robot.segments)
        self.spec = model.build(scenario)
        if self.faulty:
            apply_springs(self.spec, scenario.robot.stiffness, self.springs)
        self.m = self.spec.compile()
        self.d = mujoco.MjData(self.m)
        mujoco.mj_resetDataKeyframe(self.m, self.d, self.m.key("home").id)
        mujoco.mj_forward(self.m, self.d)
        self.actuation = Actuation(self.m, self.d, faults)
        self.command_u = self.d.ctrl.copy()
        self.sensor = Sensor(faults)
        self.estimator = Estimator(controller.loop.rate, controller.tracking.velocity_cutoff)
        self.before_failure: tuple[int, int] | None = None
        self.follow_limit = follow_limit(faults.sensor_noise, faults.sensor_bias)
        self.following = 0.0  # largest measured hinge error before a tendon failed [rad]
        self.limp: int | None = None  # the segment found not following (index), made limp for the hold
        self.speed_floor = K_SIGMA * noise_left(faults.sensor_noise, controller.loop.rate,
                                                controller.tracking.velocity_cutoff)[1]
        self.monitor = ContactMonitor(self.m)
        self.h = 1.0 / controller.loop.rate
        self.reference = Reference(scenario, controller.step, make_solver(controller.solver),
                                   make_governor(self.m, scenario.robot, controller.tracking, controller.loop.rate))
        self.tracker = Tracker(self.m, scenario.robot, controller.tracking, self.h)
        self.substeps = max(1, round(self.h / self.m.opt.timestep))
        self.traj = Trajectory()
        self.tracking = 0.0
        self.joint_motion = 0.0
        self.saturated = 0
        self.control_s = self.physics_s = 0.0
        self.statuses: dict[str, int] = {}
        self.corrected = self.shortened = self.governed = self.forced = 0
        self.pace = 1.0  # speed factor of the reference from the governor (:func:`pace`)
        self.snap_limit = tension_limit(scenario.robot.a, scenario.robot.b)
        self.snaps = 0
        self.first_snap: tuple[float, str] | None = None
        self.time_to_goal: float | None = None
        self.last_report = None
        self.driver: Driver | None = None
        self.deadline = 0.0

    def physics(self, steps: int) -> None:
        """Advance the physics, counting contacts and snap-throughs (a hinge past the tension limit)."""
        t = time.perf_counter()
        for _ in range(steps):
            self.actuation.apply(self.command_u)
            if self.actuation.failed_at is not None and self.before_failure is None:
                self.before_failure = (self.monitor.contacts, self.monitor.self_contacts)
            mujoco.mj_step(self.m, self.d)
            self.monitor.count(self.d)
            beyond = np.abs(self.d.qpos) > self.snap_limit
            if beyond.any():
                self.snaps += 1
                if self.first_snap is None:
                    self.first_snap = (float(self.d.time), f"hinge_{int(np.argmax(beyond)) + 1}")
        self.physics_s += time.perf_counter() - t

    def deviation(self, q: NDArray) -> tuple[float, float, int]:
        """Tracking error and its share of the clearance at the measured pose ``q``.

        Returns:
            ``(e, rho, k)``: the largest distance of a body point from the reference body [m],
            ``rho = max_k e_k / (min(margin, c_k) - B)`` with ``c_k`` the clearance the reference
            leaves link ``k`` (to the obstacles, and to the other links where the step has self
            rows) and ``B`` the clearance the declared faults cost (0 without faults; the margins
            were raised by it), and the link that attains it (for ``pinv``, which has no safety
            rows, ``c_k`` is ignored).
        """
        r, ref = self.sc.robot, self.reference
        margin = self.ctl.step.margin or 0.01 + self.margin  # without obstacle rows the margin was not raised
        e = body.displacements(q, ref.q, r.a, r.b)
        room = np.full(e.size, margin)
        if ref.solver.safe:
            if self.sc.obstacles:
                room = np.minimum(room, ref.clearances(ref.q).min(axis=1))
            if ref.step.limit("self_distance") is not None and r.segments > 1:
                room = np.minimum(room, body.self_gaps(ref.q, r.a, r.b).min(axis=1))
        share = e / np.maximum(room - self.margin, 1e-12)
        k = int(np.argmax(share))
        return float(e.max()), float(share[k]), k

    def sense(self, q: NDArray, v: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """What the controller sees of MuJoCo's state ``(q, v)``: ``(angles, velocities, pose)``.

        Without faults all three are the exact state; with faults the angles are the sensor's and
        the velocities and the pose (for the gate and the goal test) the estimator's.
        """
        if not self.faulty:
            return q, v, q
        y = self.sensor.read(q)
        v_hat, pose = self.estimator.update(y, self.reference.q)
        return y, v_hat, pose

    def record(self, q: NDArray, v: NDArray, ee: NDArray, error: float, status: str = "",
               ee_error: float = 0.0, seen: tuple[NDArray, NDArray] | None = None) -> None:
        tr, r = self.traj, self.sc.robot
        if tr.q:
            self.joint_motion += float(np.sum((q - tr.q[-1]) ** 2))
        tr.t.append(float(self.d.time))
        tr.q.append(q)
        tr.qdot.append(v)
        y, v_seen = (q, v) if seen is None else seen
        tr.q_measured.append(y)
        tr.qdot_estimated.append(v_seen)
        tr.ee.append(ee)
        tr.q_ref.append(self.reference.q.copy())
        tr.u.append(self.d.ctrl.copy())
        mujoco.mj_kinematics(self.m, self.d)  # geom poses of the current qpos (mj_step leaves the previous ones)
        tr.clearance.append(self.monitor.clearance(self.d))
        tr.self_clearance.append(self.monitor.self_clearance(self.d, r.a, r.b))
        tr.ref_clearance.append(body.clearance(self.reference.q, r.a, r.b, self.sc.centers, self.sc.radii))
        tr.tracking_error.append(error)
        tr.status.append(status)
        tr.ee_error.append(ee_error)

    def gate(self, share: float) -> float:
        """Speed factor from the share ``rho`` of its clearance a link's tracking error takes (1 to 0)."""
        lp = self.ctl.loop
        return float(np.clip((lp.stop_error - share) / (lp.stop_error - lp.slow_error), 0.0, 1.0))

    def step(self, share: float, q: NDArray, v: NDArray) -> tuple[str, float]:
        """One control step: advance the reference (unless the gate holds it) and command the tracker at ``(q, v)``."""
        t0 = time.perf_counter()
        scale = self.gate(share)
        status, ee_error = "", 0.0
        if scale > 0.0:
            dp, q_target = self.driver.command(self.reference, scale)
            report = self.reference.advance(dp, q_target, self.pace)  # the whole step at the pace
            self.last_report = report
            status, ee_error = report.status, report.ee_error
            self.statuses[status] = self.statuses.get(status, 0) + 1
            self.corrected += report.corrections > 0
            self.shortened += report.scale < 1.0
            self.governed += report.governed < 1.0
            self.forced += report.forced
            self.pace = pace(self.pace, report)
        else:
            self.driver.stop()
            self.reference.hold()
        self.command(q, v)
        self.control_s += time.perf_counter() - t0
        return status, ee_error

    def command(self, q: NDArray, v: NDArray) -> None:
        """Rest lengths that make the body, seen at ``(q, v)``, track the reference.

        They reach the springs through :class:`~tenseg_sim.config.faults.Actuation`.
        """
        ref = self.reference
        ctrl, saturated = self.tracker.command(q, v, ref.q - ref.dq, ref.dq / self.h)
        self.command_u = ctrl
        self.saturated += int(saturated.any())

    def follow(self, driver: Driver | None) -> bool:
        """Make ``driver`` the one the reference follows, with a time budget of its own; ``False`` if none."""
        if driver is None:
            return False
        lp, t = self.ctl.loop, float(self.d.time)
        self.driver, self.reference.step = driver, driver.step
        self.deadline = t + lp.time_factor * (driver.remaining() / lp.speed + lp.speed / lp.accel) + lp.time_margin
        if lp.timeout > 0:
            self.deadline = min(self.deadline, lp.timeout)
        return True

    def observe(self) -> _Seen:
        """Measure, estimate and record the state; the deviation of the pose the controller sees."""
        r, goal = self.sc.robot, np.asarray(self.sc.goal)
        q, v = self.d.qpos.copy(), self.d.qvel.copy()
        y, v_seen, pose = self.sense(q, v)
        ee = kinematics.forward(q, r.b)[1]
        error, share, link = self.deviation(pose)
        true_error = float(body.displacements(q, self.reference.q, r.a, r.b).max()) if self.faulty else error
        self.tracking = max(self.tracking, true_error)
        true_dist = float(np.linalg.norm(ee - goal))
        dist = float(np.linalg.norm(kinematics.forward(pose, r.b)[1] - goal)) if self.faulty else true_dist
        return _Seen(float(self.d.time), q, v, y, v_seen, ee, error, true_error, share, link, dist, true_dist)

    def settled(self, seen: _Seen) -> bool:
        """Whether the body has come to rest on the start pose (from the second measurement on)."""
        lp = self.ctl.loop
        return (len(self.traj.t) > 1 and seen.share < lp.slow_error
                and float(np.max(np.abs(seen.v_seen))) < lp.settle_speed + self.speed_floor)

    def fault(self, seen: _Seen, settled: bool) -> str:
        """Why the run must stop now for a fault, or ``""``."""
        lp, t = self.ctl.loop, seen.t
        if self.faulty and settled:
            off = np.abs(seen.y - self.reference.q)
            j = int(np.argmax(off))
            if self.actuation.failed_at is None:
                self.following = max(self.following, float(off[j]))
            if off[j] > self.follow_limit:
                self.limp = j
                return (f"fault: segment {j + 1} is not following its command (tendon failure?) at t = {t:.3f} s: "
                        f"hinge_{j + 1} is {off[j]:.3f} rad off the reference (limit {self.follow_limit:.3f} rad)")
        if seen.share > lp.fault_error and settled:
            return (f"fault at t = {t:.3f} s: link_{seen.link} is off the reference by {seen.share:.0%} of the "
                    f"clearance it has (tracking error {1e3 * seen.error:.1f} mm)")
        if not settled and t > lp.stall_time:
            return (f"fault at t = {t:.3f} s: the body did not settle on the start pose within {lp.stall_time:g} s "
                    f"(link_{seen.link} is off it by {seen.share:.0%} of its clearance)")
        return ""

    def loop(self) -> tuple[bool, str]:
        lp = self.ctl.loop
        if not self.follow(self.strategy.begin(self.reference)):
            return False, self.strategy.reason
        best, last_progress, progress = np.inf, 0.0, 0.0
        status, ee_error, settled = "", 0.0, not self.faulty
        while True:
            seen = self.observe()
            self.record(seen.q, seen.v, seen.ee, seen.true_error, status, ee_error, (seen.y, seen.v_seen))
            t, dist = seen.t, seen.dist
            if self.time_to_goal is None and seen.true_dist < lp.goal_tolerance:
                self.time_to_goal = t
            settled = settled or self.settled(seen)
            why = self.fault(seen, settled)
            if why:
                return False, why
            if self.driver.finished(self.reference):
                if self.follow(self.strategy.next(self.reference, self.driver)):
                    best, last_progress, progress = np.inf, t, 0.0
                elif dist < lp.goal_tolerance and np.max(np.abs(seen.v_seen)) < lp.settle_speed + self.speed_floor:
                    if seen.true_dist >= lp.goal_tolerance:
                        return False, (f"the end effector looks {1e3 * dist:.1f} mm from the goal but is "
                                       f"{1e3 * seen.true_dist:.1f} mm from it (sensor error)")
                    return True, "reached the goal"
            if self.driver.progress() > progress + 1e-4 or dist < best - 1e-4 or not settled:
                best, last_progress, progress = min(best, dist), t, max(progress, self.driver.progress())
            if t - last_progress > lp.stall_time:
                if not self.follow(self.strategy.recover(self.reference)):
                    why = f"; {self.strategy.reason}" if self.strategy.reason else ""
                    return False, f"no progress for {lp.stall_time:g} s (goal {dist:.4f} m away){why}"
                best, last_progress, progress = np.inf, t, 0.0
            if t >= self.deadline:
                return False, f"timeout: the time budget of {self.deadline:.1f} s is spent (goal {dist:.4f} m away)"
            try:
                status, ee_error = self.step(seen.share if settled else np.inf, seen.y, seen.v_seen)
            except SolverError as exc:
                return False, f"infeasible step at t = {t:.3f} s: {exc}"
            self.physics(self.substeps)

    def brake(self) -> None:
        """Bring the reference to rest along its driver at the loop's ``accel``, the rows on, the gate obeyed.

        Held at once, a long chain moving at speed whips its base hinge past the tension limit
        (:mod:`tenseg_sim.control.tracking`, *Authority*); braking takes ``speed / accel`` at most.
        """
        lp, driver = self.ctl.loop, self.driver
        while driver is not None and driver.speed > 0.0 and not driver.finished(self.reference):
            y, v_seen, pose = self.sense(self.d.qpos.copy(), self.d.qvel.copy())
            scale = min(self.gate(self.deviation(pose)[1]),
                        max(0.0, driver.speed - lp.accel * self.h) / lp.speed)
            if scale <= 0.0:
                break
            dp, q_target = driver.command(self.reference, scale)
            try:
                self.reference.advance(dp, q_target)
            except SolverError:
                break
            self.command(y, v_seen)
            self.physics(self.substeps)

    def fault_report(self, stopped: float) -> dict | None:
        """The faults applied and what they did, for ``metrics.json`` (``None`` without faults).

        ``stopped_after_failure`` is ``None`` unless a tendon failed before the loop ended (a failure
        during the final hold still counts its contacts).

        Args:
            stopped: When the loop ended (the hold began) [s].
        """
        if not self.faulty:
            return None
        act, mon = self.actuation, self.monitor
        failed = act.failed_at is not None
        after = (mon.contacts - self.before_failure[0], mon.self_contacts - self.before_failure[1]) if failed \
            else (None, None)
        return {"settings": self.sc.faults.to_dict(), "stiffness_factors": self.springs.stiffness.tolist(),
                "rest_length_offsets": self.springs.rest_length.tolist(), "delay_steps": act.steps,
                "margin": self.margin, "velocity_cutoff": self.ctl.tracking.velocity_cutoff,
                "bandwidth": self.tracker.settings.bandwidth, "follow_limit": self.follow_limit,
                "max_hinge_error": self.following, "limp_segment": None if self.limp is None else self.limp + 1,
                "failed_at": act.failed_at,
                "stopped_after_failure": stopped - act.failed_at if failed and act.failed_at <= stopped else None,
                "contacts_after_failure": after[0], "self_contacts_after_failure": after[1]}

    def hold(self) -> None:
        """Brake, then hold the reference for ``hold_time`` with the tracker on, still counting contacts.

        A segment found not following its command (:meth:`fault`) is made limp instead: both its
        rest lengths at the longest (no tension), so that the spring left to it cannot swing its
        hinge to the limit and the distal body with it; the other hinges hold the reference.
        """
        if self.limp is None:
            self.brake()
        self.reference.hold()
        slack = self.m.actuator_ctrlrange[:, 1]
        for _ in range(max(1, round(self.ctl.loop.hold_time / self.h))):
            y, v_seen, _ = self.sense(self.d.qpos.copy(), self.d.qvel.copy())
            self.command(y, v_seen)
            if self.limp is not None:
                pair = slice(2 * self.limp, 2 * self.limp + 2)
                self.command_u[pair] = slack[pair]
            self.physics(self.substeps)


#: Pace kept after a forced step (:func:`pace`).
SLOW_DOWN = 0.8
#: Pace regained per step otherwise (back to full speed in a second at 100 Hz).
SPEED_UP = 0.01
#: Smallest pace.
MIN_PACE = 0.02


def pace(current: float, report: StepReport) -> float:
    """The reference's next speed factor: slower while it needs steps the hinges cannot follow.

    A forced step (:mod:`tenseg_sim.control.governor`) changed the reference's increment by more than the
    springs can exert back, because a gentler step failed the exact check: the reference is
    pressing against a limit, and the solver's steps jump (an active set or the exact check's
    halving switching from step to step). Those jumps scale with the step length, so the reference
    slows down, by :data:`SLOW_DOWN` per forced step, and speeds up again by :data:`SPEED_UP` per
    step after. The pace scales the whole step (:meth:`~tenseg_sim.control.reference.Reference.advance`),
    not the driver's displacement alone: pressed between obstacles, a long chain's steps are
    push-outs and self-motion more than end-effector motion (``long-001``, 44 segments, ``paper``:
    at the slowest pace of the driver alone its body still moved at the step bound, and hinge 22,
    0.01 rad from its working limit, snapped through).
    """
    if report.forced:
        return max(MIN_PACE, SLOW_DOWN * current)
    return min(1.0, current + SPEED_UP)


def held_back(ctl: Controller, scenario: Scenario) -> Controller:
    """The preset at the acceleration a long chain's springs can hold back (:func:`.tracking.acceleration_limit`).

    Where the limit is below ``loop.accel`` by the factor ``f``, ``accel`` is scaled by ``f`` and
    the reference's speeds by ``sqrt(f)`` (:meth:`~tenseg_sim.control.controller.Controller.slowed`:
    ``speed``, the step bound, the rows' push-outs): every acceleration of the reference, along the
    path and ``v^2`` times its curvature, then scales by ``f``. The velocity dampers of the limits (a
    ``gain`` below 1) scale by ``sqrt(f)`` too: a damper's deceleration is ``gain v / h``, so it
    stays matched to the slowed loop. Without the step bound and the push-outs, a long chain
    pressed between obstacles moved its body at the full step bound (2 mm per step) at the
    slowest pace, in push-outs alone (``long-001``, 44 segments, ``paper``), and no step the exact
    check admitted could stop it within what its weakest hinge could exert.
    """
    scale = acceleration_limit(scenario.robot, ctl.tracking) / ctl.loop.accel
    if scale >= 1.0:
        return ctl
    slowed = ctl.slowed(np.sqrt(scale))
    return replace(slowed, loop=replace(slowed.loop, accel=scale * ctl.loop.accel),
                   step=slowed.step.damped(np.sqrt(scale)))


def adapted(ctl: Controller, scenario: Scenario) -> tuple[Controller, float]:
    """The preset for the scenario's declared faults, and the clearance ``B`` [m] they cost.

    First the acceleration limit of long chains (:func:`held_back`). Without faults: the preset,
    no integral action (the robot is its model), ``B = 0``. With faults: the bandwidth derated to
    keep its phase margin with the velocity estimate and the delay
    (:func:`~tenseg_sim.control.tracking.derated_bandwidth`), the reference slowed by the same factor
    (speed and step bound: the tracking lag, speed over bandwidth, stays as it was), and every
    margin raised by ``B`` (:func:`~tenseg_sim.control.estimation.uncertainty_margin`, of the slowed step).
    """
    ctl = held_back(ctl, scenario)
    f, tr = scenario.faults, ctl.tracking
    if not f.active:
        return replace(ctl, tracking=replace(tr, integral_time=0.0)), 0.0
    bandwidth = derated_bandwidth(tr.bandwidth, f.delay, 1.0 / ctl.loop.rate, tr.velocity_cutoff)
    ctl = replace(ctl.slowed(bandwidth / tr.bandwidth), tracking=replace(tr, bandwidth=bandwidth))
    margin = uncertainty_margin(f.sensor_noise, f.sensor_bias, f.delay, scenario.robot, ctl.loop.rate,
                                tr.velocity_cutoff, ctl.step.point_step)
    return ctl.with_margin(margin), margin


def run(scenario: Scenario, controller: Controller | str = "global") -> RunResult:
    """Plan the end-effector path, then drive the simulated robot along it.

    Args:
        scenario: The task.
        controller: A :class:`Controller` or the name/path of a preset.

    Returns:
        The :class:`RunResult` (``metrics`` says whether it succeeded, why it
        stopped, and how many contacts MuJoCo saw).

    Raises:
        PlanningError: No end-effector path exists.
    """
    ctl, margin = adapted(controller if isinstance(controller, Controller) else Controller.load(controller), scenario)
    wall = time.perf_counter()
    path, targets, why = None, None, ""
    try:
        path = planning.plan(scenario, ctl.planner_for(scenario.planner))
        targets = planning.resample(path.waypoints, ctl.loop.ee_step)[1:]
    except PlanningError as exc:
        if ctl.strategy.name == "local":
            raise
        why = f"no end-effector path ({exc})"
    plan_s = time.perf_counter() - wall
    strategy = STRATEGIES[ctl.strategy.name](scenario, ctl, targets, why)
    lp = _Loop(scenario, ctl, strategy, margin)
    success, reason = lp.loop()
    diagnosis = None
    if not success:
        diagnosis, summary = diagnose(lp.reference, lp.last_report, lp.statuses, strategy.stats)
        reason = f"{reason}: {summary}" if summary else reason
    stopped = float(lp.d.time)
    lp.hold()
    q_end, v_end = lp.d.qpos.copy(), lp.d.qvel.copy()
    ee_end = kinematics.forward(q_end, scenario.robot.b)[1]
    lp.record(q_end, v_end, ee_end, lp.deviation(q_end)[0], seen=lp.sense(q_end, v_end)[:2])
    tr = lp.traj.arrays()
    mon = lp.monitor
    touched = [f"{mon.contacts} contacts"] * bool(mon.contacts) + [f"{mon.self_contacts} self-contacts"] * bool(
        mon.self_contacts) + [f"{lp.snaps} snap-through steps"] * bool(lp.snaps)
    travelled = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(tr["ee"], axis=0), axis=1))))
    arrived = None if lp.time_to_goal is None else int(np.searchsorted(tr["t"], lp.time_to_goal))
    metrics = {
        "success": bool(success and not touched),
        "reason": f"{reason}; but {' and '.join(touched)}" if touched else reason,
        "contacts": mon.contacts,
        "first_contact": mon.first_contact,
        "self_contacts": mon.self_contacts,
        "first_self_contact": mon.first_self_contact,
        "min_clearance": float(np.min(tr["clearance"])) if mon.has_obstacles else None,
        "min_self_clearance": float(np.min(tr["self_clearance"])) if np.isfinite(tr["self_clearance"]).any() else None,
        "min_reference_clearance": float(np.min(tr["ref_clearance"])) if lp.monitor.has_obstacles else None,
        "snap_throughs": lp.snaps,
        "first_snap_through": lp.first_snap,
        "time_to_goal": lp.time_to_goal,
        "speed": None if arrived is None else float(travelled[arrived] / max(lp.time_to_goal, 1e-9)),
        "final_error": float(np.linalg.norm(ee_end - np.asarray(scenario.goal))),
        "path_length": float(travelled[-1]),
        "planned_length": None if path is None else path.length,
        "planner": None if path is None else {"method": path.method, "fallback": path.fallback or None},
        "joint_motion": lp.joint_motion,
        "max_tracking_error": lp.tracking,
        "max_ee_step_error": float(np.max(tr["ee_error"])),
        "step_status": lp.statuses,
        "steps": int(sum(lp.statuses.values())),
        "corrected_steps": lp.corrected,
        "shortened_steps": lp.shortened,
        "governed_steps": lp.governed,
        "forced_steps": lp.forced,
        "saturated_steps": lp.saturated,
        "sim_time": float(lp.d.time),
        "wall_time": time.perf_counter() - wall,
        "plan_time": plan_s,
        "control_time": lp.control_s,
        "physics_time": lp.physics_s,
        "control_step_us": 1e6 * lp.control_s / max(1, sum(lp.statuses.values())),
        "strategy": strategy.stats,
        "diagnosis": diagnosis,
        "faults": lp.fault_report(stopped),
        "controller": ctl.name,
        "controller_preset": ctl.to_dict(),
        "segments": scenario.robot.segments,
        "scenario": scenario.name,
    }
    return RunResult(scenario, ctl, path, targets, lp.traj, metrics, lp.spec)
