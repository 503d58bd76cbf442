"""Spatial success-benchmark categories: ``clutter``, ``blocking``, ``tube``, ``curled``, ``long``.

The 3D counterparts of :mod:`tenseg_sim.studies.categories`: each :class:`SpatialCategory` makes a
:class:`SpatialCase` from a seed, a valid :class:`~tenseg_sim.config.spatial_scenario.SpatialScenario`
(``check_reachable`` passed) with a feasibility witness drawn first and checked with exact 3D
geometry (:func:`~tenseg_sim.studies.spatial_witness.spatial_witness_ok`); obstacles are placed
around the witness's swept body. A case whose draws all fail their check keeps its last valid
scenario without a witness: it is refusal-only. The tube category is :mod:`~tenseg_sim.studies.spatial_tube`,
the registry :mod:`~tenseg_sim.studies.spatial_benchmark`.

Documentation: *Benchmarks* (``docs/benchmarks.md``, *Spatial*).
"""

from __future__ import annotations

import abc
import zlib
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.spatial_scenario import SpatialRobot, SpatialScenario
from tenseg_sim.robot import spatial_kinematics
from tenseg_sim.studies.categories import SHAPES
from tenseg_sim.studies.spatial_witness import (
    _fill,
    _finish,
    _free_pose,
    _place,
    _pose,
    _self_gap,
    _Sweep3,
    _via,
    spatial_witness_ok,
)
from tenseg_sim.studies.witness import Retry, draw

#: Draws per case before it is given up as witness-less (by default).
ATTEMPTS = 30


@dataclass(frozen=True)
class SpatialCase:
    """One spatial benchmark scenario.

    Attributes:
        category: Name of its category.
        seed: Its seed within the category.
        scenario: The task.
        witness: Joint waypoints from the start to a configuration on the goal, shape (k, n) [rad],
            straight motions between; ``None`` if none could be built (refusal-only).
        facts: What the category measured (see the classes).
    """

    category: str
    seed: int
    scenario: SpatialScenario
    witness: np.ndarray | None
    facts: dict = field(default_factory=dict)


class SpatialCategory(abc.ABC):
    """A family of spatial benchmark cases, deterministic in the seed."""

    name: str = ""
    #: Draws per case before it is given up as witness-less.
    attempts: int = ATTEMPTS

    def make(self, seed: int) -> SpatialCase:
        """The case of ``seed``: a witnessed one if any of :attr:`attempts` draws gives one.

        ``facts["attempts"]`` counts the draws made, ``facts["refused_by_validation"]`` those the
        scenario's validation or ``check_reachable`` refused.

        Raises:
            ScenarioError: No draw gave a valid scenario, witnessed or not.
        """
        rng = np.random.default_rng([zlib.crc32(f"spatial-{self.name}".encode()), seed])
        sc, witness, facts = draw(lambda: self.build(rng, seed), spatial_witness_ok, self.attempts,
                                  f"spatial {self.name} seed {seed}")
        return SpatialCase(self.name, seed, sc, witness, facts)

    @abc.abstractmethod
    def build(self, rng: np.random.Generator, seed: int) -> tuple[SpatialScenario, NDArray, dict]:
        """One draw: the scenario, its witness and the facts; raises ``Retry`` or ScenarioError to draw again."""


def _robot(rng: np.random.Generator, lo: int, hi: int) -> SpatialRobot:
    """A spatial robot of ``lo``-``hi`` modules and one of the planar benchmark's link shapes."""
    a, b = SHAPES[int(rng.integers(len(SHAPES)))]
    return SpatialRobot(int(rng.integers(lo, hi + 1)), a, b)


class Clutter(SpatialCategory):
    """Spheres and capsules (30 %) around the way: n 6-24, 6-12 obstacles.

    The witness runs from a smooth 3D start (yaw and pitch turns up to 2.5 rad each and a wave)
    through 0-2 via configurations to a smooth goal pose (end effector at 30-90 % of the reach); half
    of the obstacles sit on the body of the straight joint motion (so it usually fails), the rest
    just beside the swept body, each as large as the sweep leaves room for (2-8 cm).
    """

    name = "clutter"
    segments = (6, 24)
    obstacles = (6, 12)

    def build(self, rng: np.random.Generator, seed: int) -> tuple[SpatialScenario, NDArray, dict]:
        """See the class docstring."""
        robot = _robot(rng, *self.segments)
        q0 = _free_pose(rng, robot, 0.2, 0.95)
        qg = _free_pose(rng, robot)
        vias = [_via(rng, robot, q0, qg) for _ in range(int(rng.integers(0, 3)))]
        sweep = _Sweep3(np.array([q0, *vias, qg]), robot)
        if not sweep.self_clear():
            raise Retry("the witness touches itself")
        placed: list = []
        _fill(rng, sweep, placed, int(rng.integers(self.obstacles[0], self.obstacles[1] + 1)), q0, qg)
        return _finish(f"{self.name}-{seed:03d}", sweep, placed, {"vias": len(vias)})


class Long(Clutter):
    """Long chains: as :class:`Clutter` with n 30-50 and 8-14 obstacles."""

    name = "long"
    segments = (30, 50)
    obstacles = (8, 14)


