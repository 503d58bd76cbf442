"""Success-benchmark cases and categories: :class:`Case`, the :class:`Category` base and all but the corridor.

See :mod:`tenseg_sim.studies.benchmark` for the witnesses and the registry; :mod:`~tenseg_sim.studies.corridor`
holds the corridor category.

Documentation: *Benchmarks* (``docs/benchmarks.md``).
"""

from __future__ import annotations

import abc
import zlib
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from tenseg_sim.config.scenario import Obstacle, Robot, Scenario
from tenseg_sim.robot import body, kinematics
from tenseg_sim.studies.witness import (
    WITNESS_SELF,
    Retry,
    _chord_points,
    _fill,
    _finish,
    _free_pose,
    _place,
    _pose,
    _smooth,
    _Sweep,
    _via,
    draw,
    witness_ok,
)

#: Link shapes ``(a, b)`` [m].
SHAPES = ((0.03, 0.05), (0.025, 0.05), (0.02, 0.04))
#: Draws per case before it is given up as witness-less.
ATTEMPTS = 40


@dataclass(frozen=True)
class Case:
    """One benchmark scenario.

    Attributes:
        category: Name of its category.
        seed: Its seed within the category.
        scenario: The task.
        witness: Joint waypoints from the start to a configuration on the goal, shape (k, n)
            [rad], straight motions between; ``None`` if none could be built.
        facts: What the category measured (corridor width, goal fraction, ...), see the classes.
    """

    category: str
    seed: int
    scenario: Scenario
    witness: np.ndarray | None
    facts: dict = field(default_factory=dict)


# -- categories -------------------------------------------------------------
class Category(abc.ABC):
    """A family of benchmark cases, deterministic in the seed."""

    name: str = ""

    def make(self, seed: int) -> Case:
        """The case of ``seed``: a witnessed one if any of :data:`ATTEMPTS` draws gives one.

        ``facts["attempts"]`` counts the draws made, ``facts["refused_by_validation"]`` those whose
        witness passed its check but whose scenario :class:`~tenseg_sim.config.scenario.Scenario` refused.

        Raises:
            ScenarioError: No draw gave a valid scenario, witnessed or not.
        """
        rng = np.random.default_rng([zlib.crc32(self.name.encode()), seed])
        sc, witness, facts = draw(lambda: self.build(rng, seed), witness_ok, ATTEMPTS, f"{self.name} seed {seed}")
        return Case(self.name, seed, sc, witness, facts)

    @abc.abstractmethod
    def build(self, rng: np.random.Generator, seed: int) -> tuple[Scenario, NDArray, dict]:
        """One draw: the scenario, its witness and the facts; raises ``Retry`` or ScenarioError to draw again."""


def _robot(rng: np.random.Generator, lo: int, hi: int) -> Robot:
    """A robot of ``lo``-``hi`` segments and one of :data:`SHAPES`."""
    a, b = SHAPES[int(rng.integers(len(SHAPES)))]
    return Robot(int(rng.integers(lo, hi + 1)), a, b)


class Clutter(Category):
    """Random clutter: n 4-24, one of :data:`SHAPES`, 2-8 obstacles.

    The witness runs from a smooth start (a total turn up to 2.5 rad and a wave) through 0-2 via
    configurations to a smooth goal pose (end effector at 30-90 % of the reach); about half of the
    obstacles sit on the body of the straight joint motion (so it usually fails), the rest just beside
    the swept body.
    """

    name = "clutter"
    segments = (4, 24)
    obstacles = (2, 8)

    def build(self, rng: np.random.Generator, seed: int) -> tuple[Scenario, NDArray, dict]:
        """See the class docstring."""
        name = f"{self.name}-{seed:03d}"
        robot = _robot(rng, *self.segments)
        q0 = _free_pose(rng, robot, 0.2, 0.95, 2.5)
        qg = _free_pose(rng, robot)
        vias = [_via(rng, robot, q0, qg) for _ in range(int(rng.integers(0, 3)))]
        sweep = _Sweep(_smooth([q0, *vias, qg], robot.a, robot.b), robot)
        if not sweep.self_clear():
            raise Retry("the witness touches itself")
        placed: list[Obstacle] = []
        _fill(rng, sweep, placed, int(rng.integers(self.obstacles[0], self.obstacles[1] + 1)), q0, qg)
        return _finish(name, robot, sweep, placed, {"vias": len(vias)})


