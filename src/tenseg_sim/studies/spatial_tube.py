"""Spatial success-benchmark tube category: a curved tube of overlapping spheres, its centreline and the witness.

The inspection task of snake arms: the distal body enters a curved tube and the goal lies inside it.
The witness is tip-following in 3D (the body slides along behind its tip, the joints on the
centreline); see :class:`Tube`.

Documentation: *Benchmarks* (``docs/benchmarks.md``, *Spatial*).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.spatial_scenario import SpatialRobot, SpatialScenario, Sphere
from tenseg_sim.motion.spatial_tip_following import behind, slide
from tenseg_sim.robot import spatial_kinematics
from tenseg_sim.robot.segment import THICKNESS
from tenseg_sim.studies.spatial_categories import SpatialCategory, _robot
from tenseg_sim.studies.spatial_witness import WITNESS_MARGIN, _finish, _pose, _shorten, _Sweep3
from tenseg_sim.studies.witness import Retry

#: Modules at the tip kept straight in the entry configuration, on the tube's lead-in.
HELD = 4
#: Tip-following step along the centreline [m].
TIP_STEP = 0.005
#: Sampling step of the tube's swept body [m].
SWEEP_STEP = 0.002
#: Integration step of the centreline [m].
_DS = 0.001


def cover_radius(robot: SpatialRobot) -> float:
    """Radius of the sphere about a hinge that covers its links' triangles, ``sqrt(a^2+b^2) + THICKNESS/2`` [m].

    A chain covered by such spheres passes only a tube whose inner radius exceeds this.
    """
    return float(robot.planar.body_radius + 0.5 * THICKNESS)


class _Centreline:
    """A lead-in line along ``direction`` to ``entrance`` (arclength ``s < 0``), then a curve with torsion.

    The curve's curvature rises linearly from 0 to ``1 / rho`` over the first ``ramp`` [m], its
    normal turns about the tangent at ``torsion`` [rad/m]; positions ``at(s)`` and frames
    ``frame(s)`` (tangent, normal, binormal) are interpolated from a 1 mm integration.
    """

    def __init__(self, entrance: NDArray, direction: NDArray, normal: NDArray, rho: float, torsion: float,
                 length: float, ramp: float) -> None:
        self.entrance, self.direction = entrance, direction
        k = int(np.ceil(length / _DS)) + 1
        self.s = np.arange(k) * _DS
        self.p, self.t, self.n = np.empty((k, 3)), np.empty((k, 3)), np.empty((k, 3))
        p, t, nrm = entrance.copy(), direction.copy(), normal.copy()
        for i, s in enumerate(self.s):
            self.p[i], self.t[i], self.n[i] = p, t, nrm
            kappa = min(1.0, s / ramp) / rho
            p = p + _DS * t
            t, nrm = _turn(t, nrm, kappa * _DS, torsion * _DS)

    def at(self, s: float) -> NDArray:
        """The point at arclength ``s`` (negative: on the lead-in) [m]."""
        if s <= 0.0:
            return self.entrance + s * self.direction
        i = min(int(s / _DS), len(self.s) - 2)
        f = (s - self.s[i]) / _DS
        return (1 - f) * self.p[i] + f * self.p[i + 1]

    def frame(self, s: float) -> tuple[NDArray, NDArray, NDArray]:
        """Tangent, normal and binormal at arclength ``s >= 0``."""
        i = min(int(round(s / _DS)), len(self.s) - 1)
        t, n = self.t[i], self.n[i]
        return t, n, np.cross(t, n)


def _turn(t: NDArray, n: NDArray, bend: float, twist: float) -> tuple[NDArray, NDArray]:
    """The frame turned by ``bend`` towards the normal and the normal by ``twist`` about the tangent [rad]."""
    t2 = np.cos(bend) * t + np.sin(bend) * n
    n2 = -np.sin(bend) * t + np.cos(bend) * n
    b2 = np.cross(t2, n2)
    n3 = np.cos(twist) * n2 + np.sin(twist) * b2
    return t2 / np.linalg.norm(t2), n3 / np.linalg.norm(n3)


def _entry(rng: np.random.Generator, robot: SpatialRobot) -> NDArray:
    """A smooth pose within 0.6 of the working limit, its last :data:`HELD` modules straight.

    Its end effector lies at 40-75 % of the reach.
    """
    for _ in range(200):
        q = _pose(rng, robot, *rng.uniform(-3.0, 3.0, 2), rng.uniform(0.0, 0.2), tuple(rng.uniform(-0.8, 0.8, 2)))
        q = np.clip(q, -0.6 * robot.working_limit, 0.6 * robot.working_limit)  # room to push the tip in
        q[robot.segments - HELD:] = 0.0
        d = np.linalg.norm(spatial_kinematics.forward(q, robot.b)[1])
        if 0.4 * robot.reach <= d <= 0.75 * robot.reach:
            return q
    raise Retry("no entry pose")


def _tip_follow(robot: SpatialRobot, curve: _Centreline, q_entry: NDArray, depth: float, tolerance: float
                ) -> NDArray:
    """Configurations sliding the distal body along the centreline from the entrance to ``depth`` [rad].

    The motion layer's tip-following core per tip step (:func:`~tenseg_sim.motion.spatial_tip_following.slide`,
    warm-started): the end effector on the centreline at the tip's arclength, the joints behind it at
    ``b, 3b, 5b, ...`` back along it as far as the lead-in reaches (:data:`HELD` modules back from
    the entrance), a small pull to the previous pose. One hinge per joint cannot keep every joint on
    a curve with torsion, so they stray a little.

    Raises:
        Retry: A held joint strays more than ``tolerance`` [m] from its place on the centreline.
    """
    n, b, lim = robot.segments, robot.b, 0.95 * robot.working_limit
    states, q = [q_entry], q_entry.copy()
    for s_tip in np.arange(TIP_STEP, depth + 1e-9, TIP_STEP):
        tip, rows, targets = behind(curve.at, s_tip, -(2 * HELD - 1) * b, n, b)
        q = slide(q, tip, rows, targets, b, lim)
        joints, _ = spatial_kinematics.forward(q, b)
        if np.linalg.norm(joints[rows] - targets, axis=1).max() > tolerance:
            raise Retry("the body cannot follow the centreline")
        states.append(q)
    return np.array(states)


class Tube(SpatialCategory):
    """A curved tube of overlapping spheres the distal body must enter, the goal inside it, n 10-18.

    The entry configuration is a smooth pose with its last :data:`HELD` modules straight; their line
    is the tube's lead-in and the end effector its entrance. From there the centreline curves (radius
    ``rho`` 0.35-0.8 m, 0.6-1.2 m for the narrow ones, reached over the first link length, with a
    torsion of up to 2 rad/m, 1 rad/m for the narrow ones) for the goal's depth (2.5-4 link lengths
    ``2b``) and 0.6-1 link length more. The wall: rings of spheres (radius 35-50 mm, as many per ring
    as make neighbours overlap, alternate rings turned by half a step) every 1.5 sphere radii along
    the centreline, their inner surfaces ``inner_radius`` from it; a larger sphere closes the end.
    Wall spheres the swept body comes closer to than the witness needs are dropped within one link
    length of the entrance (where the proximal body swings), a draw that would drop one further in
    is drawn again. The witness: the start (the entry configuration bent by a random smooth pose),
    the entry configuration, then tip-following (:func:`_tip_follow`) to the goal, shortened by
    checked shortcuts. Seeds ``3k`` and ``3k + 1`` are wide (``inner_radius`` 1.1-1.5 x
    :func:`cover_radius`), seeds ``3k + 2`` narrow (below :func:`cover_radius`: a chain of spheres
    covering the links does not fit, exact geometry does). ``facts``: ``inner_radius``,
    ``passage_radius`` (the smallest distance to a wall sphere's surface from the centreline between
    one link length in and where the last hinge ends, ``b`` short of the goal: the way every hinge
    of the distal body passes), ``cover_radius``, ``narrow``, ``rho``, ``wall_spheres``.
    """

    name = "tube"
    attempts = 150  # the narrow tubes' following often strays too far

    def build(self, rng: np.random.Generator, seed: int) -> tuple[SpatialScenario, NDArray, dict]:
        """See the class docstring."""
        robot = _robot(rng, 10, 18)
        a, b, lim = robot.a, robot.b, robot.working_limit
        narrow = seed % 3 == 2
        rho = rng.uniform(0.6, 1.2) if narrow else rng.uniform(0.35, 0.8)
        cover = cover_radius(robot)
        body = a + 0.5 * THICKNESS + WITNESS_MARGIN + SWEEP_STEP + 0.001 + b * b / (2 * rho)  # the body's need [m]
        inner = rng.uniform(body + 0.003, 0.98 * cover) if narrow else cover * rng.uniform(1.1, 1.5)
        torsion = rng.uniform(-1.0, 1.0) if narrow else rng.uniform(-2.0, 2.0)
        depth, tail = rng.uniform(2.5, 4.0) * 2 * b, rng.uniform(0.6, 1.0) * 2 * b
        q_entry = _entry(rng, robot)
        _, rot, entrance, _, _ = spatial_kinematics.kernel(q_entry, float(b))
        direction = rot[-1][:, 0]
        normal = np.cross(direction, rng.normal(size=3))
        curve = _Centreline(entrance, direction, normal / np.linalg.norm(normal), rho, torsion, depth + tail, 2 * b)
        states = _tip_follow(robot, curve, q_entry, depth, max(0.003, inner - body))
        bend = _pose(rng, robot, *rng.uniform(-0.8, 0.8, 2), rng.uniform(0.05, 0.2), tuple(rng.uniform(-0.3, 0.3, 2)))
        q0 = np.clip(q_entry + rng.uniform(0.3, 1.0) * bend, -0.95 * lim, 0.95 * lim)
        sweep = _Sweep3(np.vstack(([q0], states)), robot, SWEEP_STEP)
        if not sweep.self_clear():
            raise Retry("the witness touches itself")
        walls = _walls(rng, curve, inner, depth + tail, 2 * b, sweep)
        sc, _, facts = _finish(f"{self.name}-{seed:03d}", sweep, walls, {
            "inner_radius": inner, "passage_radius": _passage(curve, walls[:-1], 2 * b, depth - b),
            "cover_radius": cover, "narrow": narrow, "rho": rho, "wall_spheres": len(walls)})
        witness = _shorten(sc, sweep.controls)
        return sc, witness, {**facts, "witness_waypoints": len(witness)}


def _passage(curve: _Centreline, walls: list[Sphere], start: float, end: float) -> float:
    """Narrowest passage: the smallest distance from the centreline between ``start`` and ``end`` to a wall [m]."""
    line = curve.p[(curve.s >= start) & (curve.s <= end)]
    centres = np.array([w.center for w in walls])
    radii = np.array([w.radius for w in walls])
    return float((np.linalg.norm(line[:, None] - centres[None], axis=2) - radii[None]).min())


def _walls(rng: np.random.Generator, curve: _Centreline, inner: float, length: float, entry: float,
           sweep: _Sweep3) -> list[Sphere]:
    """The tube's wall spheres and end cap (see :class:`Tube`).

    Raises:
        Retry: The swept body comes too close to a wall sphere deeper than ``entry`` [m] into the tube.
    """
    r_wall = rng.uniform(0.035, 0.05)
    ring = inner + r_wall
    count = int(np.ceil(np.pi / np.arcsin(r_wall / ring))) + 1
    centres, depths = [], []
    for i, s in enumerate(np.arange(0.0, length, 1.5 * r_wall)):
        t, n, bn = curve.frame(s)
        angles = 2 * np.pi * (np.arange(count) + 0.5 * (i % 2)) / count
        centres += [curve.at(s) + ring * (np.cos(u) * n + np.sin(u) * bn) for u in angles]
        depths += [s] * count
    t, _, _ = curve.frame(length)
    cap = curve.at(length) + ring * t
    centres, depths = np.array(centres), np.array(depths)
    room = sweep.room(centres, centres)
    if np.any((room < r_wall + sweep.need) & (depths > entry)):
        raise Retry("the swept body meets the tube's wall")
    if sweep.room(cap[None], cap[None])[0] < ring + sweep.need:
        raise Retry("the swept body meets the tube's end")
    keep = room >= r_wall + sweep.need
    return [Sphere(tuple(float(v) for v in c), float(r_wall)) for c in centres[keep]] + [
        Sphere(tuple(float(v) for v in cap), float(ring))]
