"""What the reference follows: an end-effector path (the paper's method) or a joint-space path (a plan).

A driver turns the reference's pose into the targets of its next step -- a desired end-effector
displacement, or a joint target -- and says how far along it is. The loop
(:mod:`tenseg_sim.sim.simulation`) and the rollout of the global strategy
(:mod:`tenseg_sim.motion.strategy`) advance the reference with the driver's :attr:`Driver.step`.

Documentation: *The closed loop* (``docs/closed-loop.md``).
"""

from __future__ import annotations

import abc
import math

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.scenario import Robot
from tenseg_sim.config.settings import LoopSettings
from tenseg_sim.control.reference import Reference
from tenseg_sim.redundancy import Step
from tenseg_sim.redundancy.tasks import JointTarget, MinimumMotion
from tenseg_sim.robot import body


class Driver(abc.ABC):
    """Targets for the reference's steps.

    Attributes:
        name: What it follows (``end_effector`` or ``joint_path``).
        step: The step QP its targets are for.
    """

    name: str = ""
    step: Step
    speed: float = 0.0

    def stop(self) -> None:
        """The reference stood still: speed up from rest again."""
        self.speed = 0.0

    @abc.abstractmethod
    def command(self, reference: Reference, scale: float) -> tuple[NDArray, NDArray | None]:
        """``(dp [m], q_target [rad] or None)`` for the next step; ``scale`` in [0, 1] slows it down."""

    @abc.abstractmethod
    def progress(self) -> float:
        """How far along the driver is (grows while it advances) [m]."""

    @abc.abstractmethod
    def finished(self, reference: Reference) -> bool:
        """Whether the reference has arrived at the end."""

    @abc.abstractmethod
    def remaining(self) -> float:
        """Length of what is left to follow [m] (for the time budget)."""


class EndEffectorDriver(Driver):
    """The end effector along a path: towards the point ``lookahead`` ahead, at a ramped, braked speed.

    Args:
        targets: The resampled path, shape (k, 2) [m].
        step: The step QP (with the end-effector equality).
        loop: Speed, acceleration, lookahead.
        rate: Control rate [Hz].
    """

    name = "end_effector"

    def __init__(self, targets: NDArray, step: Step, loop: LoopSettings, rate: float) -> None:
        self.targets, self.step, self.loop, self.h = targets, step, loop, 1.0 / rate
        seg = np.linalg.norm(np.diff(targets, axis=0), axis=1)
        self.left = np.concatenate((np.cumsum(seg[::-1])[::-1], [0.0]))  # path left after each target [m]
        self.idx = 0
        self.speed = 0.0

    def command(self, reference: Reference, scale: float) -> tuple[NDArray, None]:
        """The end effector's next displacement along the path [m]."""
        lp, ee = self.loop, reference.ee
        while self.idx < len(self.targets) - 1 and _length(self.targets[self.idx] - ee) < lp.lookahead:
            self.idx += 1
        dp = self.targets[self.idx] - ee
        norm = _length(dp)
        wanted = min(lp.speed * scale, math.sqrt(2.0 * lp.accel * (self.left[self.idx] + norm)))
        self.speed = min(wanted, self.speed + lp.accel * self.h)
        step = self.speed * self.h
        return (dp * (step / norm) if norm > step else dp), None

    def progress(self) -> float:
        """Path length passed [m]."""
        return float(self.left[0] - self.left[self.idx])

    def finished(self, reference: Reference) -> bool:
        """The last target reached within 0.1 mm."""
        last = self.idx == len(self.targets) - 1
        return last and _length(reference.ee - self.targets[-1]) < 1e-4

    def remaining(self) -> float:
        """Path length left [m]."""
        return float(self.left[self.idx])


def _length(v: NDArray) -> float:
    """``|v|`` [m] of a vector: ``np.linalg.norm(v)`` to the last bit (its ``sqrt(v . v)``), without its overhead."""
    return math.sqrt(v @ v)


def joint_step(step: Step) -> Step:
    """The step of a joint-space path: a joint target instead of the end-effector equality, the same limits."""
    return Step((MinimumMotion(0.01), JointTarget(1.0)), step.limits)


