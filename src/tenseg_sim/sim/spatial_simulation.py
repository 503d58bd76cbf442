"""The closed loop of the spatial manipulator: :func:`run` plans a 3D path, then drives MuJoCo along it.

The planar loop's method in 3D (``docs/spatial.md``, *The closed loop*): the lattice planner
(:mod:`tenseg_sim.path.lattice`) gives the end-effector path; at the control rate the driver's
target (:mod:`tenseg_sim.control.spatial_drivers`) moves along it, paced by the gate
(:mod:`tenseg_sim.control.spatial_gate`), one step QP (:mod:`tenseg_sim.redundancy.spatial_step`)
moves the reference configuration towards it keeping every link clear of the obstacles and of the
other links, and the computed-torque tracker (:class:`~tenseg_sim.control.tracking.Tracker`, on the
spatial model: gravity is in its bias term) sets the rest lengths that make MuJoCo's body follow;
MuJoCo counts every contact. The run succeeds when the reference has reached the goal, the end
effector is within ``goal_tolerance`` and the joints have settled. When the target has not moved
for ``stall_time``, the ``global`` strategy plans a joint-space path from the reference's pose
(:mod:`tenseg_sim.motion.spatial_motion`) and follows it; where the lattice finds no end-effector
path, it plans one from the start at once (the reason recorded), as the planar ``_plan``; otherwise,
or when it finds none, or the time runs out (``time_factor`` times the path's duration at ``speed``
plus ``time_margin``, at most ``timeout``), the run stops safely, saying why.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.faults import FaultSettings
from tenseg_sim.config.spatial_scenario import SpatialScenario
from tenseg_sim.control import spatial_gate
from tenseg_sim.control.adaptation import held_back
from tenseg_sim.control.controller import Controller
from tenseg_sim.control.diagnosis import diagnose_spatial
from tenseg_sim.control.governor import make_governor
from tenseg_sim.control.spatial_drivers import EndEffectorDriver, JointPathDriver, SpatialDriver, joint_step
from tenseg_sim.control.spatial_reference import SpatialReference
from tenseg_sim.control.tracking import Tracker
from tenseg_sim.errors import PlanningError
from tenseg_sim.motion.budget import plan_seed
from tenseg_sim.motion.strategy import Progress, quiet
from tenseg_sim.path import lattice
from tenseg_sim.redundancy import make_solver
from tenseg_sim.redundancy.spatial_step import SpatialStep
from tenseg_sim.robot import spatial_body, spatial_kinematics
from tenseg_sim.sim import spatial_model
from tenseg_sim.sim.plant import Plant
from tenseg_sim.sim.recorder import document
from tenseg_sim.sim.spatial_monitor import SpatialContactMonitor
from tenseg_sim.sim.spatial_recorder import SpatialTrajectory, motion_metrics

__all__ = ["SpatialRunResult", "SpatialTrajectory", "run"]

#: A joint-space plan is followed to its end when no triangle vertex is farther than this from its last pose [m].
ARRIVED = 5e-4
#: Control steps the reference may take to brake to a stop after the loop (then it holds at once).
BRAKE_STEPS = 500
#: The parts of ``wall_time`` that are measured; ``other_time`` is the rest.
_PARTS = ("plan_time", "control_time", "physics_time", "record_time")


@dataclass(frozen=True)
class SpatialRunResult:
    """Everything a spatial run produced.

    Attributes:
        scenario: The task.
        controller: The preset used.
        path: The planned end-effector path (:class:`~tenseg_sim.path.lattice.LatticePath`); ``None`` where
            the lattice found none and the ``global`` strategy planned in joint space from the start.
        trajectory: Per-control-step records.
        metrics: The ``metrics.json`` document (the planar schema, :data:`~tenseg_sim.sim.recorder.METRICS`).
        spec: The exact model simulated.
    """

    scenario: SpatialScenario
    controller: Controller
    path: lattice.LatticePath | None
    trajectory: SpatialTrajectory
    metrics: dict
    spec: mujoco.MjSpec

    @property
    def planned(self) -> NDArray:
        """The planned end-effector path's waypoints, shape (k, 3) [m] (none without a path)."""
        return np.empty((0, 3)) if self.path is None else self.path.points


