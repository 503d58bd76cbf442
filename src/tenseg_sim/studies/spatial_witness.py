"""Spatial success-benchmark witnesses: the exact 3D check, the swept body and the obstacles placed around it.

The spatial counterpart of :mod:`tenseg_sim.studies.witness`. A witness is a joint path from the start
to a configuration whose end effector is the goal; :func:`spatial_witness_ok` checks it with exact
3D geometry: :func:`tenseg_sim.motion.spatial_motion.path_clear` at :data:`WITNESS_MARGIN`, the
margin the ``global`` preset's joint-space plans keep (every waypoint keeps it from every obstacle
and between links two or more apart, every state in between half of it, by conservative
advancement). :class:`_Sweep3` holds the densely sampled states of a drawn witness and the room they
leave; :func:`_place` puts a sphere or capsule where that room allows, :func:`_finish` makes the
validated scenario. The underscored names are shared with :mod:`~tenseg_sim.studies.spatial_categories`
and :mod:`~tenseg_sim.studies.spatial_tube` only.

Documentation: *Benchmarks* (``docs/benchmarks.md``, *Spatial*).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.settings import MotionPlannerSettings
from tenseg_sim.config.spatial_scenario import Capsule, SpatialRobot, SpatialScenario, Sphere
from tenseg_sim.errors import ScenarioError
from tenseg_sim.motion import spatial_advance
from tenseg_sim.motion.spatial_motion import SpatialSpace, path_clear
from tenseg_sim.robot import spatial_body, spatial_kinematics
from tenseg_sim.robot.segment import THICKNESS
from tenseg_sim.studies.witness import Refused, Retry

#: Clearance every witness waypoint keeps (half of it in between) [m]: the ``global`` preset's ``motion.margin``.
WITNESS_MARGIN = MotionPlannerSettings().margin
#: Largest triangle-vertex displacement between sampled witness states [m].
STEP = 0.004
#: Smallest obstacle radius placed [m].
MIN_RADIUS = 0.02
#: End effector of the witness's last waypoint to the goal, at most [m].
ON_GOAL = 1e-4
#: Rooms beyond this are not computed exactly [m].
_ROOM_CAP = 0.3
_NO_OBSTACLES = (np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))


def spatial_witness_ok(scenario: SpatialScenario, witness: NDArray | None) -> bool:
    """Whether ``witness`` (shape (k, n) [rad], straight motions between) proves ``scenario`` feasible.

    It must start at the start pose, keep every joint within the working limit, end with the end
    effector within :data:`ON_GOAL` of the goal and pass :func:`~tenseg_sim.motion.spatial_motion.path_clear`
    with :data:`WITNESS_MARGIN`.
    """
    if witness is None:
        return False
    w = np.ascontiguousarray(witness, dtype=float)
    r = scenario.robot
    if w.ndim != 2 or w.shape[0] < 1 or w.shape[1] != r.segments or not np.isfinite(w).all():
        return False
    if np.abs(w[0] - np.asarray(scenario.start)).max() > 1e-9 or np.abs(w).max() > r.working_limit:
        return False
    if np.linalg.norm(spatial_kinematics.forward(w[-1], r.b)[1] - np.asarray(scenario.goal)) > ON_GOAL:
        return False
    return path_clear(scenario, w, WITNESS_MARGIN)


def displacement(q1: NDArray, q2: NDArray, a: float, b: float) -> float:
    """Largest distance a triangle vertex moves between the poses ``q1`` and ``q2`` [m]."""
    t1 = spatial_body.triangles(np.ascontiguousarray(q1, dtype=float), a, b)
    t2 = spatial_body.triangles(np.ascontiguousarray(q2, dtype=float), a, b)
    return float(np.linalg.norm(t1 - t2, axis=2).max())


def _densify(states: NDArray, a: float, b: float, step: float = STEP) -> NDArray:
    """Linear intermediate states so that no triangle vertex moves more than ``step`` between two [rad]."""
    out = [states[0]]
    for q1, q2 in zip(states[:-1], states[1:], strict=True):
        k = max(1, int(np.ceil(displacement(q1, q2, a, b) / step)))
        out += [q1 + (q2 - q1) * t for t in np.linspace(0.0, 1.0, k + 1)[1:]]
    return np.array(out)


class _Sweep3:
    """A drawn witness's sampled states (straight motions between ``controls``) and the room they leave."""

    def __init__(self, controls: NDArray, robot: SpatialRobot, step: float = STEP) -> None:
        self.robot = robot
        a, b = float(robot.a), float(robot.b)
        self.controls = np.ascontiguousarray(controls, dtype=float)
        self.q = _densify(self.controls, a, b, step)
        self.need = WITNESS_MARGIN + step + 0.001  # clearance wanted at the samples [m]
        self.joints = np.array([spatial_kinematics.forward(q, b)[0] for q in self.q])  # (S, n, 3)
        self.tris = np.array([spatial_body.triangles(q, a, b) for q in self.q])  # (S, 2n, 3, 3)

    def self_clear(self) -> bool:
        """Whether every sample keeps links two or more apart ``need + step`` apart."""
        a, b = float(self.robot.a), float(self.robot.b)
        need = self.need + STEP
        return all(spatial_advance.clearances(q, a, b, *_NO_OBSTACLES, need)[1] >= need for q in self.q)

    def room(self, starts: NDArray, ends: NDArray) -> NDArray:
        """Distance from each segment ``starts[i]``-``ends[i]`` (shape (P, 3)) to the swept body, capped [m]."""
        starts, ends = np.ascontiguousarray(starts, dtype=float), np.ascontiguousarray(ends, dtype=float)
        out = np.full(len(starts), _ROOM_CAP)
        zero = np.zeros(len(starts))
        for tris in self.tris:
            out = np.minimum(out, spatial_body.obstacle_distances(tris, starts, ends, zero, _ROOM_CAP)[0].min(axis=0))
        return out  # from the axis to the triangles' swept balls, as the scenario's gaps count

    def body_points(self, rng: np.random.Generator, k: int, late: float = 0.0) -> NDArray:
        """``k`` random joint centres of the samples after fraction ``late`` of the sweep, shape (k, 3) [m]."""
        s = rng.integers(int(late * (len(self.q) - 1)), len(self.q), k)
        j = rng.integers(1, self.joints.shape[1], k)
        return self.joints[s, j]