class Long(Clutter):
    """Long chains: as :class:`Clutter` with n 30-50 and 6-12 obstacles."""

    name = "long"
    segments = (30, 50)
    obstacles = (6, 12)


class Blocking(Category):
    """The obvious way is blocked: one or two obstacles centred on the straight end-effector segment.

    Start and goal poses are bent arcs (a total turn of 0.8-2.2 rad and a small wave) with the end effector
    at 60-92 % of the reach and, seen from the base, 0.5-1.7 rad apart, so the straight segment between
    their end effectors runs far from the base; the witness curls in between (a via configuration with a
    total turn of 2.5-4 rad, and a half-way one on each side), passing inside the segment, and the
    obstacles are centred on the segment where the swept body leaves room; 1-3 more sit beside the sweep.
    ``facts["blockers"]``: the obstacles on the segment.
    """

    name = "blocking"

    def build(self, rng: np.random.Generator, seed: int) -> tuple[Scenario, NDArray, dict]:
        """See the class docstring."""
        name = f"{self.name}-{seed:03d}"
        robot = _robot(rng, 6, 20)
        a, b, lim = robot.a, robot.b, robot.working_limit
        q0, qg, apart = _extended_pair(rng, robot)
        p0, pg = kinematics.forward(q0, b)[1], kinematics.forward(qg, b)[1]
        turn = rng.choice([-1.0, 1.0]) * rng.uniform(2.5, 4.0)
        curled = _pose(rng, robot, turn, rng.uniform(0.0, 0.2), 0.5 * (q0[0] + qg[0]) - 0.3 * turn)
        curled = np.clip(curled, -0.95 * lim, 0.95 * lim)
        controls = [q0, 0.5 * (q0 + curled), curled, 0.5 * (curled + qg), qg]
        sweep = _Sweep(_smooth(controls, a, b), robot)
        if not sweep.self_clear() or min(body.self_clearance(q, a, b) for q in (q0, qg)) < 0.04:
            raise Retry("the witness touches itself")
        placed: list[Obstacle] = []
        blockers = int(rng.integers(1, 3))
        for _ in range(blockers):
            if not _place(rng, sweep, _chord_points(rng, p0, pg, 64), placed):
                break
        if not placed:
            raise Retry("no room on the straight segment")
        on_chord = len(placed)
        _fill(rng, sweep, placed, int(rng.integers(1, 4)), q0, qg, straight=0.3)
        return _finish(name, robot, sweep, placed, {"blockers": on_chord, "ee_apart": float(apart)})


def _extended_pair(rng: np.random.Generator, robot: Robot) -> tuple[NDArray, NDArray, float]:
    """Two bent arcs (see :class:`Blocking`) and the angle between their end effectors seen from the base [rad]."""
    for _ in range(200):
        h0 = rng.uniform(-0.6, 0.6)
        hg = h0 + rng.choice([-1.0, 1.0]) * rng.uniform(0.6, 1.6)
        q0, qg = (_pose(rng, robot, rng.choice([-1.0, 1.0]) * rng.uniform(0.8, 2.2), rng.uniform(0.0, 0.15), h)
                  for h in (h0, hg))
        p0, pg = kinematics.forward(q0, robot.b)[1], kinematics.forward(qg, robot.b)[1]
        extent = np.array([np.linalg.norm(p0), np.linalg.norm(pg)]) / robot.reach
        apart = abs(np.angle(complex(*pg) / complex(*p0)))
        if 0.6 <= extent.min() and extent.max() <= 0.92 and 0.5 <= apart <= 1.7:
            return q0, qg, float(apart)
    raise Retry("no extended pair of poses")