class _Loop:
    """One closed-loop run of a spatial scenario (see the module docstring)."""

    def __init__(self, scenario: SpatialScenario, ctl: Controller, path: lattice.LatticePath | None,
                 progress: Progress) -> None:
        self.sc, self.ctl, self.progress = scenario, ctl, progress
        self.lp = ctl.loop
        self.h = 1.0 / self.lp.rate
        self.plant = Plant(scenario, self.lp.rate, spatial_model.build(scenario), SpatialContactMonitor,
                           FaultSettings())
        self.tracker = Tracker(self.plant.m, scenario.robot, ctl.tracking, self.h)
        self.arrays = scenario.arrays()
        self.solver = make_solver(ctl.solver)
        self.reference = SpatialReference(scenario.start, self.solver,
                                          make_governor(self.plant.m, scenario.robot, ctl.tracking, self.lp.rate),
                                          self.arrays, scenario.robot.a, scenario.robot.b)
        self.step = SpatialStep.of(ctl.step)
        self.driver: SpatialDriver | None = None if path is None else EndEffectorDriver(self.step, path.points,
                                                                                         self.lp, self.lp.rate)
        self.drivers = [] if path is None else [self.driver.name]
        self.ee_path = None if path is None else path.points  # what tip-following slides along
        self.plans: list[dict] = []
        self.motion_plan_s = 0.0
        self.tr = SpatialTrajectory()
        self.statuses: dict[str, int] = {}
        self.control_s = self.record_s = 0.0
        self.saturated = self.governed = self.forced = 0
        self.time_to_goal: float | None = None
        self.tracking = 0.0

    @property
    def q_ref(self) -> NDArray:
        """The reference configuration [rad]."""
        return self.reference.q

    def ee_ref(self) -> NDArray:
        """The reference configuration's end effector [m]."""
        return spatial_kinematics.forward(self.q_ref, self.sc.robot.b)[1]

    def advance(self, q: NDArray) -> tuple[str, float]:
        """One reference step towards the driver's targets, paced by the gate; the solver status and the residual.

        The gate (:mod:`tenseg_sim.control.spatial_gate`) compares MuJoCo's body ``q`` with the
        reference's: past ``loop.stop_error`` the reference brakes to a stop within the governor's
        bound (status ``held``, :meth:`~tenseg_sim.control.spatial_reference.SpatialReference.brake`);
        a solver that is not ``safe`` (pinv) has none.
        """
        r = self.sc.robot
        scale = 1.0  # pinv, the baseline without rows, has no gate either
        if self.solver.safe:
            scale = spatial_gate.pace(spatial_gate.share(q, self.q_ref, r.a, r.b, *self.arrays), self.lp)
        if scale == 0.0:  # the reference brakes within what its hinges' springs exert back
            outcome = self.reference.brake(self.driver.step)
            self.governed += int(outcome.governed < 1.0)
            self.statuses["held"] = self.statuses.get("held", 0) + 1
            return "held", 0.0
        dp, q_target = self.driver.command(self.q_ref, r.b, scale)
        outcome = self.reference.advance(self.driver.step, dp, q_target)
        self.governed += int(outcome.governed < 1.0)
        self.forced += int(outcome.forced)
        status = outcome.status
        self.statuses[status] = self.statuses.get(status, 0) + 1
        self.driver.advance(self.q_ref, scale)
        return status, outcome.ee_error

    def arrived(self) -> bool:
        """Whether the reference has finished what its driver follows (the goal, or the plan's last pose)."""
        d = self.driver
        if not d.at_end():
            return False
        if d.name == "end_effector":
            return self.lp.within_goal(float(np.linalg.norm(self.ee_ref() - self.sc.goal)))
        return d.behind(self.q_ref, d.length) < ARRIVED

    def replan(self) -> str:
        """Follow a joint-space plan from the reference's pose (the ``global`` strategy); ``""`` or why not."""
        if self.ctl.strategy.name != "global":
            return "the local strategy does not plan"
        if len(self.plans) > self.ctl.strategy.replans:
            return f"{len(self.plans)} joint-space plans made (strategy.replans = {self.ctl.strategy.replans})"
        from tenseg_sim.motion.spatial_motion import plan_spatial_motion  # OMPL only where it is used

        t0 = time.perf_counter()
        seed = plan_seed(self.sc, self.ctl.name, self.ctl.motion.seed, len(self.plans))
        self.progress("motion plan", 0.0, 0.0, "")
        try:
            path = plan_spatial_motion(self.sc, self.q_ref, self.ctl.motion, seed, tip_path=self.ee_path)
            self.plans.append({"from": float(self.plant.time), "waypoints": len(path.waypoints), **path.stats})
        except PlanningError as exc:
            self.plans.append({"from": float(self.plant.time), "failed": str(exc)})
            return f"no joint-space plan ({exc})"
        finally:
            self.motion_plan_s += time.perf_counter() - t0
        r = self.sc.robot
        self.driver = JointPathDriver(joint_step(self.step), path.waypoints, r.a, r.b, self.lp, self.lp.rate)
        self.drivers.append(self.driver.name)
        return ""

    def control(self, q: NDArray, v: NDArray, q_prev: NDArray) -> None:
        """Rest lengths that track the reference (its velocity over the last step) [m]."""
        u, saturated = self.tracker.command(q, v, self.q_ref, (self.q_ref - q_prev) / self.h)
        self.saturated += int(saturated.any())
        self.plant.actuate(u)

    def record(self, status: str, ee_error: float, phase: str) -> None:
        """Append one row: MuJoCo's state and clearances, the reference and its exact clearance."""
        t0 = time.perf_counter()
        p, r, tr = self.plant, self.sc.robot, self.tr
        q, v = p.measure()
        ee = p.d.site("end_effector").xpos.copy()
        clearance, self_clearance = p.clearances(r.a, r.b)
        tr.t.append(p.time)
        tr.q.append(q)
        tr.qdot.append(v)
        tr.q_ref.append(self.q_ref.copy())
        tr.ee.append(ee)
        tr.ee_ref.append(self.ee_ref())
        tr.u.append(p.d.ctrl.copy())
        tr.clearance.append(clearance)
        tr.self_clearance.append(self_clearance)
        tr.ref_clearance.append(spatial_body.clearance(self.q_ref, r.a, r.b, *self.arrays))
        error = float(np.linalg.norm(ee - tr.ee_ref[-1]))
        tr.tracking_error.append(error)
        self.tracking = max(self.tracking, error)
        tr.ee_error.append(ee_error)
        tr.status.append(status)
        tr.phase.append(phase)
        if self.time_to_goal is None and self.lp.within_goal(float(np.linalg.norm(ee - self.sc.goal))):
            self.time_to_goal = p.time
        self.record_s += time.perf_counter() - t0

    def budget(self) -> float:
        """When the driver's time is up: ``time_factor`` times its path's duration plus ``time_margin`` [s]."""
        lp = self.lp
        end = self.plant.time + lp.time_factor * self.driver.length / lp.speed + lp.time_margin
        return min(end, lp.timeout) if lp.timeout > 0 else end

    def loop(self) -> tuple[bool, str]:
        """Run until success, a stall or the time limit; returns ``(success, reason)``."""
        lp, p = self.lp, self.plant
        budget, best, best_t = self.budget(), 0.0, 0.0
        self.record("", 0.0, "loop")
        while True:
            t0 = time.perf_counter()
            q, v = p.measure()
            q_prev = self.q_ref.copy()
            status, ee_error = self.advance(q)
            self.control(q, v, q_prev)
            self.control_s += time.perf_counter() - t0
            p.step()
            self.record(status, ee_error, "loop")
            self.progress("run", p.time, budget, "s")
            if self.driver.progress > best + 1e-9:
                best, best_t = self.driver.progress, p.time
            done = self.arrived()
            if done and self._settled():
                return True, "goal reached"
            if not done and p.time - best_t > lp.stall_time:
                stall = (f"stalled: the {self.driver.name.replace('_', ' ')} reference made no progress for "
                         f"{lp.stall_time:g} s at {best:.3f} of {self.driver.length:.3f} m")
                why = self.replan()
                if why:
                    return False, f"{stall}; {why}"
                budget, best, best_t = self.budget(), 0.0, p.time
            if p.time > budget:
                return False, f"timeout after {p.time:.1f} s (budget {budget:.1f} s)"

    def diagnose(self, reason: str) -> dict:
        """Why the run stopped (:func:`~tenseg_sim.control.diagnosis.diagnose_spatial`): the ``diagnosis`` document."""
        r, step = self.sc.robot, self.driver.step if self.driver is not None else self.step
        doc, said = diagnose_spatial(reason, self.q_ref, r.working_limit, step, self.reference.last, self.statuses,
                                     self.governed, r.segments, len(self.sc.obstacles),
                                     "" if self.solver.safe else self.solver.name)
        return {"reason": said, "driver": self.driver and self.driver.name, "plans": self.plans, **doc}

    def _settled(self) -> bool:
        """The end effector within ``goal_tolerance`` of the goal and every joint slower than ``settle_speed``."""
        q, v = self.plant.measure()
        ee = self.plant.d.site("end_effector").xpos
        return bool(np.linalg.norm(ee - self.sc.goal) <= self.lp.goal_tolerance
                    and np.abs(v).max() <= self.lp.settle_speed)

    def hold(self) -> None:
        """Brake the reference to a stop, then hold it for ``hold_time`` after the loop (recorded as ``hold``).

        Stopped at once at the goal, a 23-module chain whose reference still crept at 0.02 rad/s
        asked hinge 1, at its working limit, for 0.17 N m its springs could not give, and hinge 1
        snapped through (``clutter-1008``); the brake takes at most :data:`BRAKE_STEPS`.
        """
        for _ in range(BRAKE_STEPS):
            if not self.reference.dq.any():
                break
            q, v = self.plant.measure()
            q_prev = self.q_ref.copy()
            self.reference.brake(self.driver.step)
            self.control(q, v, q_prev)
            self.plant.step()
            self.record("", 0.0, "hold")
        for _ in range(max(1, round(self.lp.hold_time * self.lp.rate))):
            q, v = self.plant.measure()
            self.control(q, v, self.q_ref)
            self.plant.step()
            self.record("", 0.0, "hold")