# -- poses ------------------------------------------------------------------
def _pose(rng: np.random.Generator, robot: SpatialRobot, yaw: float, pitch: float, wave: float,
          heading: tuple[float, float] = (0.0, 0.0)) -> NDArray:
    """A smooth pose: total turns ``yaw``, ``pitch`` [rad] spread over their hinges, a wave, the first two turned.

    Each kind of hinge gets a sine of amplitude ``wave`` x the working limit; hinges 1 and 2 turn by
    ``heading`` [rad] more; every angle is clipped to 0.95 of the working limit.
    """
    n, lim = robot.segments, robot.working_limit
    s = np.linspace(0.0, 1.0, n)
    q = np.empty(n)
    for start, turn in ((0, yaw), (1, pitch)):
        idx = np.arange(start, n, 2)
        q[idx] = turn / max(len(idx), 1) + wave * lim * np.sin(
            2 * np.pi * rng.uniform(0.3, 2.0) * s[idx] + rng.uniform(0, 2 * np.pi))
    q[0] += heading[0]
    if n > 1:
        q[1] += heading[1]
    return np.clip(q, -0.95 * robot.working_limit, 0.95 * robot.working_limit)


def _self_gap(q: NDArray, robot: SpatialRobot) -> float:
    """Exact gap between links two or more apart, up to 5 cm [m]."""
    return float(spatial_advance.clearances(np.ascontiguousarray(q, dtype=float), float(robot.a), float(robot.b),
                                            *_NO_OBSTACLES, 0.05)[1])