def _fine_samples(waypoints: NDArray, robot: Robot, spacing: float) -> NDArray:
    """The waypoints with samples in between, no body point moving more than ``spacing`` [m] (by the bound)."""
    bound = np.abs(np.diff(waypoints, axis=0)) @ body.levers(robot.segments, robot.a, robot.b)
    parts = [waypoints[:1]]
    for k, d in enumerate(bound):
        m = max(1, int(np.ceil(d / spacing)))
        t = np.arange(1, m + 1)[:, None] / m
        parts.append(waypoints[k] + t * (waypoints[k + 1] - waypoints[k]))
    return np.vstack(parts)


class JointPathDriver(Driver):
    """The whole body along a joint-space path, measured by the largest travel of a body point.

    Each straight motion is sampled so finely that its conservative bound (``sum |dq_s| R_s``,
    :func:`~tenseg_sim.robot.body.levers`) moves no point more than ``ee_step`` between samples; the
    travel is the sum of the exact largest body-point displacements between samples
    (:func:`~tenseg_sim.robot.body.displacements`), and the path is resampled every ``ee_step`` of it.
    (The bound alone overstates the travel of a long chain many times over, and so made its
    motion that much slower than ``speed``.) The target moves along the path, interpolated
    between the samples, at a ramped, braked speed ``speed`` [m/s] of the fastest body point, but
    not while the reference is ``lookahead`` or more behind it, so the reference, whose rows may
    hold it back, is never left behind. (A target jumping from sample to sample made the
    reference's increment pulse every few steps, which the hinges of a long chain cannot follow.)

    Args:
        waypoints: Configurations, shape (k, n) [rad], straight motions in between.
        robot: For the travel of the body points.
        step: The step QP (:func:`joint_step`).
        loop: Speed, acceleration, lookahead, spacing.
        rate: Control rate [Hz].
    """

    name = "joint_path"

    def __init__(self, waypoints: NDArray, robot: Robot, step: Step, loop: LoopSettings, rate: float) -> None:
        self.step, self.loop, self.h, self.robot = step, loop, 1.0 / rate, robot
        fine = _fine_samples(waypoints, robot, loop.ee_step)
        moved = [body.displacements(p, q, robot.a, robot.b).max() for p, q in zip(fine[:-1], fine[1:], strict=True)]
        at = np.concatenate(([0.0], np.cumsum(moved)))
        s = np.append(np.arange(0.0, at[-1], loop.ee_step), at[-1])
        self.targets = np.column_stack([np.interp(s, at, fine[:, j]) for j in range(fine.shape[1])])
        self.s = s
        self.at = 0.0  # travel of the target along the path [m]
        self.speed = 0.0

    def target(self) -> NDArray:
        """The configuration at the target's travel, interpolated between the samples [rad]."""
        k = int(min(np.searchsorted(self.s, self.at, side="right"), len(self.s) - 1))
        if k == 0 or self.at >= self.s[-1]:
            return self.targets[k]
        t = (self.at - self.s[k - 1]) / (self.s[k] - self.s[k - 1])
        return self.targets[k - 1] + t * (self.targets[k] - self.targets[k - 1])

    def command(self, reference: Reference, scale: float) -> tuple[NDArray, NDArray]:
        """A joint target ahead on the path [rad] (no end-effector displacement)."""
        lp, r = self.loop, self.robot
        behind = body.displacements(reference.q, self.target(), r.a, r.b).max()
        wanted = min(lp.speed * scale, np.sqrt(2.0 * lp.accel * (self.s[-1] - self.at)))
        self.speed = min(wanted, self.speed + lp.accel * self.h)
        if behind < lp.lookahead:
            self.at = min(self.at + self.speed * self.h, float(self.s[-1]))
        return np.zeros(2), self.target()

    def progress(self) -> float:
        """Travel passed [m]."""
        return self.at

    def finished(self, reference: Reference) -> bool:
        """The last configuration reached within 0.5 mm (largest body-point distance)."""
        r = self.robot
        return self.at >= self.s[-1] and body.displacements(reference.q, self.targets[-1], r.a, r.b).max() < 5e-4

    def remaining(self) -> float:
        """Travel left [m]."""
        return float(self.s[-1] - self.at)
