"""What the spatial reference follows: the end-effector path (the paper's method) or a joint-space plan.

Both drivers give the targets of the reference's next step and move their own target along what
they follow only while the reference keeps up (within ``loop.lookahead``), so the rows may hold the
reference back without the target running away; the loop (:mod:`tenseg_sim.sim.spatial_simulation`)
reads their :meth:`~SpatialDriver.progress` to tell a stall. The spatial counterparts of the planar
:mod:`tenseg_sim.control.drivers`.

Documentation: *The spatial manipulator* (``docs/spatial.md``, *The closed loop*).
"""

from __future__ import annotations

import abc

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.settings import LoopSettings
from tenseg_sim.redundancy.spatial_step import SpatialStep
from tenseg_sim.redundancy.tasks import JointTarget, MinimumMotion
from tenseg_sim.robot import spatial_body, spatial_kinematics


def resample(points: NDArray, spacing: float) -> NDArray:
    """Points along the polyline ``points`` (k, d) at most ``spacing`` apart (in its own norm), its vertices kept."""
    out = [points[:1]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        parts = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        out.append(a + np.outer(np.arange(1, parts + 1) / parts, b - a))
    return np.vstack(out)


class SpatialDriver(abc.ABC):
    """Targets for the spatial reference's steps along a sampled path (``targets``, arc lengths ``arc``).

    Attributes:
        name: What it follows (``end_effector`` or ``joint_path``).
        step: The step QP its targets are for.
        s: The target's arc length along the path.
    """

    name: str = ""

    def __init__(self, step: SpatialStep, targets: NDArray, arc: NDArray, loop: LoopSettings, rate: float) -> None:
        self.step, self.targets, self.arc, self.loop, self.h = step, targets, arc, loop, 1.0 / rate
        self.s = 0.0

    def target(self, s: float) -> NDArray:
        """The path point at arc length ``s``, interpolated between the samples."""
        return np.array([np.interp(s, self.arc, self.targets[:, k]) for k in range(self.targets.shape[1])])

    def ahead(self, scale: float = 1.0) -> float:
        """The arc length the target would reach this step at ``scale`` times ``loop.speed``."""
        return min(float(self.arc[-1]), self.s + scale * self.loop.speed * self.h)

    @abc.abstractmethod
    def command(self, q: NDArray, b: float, scale: float) -> tuple[NDArray, NDArray | None]:
        """``(dp [m], q_target [rad] or None)`` of the next step of the reference at ``q`` (link height ``b``).

        ``scale`` (0 to 1) slows the target down (:mod:`tenseg_sim.control.spatial_gate`).
        """

    @abc.abstractmethod
    def behind(self, q: NDArray, s: float) -> float:
        """How far the reference at ``q`` is from the target at ``s`` [m]."""

    def advance(self, q: NDArray, scale: float) -> None:
        """Move the target on, at ``scale`` of the speed, if the reference at ``q`` is within ``lookahead`` of it."""
        s = self.ahead(scale)
        if self.behind(q, s) <= self.loop.lookahead:
            self.s = s

    @property
    def progress(self) -> float:
        """How far along the target is [m]."""
        return self.s

    @property
    def length(self) -> float:
        """Length of the whole path [m]."""
        return float(self.arc[-1])

    def at_end(self) -> bool:
        """Whether the target has reached the end of the path."""
        return self.s >= self.arc[-1]


class EndEffectorDriver(SpatialDriver):
    """The end effector along the planned path, resampled every ``ee_step``, at ``speed``."""

    name = "end_effector"

    def __init__(self, step: SpatialStep, points: NDArray, loop: LoopSettings, rate: float) -> None:
        targets = resample(np.asarray(points, dtype=float), loop.ee_step)
        arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(targets, axis=0), axis=1))))
        super().__init__(step, targets, arc, loop, rate)
        self.b = 0.0

    def command(self, q: NDArray, b: float, scale: float) -> tuple[NDArray, None]:
        """The displacement from the reference's end effector to the target ahead [m]."""
        self.b = b
        return self.target(self.ahead(scale)) - spatial_kinematics.forward(q, b)[1], None

    def behind(self, q: NDArray, s: float) -> float:
        """The reference end effector's distance from the path point at ``s`` [m]."""
        return float(np.linalg.norm(self.target(s) - spatial_kinematics.forward(q, self.b)[1]))


def joint_step(step: SpatialStep) -> SpatialStep:
    """The step of a joint-space path: a joint target instead of the end-effector equality, the same limits."""
    return SpatialStep((MinimumMotion(0.01), JointTarget(1.0)), step.limits)


class JointPathDriver(SpatialDriver):
    """The whole body along a joint-space plan, measured by the largest travel of a triangle vertex.

    The plan's straight motions are sampled every ``ee_step`` of ``|dq|`` times the chain's length
    ``2bn`` (a scale of how far a body point moves), the travel between samples is the exact
    largest distance of a triangle vertex, and the target moves along it at ``speed``.

    Args:
        step: The step of the plan (:func:`joint_step`).
        waypoints: Configurations, shape (k, n) [rad].
        a: Half base width [m].
        b: Triangle height [m].
        loop: Speed, lookahead, spacing.
        rate: Control rate [Hz].
    """

    name = "joint_path"

    def __init__(self, step: SpatialStep, waypoints: NDArray, a: float, b: float, loop: LoopSettings,
                 rate: float) -> None:
        waypoints = np.asarray(waypoints, dtype=float)
        reach = 2.0 * b * waypoints.shape[1]
        fine = resample(waypoints * reach, loop.ee_step) / reach  # joint motion |dq| * reach bounds the travel
        moved = [self._travel(p, q, a, b) for p, q in zip(fine[:-1], fine[1:], strict=True)]
        super().__init__(step, fine, np.concatenate(([0.0], np.cumsum(moved))), loop, rate)
        self.a, self.b = a, b

    @staticmethod
    def _travel(p: NDArray, q: NDArray, a: float, b: float) -> float:
        """The largest distance a triangle vertex is apart between the configurations ``p`` and ``q`` [m]."""
        return float(np.linalg.norm(spatial_body.triangles(q, a, b) - spatial_body.triangles(p, a, b), axis=2).max())

    def command(self, q: NDArray, b: float, scale: float) -> tuple[NDArray, NDArray]:
        """No end-effector displacement; the configuration ahead on the plan [rad]."""
        return np.zeros(3), self.target(self.ahead(scale))

    def behind(self, q: NDArray, s: float) -> float:
        """The largest vertex distance of the reference from the plan's configuration at ``s`` [m]."""
        return self._travel(q, self.target(s), self.a, self.b)