class Blocking(SpatialCategory):
    """The straight way from the start's end effector to the goal is blocked by 1-2 obstacles on it.

    Start and goal poses are extended (end effector at 55-90 % of the reach) and, seen from the base,
    0.5-1.6 rad apart; the witness passes a via configuration lifted out of their plane (the pitch
    hinges turned by 1.2-2.4 rad up or down in all), so the straight end-effector segment between
    them is left free for the blockers, spheres on its middle 60 % as large as the sweep leaves room
    for (2-10 cm); 1-3 more obstacles sit beside the sweep. ``facts["blockers"]``: the obstacles on
    the segment.
    """

    name = "blocking"

    def build(self, rng: np.random.Generator, seed: int) -> tuple[SpatialScenario, NDArray, dict]:
        """See the class docstring."""
        robot = _robot(rng, 6, 20)
        lim = robot.working_limit
        q0, qg, apart = _extended_pair(rng, robot)
        p0, pg = (spatial_kinematics.forward(q, robot.b)[1] for q in (q0, qg))
        lift = _pose(rng, robot, 0.0, rng.choice([-1.0, 1.0]) * rng.uniform(1.2, 2.4), rng.uniform(0.0, 0.15))
        via = np.clip(0.5 * (q0 + qg) + lift, -0.95 * lim, 0.95 * lim)
        sweep = _Sweep3(np.array([q0, 0.5 * (q0 + via), via, 0.5 * (via + qg), qg]), robot)
        if not sweep.self_clear():
            raise Retry("the witness touches itself")
        placed: list = []
        for _ in range(int(rng.integers(1, 3))):
            chord = p0 + rng.uniform(0.2, 0.8, 48)[:, None] * (pg - p0)
            if not _place(rng, sweep, chord, placed, capsule=0.0, radius=(0.03, 0.1)):
                break
        if not placed:
            raise Retry("no room on the straight segment")
        blockers = len(placed)
        _fill(rng, sweep, placed, int(rng.integers(1, 4)), q0, qg, straight=0.0)
        return _finish(f"{self.name}-{seed:03d}", sweep, placed, {"blockers": blockers, "ee_apart": apart})


def _extended_pair(rng: np.random.Generator, robot: SpatialRobot) -> tuple[NDArray, NDArray, float]:
    """Two extended smooth poses (see :class:`Blocking`) and the angle between their end effectors [rad]."""
    for _ in range(200):
        h0 = rng.uniform(-0.6, 0.6)
        hg = h0 + rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 1.6)
        q0, qg = (_pose(rng, robot, rng.uniform(-1.5, 1.5), rng.uniform(-0.8, 0.8), rng.uniform(0.0, 0.12),
                        (h, rng.uniform(-0.3, 0.3))) for h in (h0, hg))
        p0, pg = (spatial_kinematics.forward(q, robot.b)[1] for q in (q0, qg))
        extent = np.array([np.linalg.norm(p0), np.linalg.norm(pg)]) / robot.reach
        apart = float(np.arccos(np.clip(p0 @ pg / (np.linalg.norm(p0) * np.linalg.norm(pg)), -1.0, 1.0)))
        if 0.55 <= extent.min() and extent.max() <= 0.9 and 0.5 <= apart <= 1.6 and min(
                _self_gap(q0, robot), _self_gap(qg, robot)) > 0.04:
            return q0, qg, apart
    raise Retry("no extended pair of poses")


class Curled(SpatialCategory):
    """Strongly curled starts in yaw and pitch: ``sum |q_i| >= 0.7 n q_max``, not self-overlapping, n 6-16.

    The start is a 3D S-shape (yaw and pitch hinges each a square-ish wave of lobes short enough not
    to close on themselves) or a coil (yaw and pitch curvature both rising towards the limit along
    the chain); the witness unrolls it through a half-way configuration to a smooth goal pose
    elsewhere, among 3-6 obstacles. ``facts["curl_fraction"]``: ``sum |q_i| / (n q_max)`` of the
    start; ``facts["shape"]``: ``"s-shape"`` or ``"coil"``.
    """

    name = "curled"

    def build(self, rng: np.random.Generator, seed: int) -> tuple[SpatialScenario, NDArray, dict]:
        """See the class docstring."""
        robot = _robot(rng, 6, 16)
        n, lim = robot.segments, robot.working_limit
        shape = "coil" if rng.random() < 0.4 else "s-shape"
        k = np.arange(n)
        if shape == "coil":
            rise = (k / max(n - 1, 1)) ** rng.uniform(0.5, 1.5)
            sign = np.where(k % 2, *rng.choice([-1.0, 1.0], 2))
            q0 = sign * lim * (rng.uniform(0.5, 0.7) + rng.uniform(0.2, 0.3) * rise)
        else:
            lobe = rng.uniform(3.0, 5.0) / (0.8 * lim)  # hinges per lobe of one kind: 3-5 rad each
            beta = rng.uniform(2.0, 4.0)
            phase = np.where(k % 2, *rng.uniform(0.0, np.pi, 2))
            q0 = rng.uniform(0.82, 0.95) * lim * np.tanh(beta * np.sin(np.pi * (k // 2) / lobe + phase)) / np.tanh(beta)
        q0 = np.clip(q0, -0.95 * lim, 0.95 * lim)
        fraction = float(np.abs(q0).sum() / (n * lim))
        if fraction < 0.7 or _self_gap(q0, robot) < 0.03:
            raise Retry("the curl is too weak or closes on itself")
        qg = _free_pose(rng, robot, 0.35, 0.85)
        via = np.clip(0.5 * (q0 + qg) + 0.3 * _pose(rng, robot, 0.0, 0.0, 0.3), -0.95 * lim, 0.95 * lim)
        sweep = _Sweep3(np.array([q0, via, qg]), robot)
        if not sweep.self_clear():
            raise Retry("the witness touches itself")
        placed: list = []
        _fill(rng, sweep, placed, int(rng.integers(3, 7)), q0, qg)
        return _finish(f"{self.name}-{seed:03d}", sweep, placed, {"shape": shape, "curl_fraction": fraction})


__all__ = ["ATTEMPTS", "Blocking", "Clutter", "Curled", "Long", "SpatialCase", "SpatialCategory"]