def _free_pose(rng: np.random.Generator, robot: SpatialRobot, lo: float = 0.3, hi: float = 0.9,
               max_turn: float = 2.5) -> NDArray:
    """A self-clear smooth 3D pose whose end effector lies at ``lo``-``hi`` of the reach."""
    for _ in range(200):
        q = _pose(rng, robot, *rng.uniform(-max_turn, max_turn, 2), rng.uniform(0.0, 0.35),
                  tuple(rng.uniform(-1.0, 1.0, 2)))
        d = np.linalg.norm(spatial_kinematics.forward(q, robot.b)[1])
        if lo * robot.reach <= d <= hi * robot.reach and _self_gap(q, robot) > 0.04:
            return q
    raise Retry("no pose")


def _via(rng: np.random.Generator, robot: SpatialRobot, q0: NDArray, qg: NDArray, spread: float = 0.4) -> NDArray:
    """A configuration between ``q0`` and ``qg``, bent away from their mean by a random smooth pose."""
    lim = robot.working_limit
    bend = _pose(rng, robot, *rng.uniform(-2.0, 2.0, 2), rng.uniform(0.0, spread), tuple(rng.uniform(-0.5, 0.5, 2)))
    t = rng.uniform(0.3, 0.7)
    return np.clip((1 - t) * q0 + t * qg + rng.uniform(0.3, 1.0) * bend, -0.95 * lim, 0.95 * lim)


# -- obstacles --------------------------------------------------------------
def _unit(rng: np.random.Generator, k: int) -> NDArray:
    """``k`` random unit vectors, shape (k, 3)."""
    u = rng.normal(size=(k, 3))
    return u / np.linalg.norm(u, axis=1)[:, None]


def _axes(rng: np.random.Generator, centres: NDArray, capsule: bool) -> tuple[NDArray, NDArray]:
    """Axis ends about ``centres``: the centre twice (spheres) or 3-12 cm either side in a random direction."""
    if not capsule:
        return centres, centres
    half = rng.uniform(0.03, 0.12, len(centres))[:, None] * _unit(rng, len(centres))
    return centres - half, centres + half


def _distance_to_segment(point: NDArray, start: NDArray, end: NDArray) -> float:
    """Distance from ``point`` to the segment ``start``-``end`` [m]."""
    axis = end - start
    t = float(np.clip((point - start) @ axis / (axis @ axis), 0.0, 1.0)) if axis.any() else 0.0
    return float(np.linalg.norm(point - start - t * axis))


def _place(rng: np.random.Generator, sweep: _Sweep3, centres: NDArray, placed: list[Sphere | Capsule],
           capsule: float = 0.3, radius: tuple[float, float] = (MIN_RADIUS, 0.08)) -> bool:
    """Add one obstacle about the first of ``centres`` that leaves it room; whether one was added.

    A capsule with probability ``capsule``, else a sphere. Its radius is a random target in
    ``radius`` [m], shrunk to keep ``sweep.need`` plus a random extra (0-15 mm, mostly small) from the
    swept body; it must be at least :data:`MIN_RADIUS` and clear the fixed base as validation demands.
    """
    robot = sweep.robot
    starts, ends = _axes(rng, np.asarray(centres, dtype=float), rng.random() < capsule)
    room = sweep.room(starts, ends)
    joint = np.array([robot.b, 0.0, 0.0])
    for k in rng.permutation(len(starts)):
        r = min(rng.uniform(*radius), room[k] - sweep.need - 0.015 * rng.beta(1.0, 3.0))
        if r < MIN_RADIUS or _distance_to_segment(joint, starts[k], ends[k]) <= (
                r + robot.planar.body_radius + THICKNESS + 0.005):
            continue
        s, e = tuple(float(v) for v in starts[k]), tuple(float(v) for v in ends[k])
        placed.append(Sphere(s, float(r)) if s == e else Capsule(s, e, float(r)))
        return True
    return False