def plan(scenario: SpatialScenario, ctl: Controller) -> lattice.LatticePath:
    """The end-effector path from the start's end effector to the goal (:func:`tenseg_sim.path.lattice.plan_path`).

    The obstacles are inflated by the end triangle's half base ``a`` and the preset's planner
    margin (the end effector is the centre of that base); the base triangle is kept out as the
    sphere about its middle that covers it.

    Raises:
        PlanningError: No path exists on the lattice.
    """
    r = scenario.robot
    start = spatial_kinematics.forward(np.asarray(scenario.start, dtype=float), r.b)[1]
    starts, ends, radii = scenario.arrays()
    settings = lattice.LatticeSettings(margin=ctl.planner.margin)
    return lattice.plan_path(start, np.asarray(scenario.goal, dtype=float), starts, ends, radii + r.a, r.reach,
                             settings, base_center=(0.5 * r.b, 0.0, 0.0), base_radius=float(np.hypot(r.a, 0.5 * r.b)))


def _plan(scenario: SpatialScenario, ctl: Controller) -> tuple[lattice.LatticePath | None, str]:
    """The end-effector path (:func:`plan`), or ``(None, why)`` where a non-local strategy goes on without it.

    Raises:
        PlanningError: No end-effector path and the ``local`` strategy.
    """
    try:
        return plan(scenario, ctl), ""
    except PlanningError as exc:
        if ctl.strategy.name == "local":
            raise
        return None, f"no end-effector path ({exc})"


