"""The closed loop in MuJoCo: plan once, then control the tendon-driven robot.

At the control rate, :func:`run`

1. reads the measured joint angles from MuJoCo (closed loop),
2. advances the target along the resampled path once the end effector is
   within ``lookahead`` of it, and asks for ``dp = target - ee`` (at most
   ``lookahead`` long),
3. solves the step QP (:mod:`tenseg_sim.redundancy`) at the measured pose,
4. maps the joint targets ``q + dq`` to rest lengths by inverse statics and
   sets the actuator controls,
5. advances the physics, counting robot-obstacle contacts at every physics
   step.

It finishes when the path is done, the end effector is within
``goal_tolerance`` of the goal and every joint is slower than
``settle_speed``; otherwise it stops safely -- holding the measured shape --
on no progress for ``stall_time``, an infeasible step, or ``timeout``, and
says why. The physical robot lags its commands; the safety margin absorbs the
lag and the linearisation error, and the measured tracking error (command
minus measured pose) is reported.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from tenseg_sim import kinematics, model, planning, statics
from tenseg_sim.controller import Controller
from tenseg_sim.errors import SolverError
from tenseg_sim.monitor import ContactMonitor
from tenseg_sim.redundancy import build, make_solver
from tenseg_sim.scenario import Scenario
from tenseg_sim.segment import tension_limit


@dataclass
class Trajectory:
    """Per-control-step records (measured in MuJoCo).

    Attributes:
        t: Time [s].
        q: Joint angles, shape (steps, n) [rad].
        ee: End-effector position, shape (steps, 2) [m].
        u: Rest-length commands in force, ``u_1_left, u_1_right, ...`` [m].
        clearance: Minimum robot-obstacle signed distance [m].
        status: Solver status of the step taken at that time ("" if none).
        ee_error: End-effector residual of that step [m].
    """

    t: list[float] = field(default_factory=list)
    q: list[NDArray] = field(default_factory=list)
    ee: list[NDArray] = field(default_factory=list)
    u: list[NDArray] = field(default_factory=list)
    clearance: list[float] = field(default_factory=list)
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
        path: The planned end-effector path.
        targets: The resampled path the loop followed, shape (k, 2) [m].
        trajectory: Per-control-step records.
        metrics: The ``metrics.json`` document.
        spec: The exact model simulated.
    """

    scenario: Scenario
    controller: Controller
    path: planning.Path
    targets: NDArray
    trajectory: Trajectory
    metrics: dict
    spec: mujoco.MjSpec


