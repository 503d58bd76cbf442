"""Strategies: which driver the reference follows, and what to do when it arrives or stalls.

* ``local`` -- the paper's method: the end-effector path of the planner, followed by the step QP
  (:class:`~tenseg_sim.control.drivers.EndEffectorDriver`); a stall stops the run.
* ``global`` -- the paper's method where it works, a whole-body plan where it would not. It first
  predicts the local method's outcome by a kinematic rollout (the same reference, step QP, exact
  check and driver, no physics: the reference is kinematic, so this is the local method itself
  less the tracker); if the rollout reaches the goal, it runs the local method; otherwise it plans
  a joint-space path with OMPL (:mod:`tenseg_sim.motion.motion_planning`) and tracks it with the
  joint-target task (:class:`~tenseg_sim.control.drivers.JointPathDriver`), the safety rows still on,
  then finishes on the goal with the end-effector equality. When execution stalls anyway (a rollout
  cannot foresee every stall the dynamics cause), it plans again from the reference's pose, up to
  ``replans`` times.

A new strategy is one subclass of :class:`Strategy` registered in :data:`STRATEGIES`.
"""

from __future__ import annotations

import abc
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from tenseg_sim.control.drivers import Driver, EndEffectorDriver, JointPathDriver, joint_step
from tenseg_sim.control.governor import Governor
from tenseg_sim.control.reference import Reference, StepLog
from tenseg_sim.control.supervisor import StallWatch
from tenseg_sim.errors import PlanningError, ScenarioError, SolverError
from tenseg_sim.motion.budget import plan_seed
from tenseg_sim.path import planning
from tenseg_sim.redundancy import make_solver

if TYPE_CHECKING:
    from tenseg_sim.config.scenario import Scenario
    from tenseg_sim.control.controller import Controller

#: A progress reporter: ``progress(stage, done, total, unit)`` while a stage goes on (the stages and their
#: units: :mod:`tenseg_sim.outputs.progress`; the library itself prints nothing).
Progress = Callable[[str, float, float, str], None]


def quiet(stage: str, done: float = 0.0, total: float = 0.0, unit: str = "") -> None:
    """The progress reporter that reports nothing (the default)."""


class Strategy(abc.ABC):
    """Chooses the drivers of a run.

    Args:
        scenario: The task.
        controller: The preset (step, loop, motion planner settings).
        targets: The resampled end-effector path, or ``None`` if the planner found none.
        reason: Why there is no end-effector path (with ``targets=None``).
        progress: Told of the rollout and of each joint-space plan (:data:`Progress`).

    Attributes:
        stats: What the strategy did, for ``metrics.json``.
        reason: Why it gave up, when it returns no driver.
        rollout_s: Wall time of the rollout [s].
        motion_plan_s: Wall time of the joint-space planning, every plan and replan together [s].
    """

    name: str = ""
    #: Whether it plans joint-space paths (``motion.planners``, checked by :func:`tenseg_sim.sim.resolve.resolve`).
    plans_motion: bool = False

    def __init__(self, scenario: Scenario, controller: Controller, targets: np.ndarray | None,
                 reason: str = "", progress: Progress = quiet) -> None:
        self.scenario, self.controller, self.targets, self.reason = scenario, controller, targets, reason
        self.progress = progress
        self.stats: dict = {"strategy": self.name, "drivers": []}
        self.rollout_s = self.motion_plan_s = 0.0

    def end_effector(self, targets: np.ndarray) -> Driver:
        """A driver along an end-effector path."""
        ctl = self.controller
        self.stats["drivers"].append("end_effector")
        return EndEffectorDriver(targets, ctl.step, ctl.loop, ctl.loop.rate)

    @abc.abstractmethod
    def begin(self, reference: Reference) -> Driver | None:
        """The first driver, or ``None`` (and :attr:`reason`)."""

    def next(self, reference: Reference, finished: Driver) -> Driver | None:
        """The driver after ``finished`` arrived; ``None`` when the run is over (the default)."""
        return None

    def recover(self, reference: Reference) -> Driver | None:
        """A driver to go on with after a stall, or ``None`` to stop (the default)."""
        return None


class Local(Strategy):
    """The paper's method: the end-effector path, nothing else."""

    name = "local"

    def begin(self, reference: Reference) -> Driver | None:
        """The end-effector path, if there is one."""
        return None if self.targets is None else self.end_effector(self.targets)