class Curled(Category):
    """Strongly curled starts: total curl ``sum |q_i| >= 0.7 n q_max``, not self-overlapping, among 2-4 obstacles.

    The start is an S-shape (a square-ish wave of lobes short enough not to close on themselves) or a
    spiral (curvature rising to near the limit towards the tip), n 6-16; the witness unrolls it
    through a half-way configuration to a smooth goal pose. ``facts["curl_fraction"]``:
    ``sum |q_i| / (n q_max)`` of the start; ``facts["shape"]``: ``"s-shape"`` or ``"spiral"``.
    """

    name = "curled"

    def build(self, rng: np.random.Generator, seed: int) -> tuple[Scenario, NDArray, dict]:
        """See the class docstring."""
        name = f"{self.name}-{seed:03d}"
        robot = _robot(rng, 6, 16)
        n, a, b, lim = robot.segments, robot.a, robot.b, robot.working_limit
        shape = "spiral" if rng.random() < 0.4 else "s-shape"
        if shape == "spiral":
            k = np.arange(n) / max(n - 1, 1)
            q0 = rng.choice([-1.0, 1.0]) * lim * (rng.uniform(0.4, 0.65) + rng.uniform(0.3, 0.38) * k ** rng.uniform(
                0.5, 1.5))
        else:
            lobe = rng.uniform(3.0, 5.0) / (0.8 * lim)  # links per lobe: each turns by 3-5 rad, less than a turn
            beta = rng.uniform(2.0, 4.0)
            wave = np.tanh(beta * np.sin(np.pi * np.arange(n) / lobe + rng.uniform(0, np.pi))) / np.tanh(beta)
            q0 = rng.uniform(0.82, 0.95) * lim * wave
        q0 = np.clip(q0, -0.95 * lim, 0.95 * lim)
        fraction = float(np.abs(q0).sum() / (n * lim))
        if fraction < 0.7 or body.self_clearance(q0, a, b) < WITNESS_SELF + 0.012:
            raise Retry("the curl is too weak or closes on itself")
        qg = _free_pose(rng, robot, 0.35, 0.85)
        via = np.clip(0.5 * (q0 + qg) + 0.3 * _pose(rng, robot, 0.0, 0.3, 0.0), -0.95 * lim, 0.95 * lim)
        sweep = _Sweep(_smooth([q0, via, qg], a, b), robot)
        if not sweep.self_clear():
            raise Retry("the witness touches itself")
        placed: list[Obstacle] = []
        _fill(rng, sweep, placed, int(rng.integers(2, 5)), q0, qg)
        return _finish(name, robot, sweep, placed, {"shape": shape, "curl_fraction": fraction})


class FarGoal(Category):
    """Goals at 97-99.5 % of the reach ``2bn`` among 2-6 obstacles, n 6-20.

    The goal pose is a wave ``lambda sin(2 pi f k / n + phi)`` over the joints ``k`` (0.3-1.5 periods) with
    the first joint turned by a random heading (up to 1 rad), ``lambda`` [rad] solved so that the end
    effector lies at the drawn fraction of the reach; the witness runs there from a smooth start through
    a via configuration, and the obstacles crowd the late part of the sweep. ``facts["goal_fraction"]``:
    ``|goal| / 2bn``.
    """

    name = "far-goal"

    def build(self, rng: np.random.Generator, seed: int) -> tuple[Scenario, NDArray, dict]:
        """See the class docstring."""
        name = f"{self.name}-{seed:03d}"
        robot = _robot(rng, 6, 20)
        n, a, b, lim, reach = robot.segments, robot.a, robot.b, robot.working_limit, robot.reach
        want = rng.uniform(0.97, 0.995)
        wave = np.sin(2 * np.pi * rng.uniform(0.3, 1.5) * np.arange(n) / n + rng.uniform(0, 2 * np.pi))
        heading = np.zeros(n)
        heading[0] = rng.uniform(-1.0, 1.0)

        def pose(lam: float) -> NDArray:
            return np.clip(lam * wave + heading, -0.95 * lim, 0.95 * lim)

        def gap(lam: float) -> float:
            return float(np.linalg.norm(kinematics.forward(pose(lam), b)[1]) / reach - want)

        if gap(0.0) <= 0 or gap(0.95 * lim) >= 0:
            raise Retry("the pose family does not span the goal's distance")
        qg = pose(brentq(gap, 0.0, 0.95 * lim, xtol=1e-12))
        q0 = _free_pose(rng, robot, 0.3, 0.9)
        sweep = _Sweep(_smooth([q0, _via(rng, robot, q0, qg), qg], a, b), robot)
        if not sweep.self_clear():
            raise Retry("the witness touches itself")
        placed: list[Obstacle] = []
        _fill(rng, sweep, placed, int(rng.integers(2, 7)), q0, qg, straight=0.3, late=0.6)
        fraction = float(np.linalg.norm(kinematics.forward(qg, b)[1]) / reach)
        return _finish(name, robot, sweep, placed, {"goal_fraction": fraction})