def run(scenario: SpatialScenario, controller: Controller | str = "global", progress: Progress = quiet
        ) -> SpatialRunResult:
    """Plan the end-effector path in 3D, then drive the simulated spatial robot along it.

    Args:
        scenario: The task.
        controller: A :class:`Controller` or the name/path of a preset (its step's tasks and limits,
            its solver, its loop and tracking settings; the spatial loop is the local method).
        progress: Called as ``progress(stage, done, total, unit)`` (stages ``"plan"`` and ``"run"``).

    Returns:
        The :class:`SpatialRunResult`.

    Raises:
        PlanningError: No end-effector path exists and the strategy is ``local`` (the others plan in
            joint space from the start, :func:`_plan`).
        ScenarioError: The preset has a task or limit the spatial step does not support.
    """
    ctl = controller if isinstance(controller, Controller) else Controller.load(controller)
    ctl = ctl.resolved(scenario.robot.planar)  # the limits computed for the robot (the authority limit)
    ctl = held_back(ctl, scenario)  # as the planar loop: the acceleration a long chain's springs hold back
    wall = time.perf_counter()
    progress("plan", 0.0, 0.0, "")
    path, why = _plan(scenario, ctl)
    plan_s = time.perf_counter() - wall
    lp = _Loop(scenario, ctl, path, progress)
    failed = "" if path is not None else lp.replan()  # no end-effector path: a joint-space plan from the start
    success, reason = (False, f"{why}; {failed}") if failed else lp.loop()
    diagnosis = None if success else lp.diagnose(reason)
    reason = reason if diagnosis is None else diagnosis["reason"]
    lp.hold()
    mon, plant = lp.plant.monitor, lp.plant
    touched = [f"{mon.contacts} contacts"] * bool(mon.contacts) + [
        f"{mon.self_contacts} self-contacts"] * bool(mon.self_contacts) + [
        f"{plant.snaps} snap-through steps"] * bool(plant.snaps)
    motion = motion_metrics(lp)
    times = {"plan_time": plan_s + lp.motion_plan_s, "motion_plan_time": lp.motion_plan_s, "rollout_time": 0.0,
             "wall_time": time.perf_counter() - wall}
    times["other_time"] = times["wall_time"] - sum({**motion, **times}[k] for k in _PARTS)
    metrics = document({
        **motion, **times,
        "success": bool(success and not touched),
        "reason": f"{reason}; but {' and '.join(touched)}" if touched else reason,
        "planned_length": None if path is None else path.length,
        "planner": {"method": None, "fallback": why} if path is None else {"method": path.method,
                                                                            "fallback": path.fallback},
        "strategy": {"name": ctl.strategy.name, "drivers": lp.drivers, "plans": lp.plans},
        "diagnosis": diagnosis,
        "faults": None, "controller": ctl.name, "controller_preset": ctl.to_dict(),
        "segments": scenario.robot.segments, "scenario": scenario.name,
    })
    return SpatialRunResult(scenario, ctl, path, lp.tr, metrics, plant.spec)