class Global(Strategy):
    """The local method where a rollout says it reaches the goal, a joint-space plan where not; replans."""

    name = "global"
    plans_motion = True

    def begin(self, reference: Reference) -> Driver | None:
        """The local method if its rollout reaches the goal, else a plan."""
        if self.targets is not None:
            t, log = time.perf_counter(), StepLog()
            reached, why = rollout(self.scenario, self.controller, self.targets, reference.governor, log,
                                   self.progress)
            self.rollout_s = time.perf_counter() - t
            self.stats["rollout"] = {"reached": reached, "outcome": why, "time_s": self.rollout_s}
            if reached:
                reference.replay = log  # the run's reference takes the rollout's steps while it retraces them
                return self.end_effector(self.targets)
        return self.plan(reference)

    def plan(self, reference: Reference) -> Driver | None:
        """A joint-space plan from the reference's pose, tracked with the joint-target task."""
        from tenseg_sim.motion.motion_planning import plan_motion  # OMPL only where it is used

        ctl = self.controller
        plans = self.stats.setdefault("plans", [])
        self.progress("motion plan", 0.0, ctl.motion.wall_cap, "s")  # its budgets count work: the cap in seconds
        t, tried = time.perf_counter(), {}
        seed = plan_seed(self.scenario, ctl.name, ctl.motion.seed, len(plans))
        try:
            path = plan_motion(self.scenario, reference.q, ctl.motion, seed, tried, planning_range(ctl, self.scenario))
        except PlanningError as exc:
            plans.append({"error": str(exc), "time_s": time.perf_counter() - t, **tried})
            self.reason = f"the joint-space planner failed: {exc}"
            return None
        finally:
            self.motion_plan_s += time.perf_counter() - t
        plans.append({"time_s": path.time_s, "waypoints": len(path.waypoints), "length": path.length, **path.stats})
        self.stats["drivers"].append("joint_path")
        return JointPathDriver(path.waypoints, self.scenario.robot, joint_step(ctl.step), ctl.loop, ctl.loop.rate)

    def next(self, reference: Reference, finished: Driver) -> Driver | None:
        """After a joint-space plan, the last millimetres to the goal with the end-effector equality."""
        if finished.name != "joint_path":
            return None
        goal = np.asarray(self.scenario.goal, dtype=float)
        line = np.vstack((reference.ee, goal))
        return self.end_effector(planning.resample(line, self.controller.loop.ee_step))

    def recover(self, reference: Reference) -> Driver | None:
        """Plan again from here, while replans are left."""
        done = len(self.stats.get("plans", []))
        if done > self.controller.strategy.replans:
            self.reason = f"stalled after {done} joint-space plans"
            return None
        return self.plan(reference)


def planning_range(ctl: Controller, scenario: Scenario) -> np.ndarray | None:
    """The range of each hinge a joint-space plan keeps: where the authority limit lets it turn at full speed.

    Full speed is the step bound's.

    ``None`` without an ``authority`` limit (the working limit then).
    """
    authority, bound = ctl.step.limit("authority"), ctl.step.limit("step_bound")
    if authority is None:
        return None
    r = scenario.robot
    speed = bound.bound(r.segments, r.a, r.b) / authority.declared.period if bound is not None else np.zeros(r.segments)
    return authority.planning_range(r, speed)


#: Registered strategies by name.
STRATEGIES: dict[str, type[Strategy]] = {s.name: s for s in (Local, Global)}


def strategy_class(name: str) -> type[Strategy]:
    """The registered strategy ``name``.

    Raises:
        ScenarioError: No such strategy (``strategy.name``, listing the registered ones).
    """
    if name not in STRATEGIES:
        raise ScenarioError("strategy.name", f"unknown {name!r}; allowed: {', '.join(sorted(STRATEGIES))}")
    return STRATEGIES[name]


def rollout(scenario: Scenario, controller: Controller, targets: np.ndarray,
            governor: Governor | None = None, log: StepLog | None = None,
            progress: Progress = quiet) -> tuple[bool, str]:
    """Predict the local method: step a fresh reference along the path kinematically, no physics.

    The same step QP, exact check, governor and driver as the run, at full speed (no tracker, so no
    tracking gate). A stall is ``stall_time`` without progress (:class:`~tenseg_sim.control.supervisor.StallWatch`,
    counted in steps); the budget is the run's.

    Args:
        scenario: The task.
        controller: The preset.
        targets: The resampled end-effector path [m].
        governor: The run's governor (its reference's), or ``None`` for none.
        log: Where the steps are logged, for the run to take again (:class:`~tenseg_sim.control.reference.StepLog`;
            not where the solver cannot restore its warm start).
        progress: Told of the steps taken, each step (stage ``"rollout"``).

    Returns:
        ``(reached, outcome)``: whether the reference reached the goal, and how it ended.
    """
    lp = controller.loop
    reference = Reference(scenario, controller.step, make_solver(controller.solver), governor)
    if reference.solver.warm_state() is not None:
        reference.log = log
    driver = EndEffectorDriver(targets, controller.step, lp, lp.rate)
    goal = np.asarray(scenario.goal, dtype=float)
    steps = int(lp.rate * (lp.time_factor * driver.remaining() / lp.speed + lp.time_margin))
    stall = StallWatch(lp.stall_time * lp.rate)  # in steps; any increase of the driver's progress counts
    for k in range(steps):
        progress("rollout", k, steps, "steps")
        dist = float(np.linalg.norm(reference.ee - goal))
        if driver.finished(reference) and lp.within_goal(dist):
            return True, f"reached the goal in {k} steps"
        stall.update(k, driver.progress(), dist)
        if stall.stalled(k):
            return False, f"stalled after {k} steps, {dist:.4f} m from the goal"
        dp, _ = driver.command(reference, 1.0)
        try:
            reference.advance(dp)
        except SolverError as exc:
            return False, f"infeasible step {k}: {exc}"
    return False, f"out of time after {steps} steps"