def _straight_points(rng: np.random.Generator, sweep: _Sweep3, q0: NDArray, qg: NDArray, k: int) -> NDArray:
    """Joint centres of the body along the straight joint motion ``q0 -> qg`` (the obvious motion), jittered [m]."""
    robot = sweep.robot
    out = np.empty((k, 3))
    for i, t in enumerate(rng.uniform(0.15, 0.85, k)):
        p = spatial_kinematics.forward((1 - t) * q0 + t * qg, robot.b)[0]
        j = int(rng.integers(max(1, robot.segments // 4), robot.segments))
        out[i] = p[j] + rng.normal(0.0, 0.5 * robot.a, 3)
    return out


def _near_points(rng: np.random.Generator, sweep: _Sweep3, k: int, late: float = 0.0) -> NDArray:
    """Points just beside the swept body [m]."""
    gap = sweep.robot.planar.body_radius + sweep.need + rng.uniform(0.02, 0.08, k)
    return sweep.body_points(rng, k, late) + _unit(rng, k) * gap[:, None]


def _fill(rng: np.random.Generator, sweep: _Sweep3, placed: list[Sphere | Capsule], count: int, q0: NDArray,
          qg: NDArray, straight: float = 0.5) -> None:
    """Place ``count`` more obstacles: a share ``straight`` on the obvious motion's body, the rest beside the sweep."""
    for i in range(count):
        on_straight = i < round(straight * count)
        for _ in range(6):
            pts = _straight_points(rng, sweep, q0, qg, 32) if on_straight else _near_points(rng, sweep, 32)
            if _place(rng, sweep, pts, placed):
                break
        else:
            raise Retry("no room for an obstacle")


def _finish(name: str, sweep: _Sweep3, placed: list[Sphere | Capsule], facts: dict,
            witness: NDArray | None = None) -> tuple[SpatialScenario, NDArray, dict]:
    """The scenario (goal: the last sample's end effector, validated and ``check_reachable``), the witness, the facts.

    The witness is ``witness`` or else the sweep's control waypoints.

    Raises:
        Refused: The scenario's validation (or ``check_reachable``) refused it; draw again.
    """
    robot = sweep.robot
    q0, qg = sweep.q[0], sweep.q[-1]
    goal = tuple(float(v) for v in spatial_kinematics.forward(qg, robot.b)[1])
    w = sweep.controls if witness is None else witness
    try:
        sc = SpatialScenario(name, robot, goal, tuple(float(v) for v in q0), tuple(placed)).check_reachable()
    except ScenarioError as exc:
        raise Refused(f"the scenario's validation refused a witnessed draw: {exc}") from None
    space = SpatialSpace(sc, WITNESS_MARGIN)
    p0 = spatial_kinematics.forward(q0, robot.b)[1]
    facts = {"segments": robot.segments, "a": robot.a, "b": robot.b, "obstacles": len(placed),
             "capsules": sum(isinstance(o, Capsule) for o in placed), **facts,
             "straight_motion_clear": bool(space.valid(q0) and space.valid(qg) and space.motion(q0, qg)),
             "ee_segment_clear": _segment_clear(p0, np.asarray(goal), sc),
             "witness_waypoints": len(w)}
    return sc, w, facts


def _segment_clear(p0: NDArray, p1: NDArray, sc: SpatialScenario) -> bool:
    """Whether the straight segment ``p0 -> p1`` misses every obstacle (axis distance > radius) [m]."""
    starts, ends, radii = sc.arrays()
    for s, e, r in zip(starts, ends, radii, strict=True):
        pts = p0 + np.linspace(0.0, 1.0, 200)[:, None] * (p1 - p0)
        if min(_distance_to_segment(p, s, e) for p in pts) <= r:
            return False
    return True


def _shorten(sc: SpatialScenario, states: NDArray) -> NDArray:
    """Greedy shortcut of a dense witness: from each kept state, the farthest later one a checked motion reaches.

    Raises:
        Retry: A motion between neighbouring samples fails its check.
    """
    space = SpatialSpace(sc, WITNESS_MARGIN)
    keep, i, last = [0], 0, len(states) - 1
    while i < last:
        lo, hi = i + 1, last
        if not space.motion(states[i], states[lo]):
            raise Retry("a sampled motion fails its check")
        if space.motion(states[i], states[hi]):
            lo = hi
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if space.motion(states[i], states[mid]) else (lo, mid)
        keep.append(lo)
        i = lo
    return states[keep]


__all__ = ["MIN_RADIUS", "ON_GOAL", "STEP", "WITNESS_MARGIN", "displacement", "spatial_witness_ok"]