class _Loop:
    """State of one closed-loop run (kept small: see :func:`run`)."""

    def __init__(self, scenario: Scenario, controller: Controller, targets: NDArray) -> None:
        self.sc, self.ctl, self.targets = scenario, controller, targets
        self.spec = model.build(scenario)
        self.m = self.spec.compile()
        self.d = mujoco.MjData(self.m)
        mujoco.mj_resetDataKeyframe(self.m, self.d, self.m.key("home").id)
        mujoco.mj_forward(self.m, self.d)
        self.monitor = ContactMonitor(self.m)
        self.solver = make_solver(controller.solver)
        self.substeps = max(1, round(1.0 / (controller.loop.rate * self.m.opt.timestep)))
        self.traj = Trajectory()
        self.q_cmd = np.asarray(scenario.start, dtype=float)
        self.idx = 0
        self.tracking = 0.0
        self.joint_motion = 0.0
        self.control_s = self.physics_s = 0.0
        self.statuses: dict[str, int] = {}

    def command(self, q_target: NDArray) -> None:
        """Command joint targets (rest lengths by inverse statics).

        The step box keeps ``q + dq`` within the working limit unless the physics already carried a joint
        past it; such targets are commanded as they are (both springs stay in tension up to the tension
        limit), since clipping them would move the body in a way no safety row checked. Only a joint past
        the tension limit (snapped through) is clipped.
        """
        r = self.sc.robot
        limit = (1.0 - 1e-6) * tension_limit(r.a, r.b)
        self.q_cmd = np.clip(q_target, -limit, limit)
        self.d.ctrl[:] = statics.inverse(self.q_cmd, r.a, r.b, r.stiffness, r.preload, limit).interleaved()

    def physics(self, steps: int) -> None:
        t = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(self.m, self.d)
            self.monitor.count(self.d)
        self.physics_s += time.perf_counter() - t

    def record(self, q: NDArray, ee: NDArray, status: str = "", error: float = 0.0) -> None:
        tr = self.traj
        if tr.q:
            self.joint_motion += float(np.sum((q - tr.q[-1]) ** 2))
        tr.t.append(float(self.d.time))
        tr.q.append(q)
        tr.ee.append(ee)
        tr.u.append(self.d.ctrl.copy())
        tr.clearance.append(self.monitor.clearance(self.d))
        tr.status.append(status)
        tr.ee_error.append(error)

    def step(self, q: NDArray, ee: NDArray) -> tuple[str, float]:
        """One control step from the measured pose; returns (solver status, ee residual)."""
        t0 = time.perf_counter()
        lp = self.ctl.loop
        while self.idx < len(self.targets) - 1 and np.linalg.norm(self.targets[self.idx] - ee) < lp.lookahead:
            self.idx += 1
        dp = self.targets[self.idx] - ee
        norm = np.linalg.norm(dp)
        if norm > lp.lookahead:
            dp *= lp.lookahead / norm
        r = self.sc.robot
        problem = build(q, dp, r.b, r.body_radius, self.sc.centers, self.sc.radii, r.working_limit, self.ctl.step,
                        qdot=self.d.qvel)
        result = self.solver.solve(problem)
        self.command(q + result.dq)
        self.statuses[result.status] = self.statuses.get(result.status, 0) + 1
        self.control_s += time.perf_counter() - t0
        return result.status, result.ee_error

    def loop(self) -> tuple[bool, str]:
        lp, goal = self.ctl.loop, np.asarray(self.sc.goal)
        best, last_progress, last_idx = np.inf, 0.0, 0
        status, error = "", 0.0
        while True:
            q = self.d.qpos.copy()
            ee = kinematics.forward(q, self.sc.robot.b)[1]
            self.tracking = max(self.tracking, float(np.max(np.abs(self.q_cmd - q))))
            self.record(q, ee, status, error)
            t, dist = float(self.d.time), float(np.linalg.norm(ee - goal))
            if self.idx == len(self.targets) - 1 and dist < lp.goal_tolerance and \
                    np.max(np.abs(self.d.qvel)) < lp.settle_speed:
                return True, "reached the goal"
            if self.idx > last_idx or dist < best - 1e-4:
                best, last_progress, last_idx = min(best, dist), t, self.idx
            if t - last_progress > lp.stall_time:
                return False, f"no progress for {lp.stall_time:g} s (goal {dist:.4f} m away)"
            if t >= lp.timeout:
                return False, f"timeout after {lp.timeout:g} s (goal {dist:.4f} m away)"
            try:
                status, error = self.step(q, ee)
            except SolverError as exc:
                return False, f"infeasible step at t = {t:.3f} s: {exc}"
            self.physics(self.substeps)

    def hold(self, success: bool) -> None:
        """Keep the last command (success) or hold the measured shape (stop) for ``hold_time``, counting contacts."""
        if not success:
            self.command(self.d.qpos.copy())
        self.physics(round(self.ctl.loop.hold_time / self.m.opt.timestep))


def run(scenario: Scenario, controller: Controller | str = "daqp") -> RunResult:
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
    ctl = controller if isinstance(controller, Controller) else Controller.load(controller)
    wall = time.perf_counter()
    path = planning.plan(scenario, ctl.planner_for(scenario.planner))
    plan_s = time.perf_counter() - wall
    targets = planning.resample(path.waypoints, ctl.loop.ee_step)[1:]
    lp = _Loop(scenario, ctl, targets)
    success, reason = lp.loop()
    lp.hold(success)
    q_end = lp.d.qpos.copy()
    ee_end = kinematics.forward(q_end, scenario.robot.b)[1]
    lp.record(q_end, ee_end)
    tr = lp.traj.arrays()
    metrics = {
        "success": bool(success and lp.monitor.contacts == 0),
        "reason": reason if lp.monitor.contacts == 0 else f"{reason}; but {lp.monitor.contacts} contacts",
        "contacts": lp.monitor.contacts,
        "first_contact": lp.monitor.first_contact,
        "min_clearance": float(np.min(tr["clearance"])) if lp.monitor.has_obstacles else None,
        "final_error": float(np.linalg.norm(ee_end - np.asarray(scenario.goal))),
        "path_length": float(np.sum(np.linalg.norm(np.diff(tr["ee"], axis=0), axis=1))),
        "planned_length": path.length,
        "joint_motion": lp.joint_motion,
        "max_tracking_error": lp.tracking,
        "max_ee_step_error": float(np.max(tr["ee_error"])),
        "step_status": lp.statuses,
        "steps": int(sum(lp.statuses.values())),
        "sim_time": float(lp.d.time),
        "wall_time": time.perf_counter() - wall,
        "plan_time": plan_s,
        "control_time": lp.control_s,
        "physics_time": lp.physics_s,
        "control_step_us": 1e6 * lp.control_s / max(1, sum(lp.statuses.values())),
        "controller": ctl.name,
        "controller_preset": ctl.to_dict(),
        "segments": scenario.robot.segments,
        "scenario": scenario.name,
    }
    return RunResult(scenario, ctl, path, targets, lp.traj, metrics, lp.spec)
