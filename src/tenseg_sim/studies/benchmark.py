"""Success benchmark: seeded scenarios in named categories, each carrying a feasibility witness.

A :class:`Case` is a scenario and a **witness**: a joint path (waypoints, straight joint-space
motions between) from the start pose to a configuration whose end effector is on the goal
(within 0.1 mm), every joint within the working limit, checked with the exact link shapes:
every motion between consecutive waypoints passes :func:`tenseg_sim.robot.body.motion_clear` with
``WITNESS_CLEARANCE`` from the obstacles and ``WITNESS_SELF`` between non-adjacent links
(:func:`witness_ok`). Conservative advancement checks its states with these full margins and
guarantees half of them in between, so along the whole witness every link keeps at least 12 mm
from every obstacle and non-adjacent links at least 10 mm apart: no less than the 10 mm margins of
the ``global`` preset's exact rows (``obstacle_clearance``, ``self_distance``); the sampled path the
witness was shortened from keeps at least 25 mm from the obstacles at every sample, more than the
joint-space planner's 15 mm ``motion.margin``. A witnessed case is feasible for the global preset
as configured, not merely in principle; the paper's disk rows may still rule it out (the narrow
corridors are built so). A case whose witness could not be built is still generated and run, but
only a refusal, a safe stop or success is its right answer.

Witnesses come first, the obstacles are put around them. A category draws the start, the goal
configuration and via configurations, samples the smooth joint path through them
(monotone cubic per joint, so within the working limit) so densely that no body point moves more
than a few millimetres between samples, and places every obstacle at least ``WITNESS_CLEARANCE``
plus that step plus a random extra from every sampled body state (``_Sweep.room``, exact link
shapes), aimed at the category's geometry: on the body of the straight joint motion start -> goal
(the obvious motion), on the straight end-effector segment, or just beside the swept body. The
corridor category slides the distal body along a curved centreline instead (tip following, below).
The dense path is shortened greedily (a straight motion replaces a run of samples where
:func:`~tenseg_sim.robot.body.motion_clear` accepts it) and the result checked by :func:`witness_ok`;
the scenario must pass :class:`~tenseg_sim.config.scenario.Scenario` validation. Any failure draws again
(up to ``ATTEMPTS`` times, deterministically in the seed). Validation refuses some witnessed draws
(its goal check's inverse kinematics misses clear goal configurations deep in corridors); they are
drawn again too and counted in ``facts["refused_by_validation"]``.

Categories (:data:`CATEGORIES`, one class each, registered once): ``clutter``, ``blocking``,
``corridor``, ``curled``, ``far-goal``, ``long``; see each class. :func:`cases` draws a set.
"""

from __future__ import annotations

import abc
import zlib
from dataclasses import dataclass, field

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq, least_squares

from tenseg_sim.config.scenario import Obstacle, Robot, Scenario
from tenseg_sim.errors import ScenarioError, UnknownNameError
from tenseg_sim.robot import body, geometry, kinematics
from tenseg_sim.robot.inverse_kinematics import ON_GOAL

#: Clearance from the obstacles every checked witness state keeps (half of it in between) [m].
WITNESS_CLEARANCE = 0.024
#: Distance between non-adjacent links every checked witness state keeps (half of it in between) [m].
WITNESS_SELF = 0.02
#: Link shapes ``(a, b)`` [m].
SHAPES = ((0.03, 0.05), (0.025, 0.05), (0.02, 0.04))
#: Draws per case before it is given up as witness-less.
ATTEMPTS = 40
#: Largest body-point displacement between sampled witness states [m].
STEP = 0.004
#: Smallest obstacle radius placed [m].
MIN_RADIUS = 0.02
#: Tip following holds the joints on the corridor's centreline back to this many ``b`` before its entrance.
_HELD = 6
#: Rooms beyond this are not computed exactly [m].
_ROOM_CAP = 0.35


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


def witness_ok(scenario: Scenario, witness: NDArray | None) -> bool:
    """Whether ``witness`` proves ``scenario`` feasible (see the module docstring).

    It must start at the start pose, keep every joint within the working limit, end with the end
    effector within 0.1 mm of the goal, and every motion between consecutive waypoints must pass
    :func:`tenseg_sim.robot.body.motion_clear` with ``WITNESS_CLEARANCE`` and ``WITNESS_SELF``.
    """
    return _witness_clear(scenario.robot, np.asarray(scenario.start), np.asarray(scenario.goal), scenario.centers,
                          scenario.radii, witness)


def _witness_clear(robot: Robot, start: NDArray, goal: NDArray, centers: NDArray, radii: NDArray,
                   witness: NDArray | None) -> bool:
    """:func:`witness_ok` on the parts of a scenario (obstacle centres (m, 2) and radii (m,) [m])."""
    if witness is None:
        return False
    w = np.ascontiguousarray(witness, dtype=float)
    if w.ndim != 2 or w.shape[0] < 1 or w.shape[1] != robot.segments or not np.isfinite(w).all():
        return False
    if np.abs(w[0] - start).max() > 1e-9 or np.abs(w).max() > robot.working_limit:
        return False
    if np.linalg.norm(kinematics.forward(w[-1], robot.b)[1] - goal) > ON_GOAL:
        return False
    a, b = robot.a, robot.b
    if len(w) == 1:
        obstacle, itself = body.configuration_clearance(w[0], a, b, centers, radii)
        return bool(obstacle >= WITNESS_CLEARANCE and itself >= WITNESS_SELF)
    return all(body.motion_clear(w[k], w[k + 1], a, b, centers, radii, WITNESS_CLEARANCE, WITNESS_SELF)
               for k in range(len(w) - 1))


# -- the swept body ---------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def _room_kernel(states: NDArray, a: float, b: float, points: NDArray, cap: float) -> NDArray:
    """Distance from each point to the nearest link over all states, at most ``cap`` [m] (bounding circles prune)."""
    out = np.full(points.shape[0], cap)
    for s in range(states.shape[0]):
        polys = body.polygons(states[s], a, b)
        circles = body.bounding_circles(polys)
        for k in range(polys.shape[0]):
            for j in range(points.shape[0]):
                if np.hypot(circles[k, 0] - points[j, 0], circles[k, 1] - points[j, 1]) - circles[k, 2] < out[j]:
                    out[j] = min(out[j], body.point_polygon(points[j, 0], points[j, 1], polys[k])[0])
    return out


@numba.njit(cache=True, nogil=True)
def _clearances(states: NDArray, a: float, b: float, centers: NDArray, radii: NDArray, cap: float) -> NDArray:
    """Obstacle clearance and self distance of each state, shape (S, 2), capped [m]."""
    out = np.empty((states.shape[0], 2))
    for s in range(states.shape[0]):
        out[s, 0], out[s, 1] = body.configuration_clearance(states[s], a, b, centers, radii, cap)
    return out


def _densify(states: NDArray, a: float, b: float, step: float) -> NDArray:
    """Insert linear intermediate states until no body point moves more than ``step`` between two [rad]."""
    out = [states[0]]
    for q1, q2 in zip(states[:-1], states[1:], strict=True):
        k = int(np.ceil(body.displacements(q1, q2, a, b).max() / step))
        out += [q1 + (q2 - q1) * t for t in np.linspace(0, 1, k + 1)[1:]] if k > 1 else [q2]
    return np.array(out)


def _smooth(controls: list[NDArray], a: float, b: float, step: float = STEP) -> NDArray:
    """Samples of the monotone cubic through ``controls`` (per joint), ``step`` apart at most [rad]."""
    c = np.array(controls)
    f = PchipInterpolator(np.linspace(0.0, 1.0, len(c)), c, axis=0)
    return _densify(f(np.linspace(0.0, 1.0, 40 * len(c))), a, b, step)


class _Sweep:
    """The witness's sampled states and the room they leave around them."""

    def __init__(self, states: NDArray, robot: Robot) -> None:
        self.q, self.robot = np.ascontiguousarray(states), robot
        a, b = robot.a, robot.b
        self.step = max(body.displacements(q1, q2, a, b).max() for q1, q2 in zip(self.q[:-1], self.q[1:],
                                                                                 strict=True))
        self.need = WITNESS_CLEARANCE + self.step + 0.001  # clearance wanted at the samples [m]
        self.self_need = WITNESS_SELF + 2.0 * self.step + 0.001
        self.joints = np.array([body.joint_positions(q, b) for q in self.q])  # (S, n + 1, 2)

    def self_clear(self) -> bool:
        """Whether every sample keeps non-adjacent links ``self_need`` apart."""
        r = self.robot
        return bool(_clearances(self.q, r.a, r.b, np.zeros((0, 2)), np.zeros(0), 1.0)[:, 1].min() >= self.self_need)

    def room(self, points: NDArray) -> NDArray:
        """Distance from each point to the swept body (capped) [m]."""
        r = self.robot
        return _room_kernel(self.q, r.a, r.b, np.ascontiguousarray(points, dtype=float).reshape(-1, 2), _ROOM_CAP)


# -- poses ------------------------------------------------------------------
def _pose(rng: np.random.Generator, robot: Robot, turn: float, wave: float, heading: float) -> NDArray:
    """A smooth pose: ``turn`` [rad] spread evenly, a sine of amplitude ``wave`` x the limit, the first joint turned.

    The first joint turns by ``heading`` [rad] more; every joint is clipped to 0.95 of the working limit.
    """
    n, lim = robot.segments, robot.working_limit
    s = np.linspace(0.0, 1.0, n)
    q = turn / n + wave * lim * np.sin(2 * np.pi * rng.uniform(0.3, 2.0) * s + rng.uniform(0, 2 * np.pi))
    q[0] += heading
    return np.clip(q, -0.95 * lim, 0.95 * lim)


def _free_pose(rng: np.random.Generator, robot: Robot, lo: float = 0.3, hi: float = 0.9,
               max_turn: float = 3.0) -> NDArray:
    """A self-clear smooth pose whose end effector lies at ``lo``-``hi`` of the reach."""
    for _ in range(200):
        q = _pose(rng, robot, rng.uniform(-max_turn, max_turn), rng.uniform(0.0, 0.4), rng.uniform(-1.2, 1.2))
        d = np.linalg.norm(kinematics.forward(q, robot.b)[1])
        if lo * robot.reach <= d <= hi * robot.reach and body.self_clearance(q, robot.a, robot.b) > 0.04:
            return q
    raise _Retry("no pose")


def _via(rng: np.random.Generator, robot: Robot, q0: NDArray, qg: NDArray, spread: float = 0.5) -> NDArray:
    """A configuration between ``q0`` and ``qg``, bent away from their mean by a random smooth pose."""
    lim = robot.working_limit
    bend = _pose(rng, robot, rng.uniform(-2.5, 2.5), rng.uniform(0.0, spread), rng.uniform(-0.6, 0.6))
    t = rng.uniform(0.3, 0.7)
    return np.clip((1 - t) * q0 + t * qg + rng.uniform(0.3, 1.0) * bend, -0.95 * lim, 0.95 * lim)


class _Retry(Exception):
    """This draw failed; draw again."""


class _Refused(_Retry):
    """The scenario's validation refused a draw whose witness passes its check; draw again."""


# -- obstacles --------------------------------------------------------------
def _straight_points(rng: np.random.Generator, robot: Robot, q0: NDArray, qg: NDArray, k: int) -> NDArray:
    """Points of the body along the straight joint motion ``q0 -> qg``: the obvious motion."""
    t = rng.uniform(0.15, 0.85, k)
    out = np.empty((k, 2))
    for i in range(k):
        p = body.joint_positions((1 - t[i]) * q0 + t[i] * qg, robot.b)
        j = int(rng.integers(max(1, robot.segments // 4), robot.segments + 1))
        out[i] = p[j] + rng.normal(0.0, 0.5 * robot.a, 2)
    return out


def _near_points(rng: np.random.Generator, sweep: _Sweep, k: int, late: float = 0.0) -> NDArray:
    """Points just beside the swept body (from the samples after fraction ``late`` of the witness)."""
    s = rng.integers(int(late * (len(sweep.q) - 1)), len(sweep.q), k)
    j = rng.integers(1, sweep.joints.shape[1], k)
    u = rng.normal(size=(k, 2))
    u /= np.linalg.norm(u, axis=1)[:, None]
    gap = sweep.robot.body_radius + sweep.need + rng.uniform(0.0, 0.06, k)
    return sweep.joints[s, j] + u * gap[:, None]


def _chord_points(rng: np.random.Generator, p0: NDArray, p1: NDArray, k: int) -> NDArray:
    """``k`` random points on the middle 60 % of the segment ``p0 -> p1`` [m]."""
    t = rng.uniform(0.2, 0.8, k)
    return p0 + t[:, None] * (p1 - p0)


def _max_radius(robot: Robot) -> float:
    """Largest obstacle radius drawn: 8 % of the reach, within 30-100 mm [m]."""
    return float(min(0.1, max(0.03, 0.08 * robot.reach)))


def _place(rng: np.random.Generator, sweep: _Sweep, points: NDArray, placed: list[Obstacle],
           radius: tuple[float, float] | None = None) -> bool:
    """Add one obstacle centred on the first of ``points`` that leaves it room; whether one was added.

    Its radius is a random target, shrunk to keep ``sweep.need`` plus a random extra (0-15 mm, mostly
    small) from the swept body; it must be at least :data:`MIN_RADIUS`, clear the base as scenario
    validation demands and not overlap the obstacles placed before.
    """
    robot = sweep.robot
    lo, hi = radius or (MIN_RADIUS, _max_radius(robot))
    room = sweep.room(points)
    for k in rng.permutation(len(points)):
        c = points[k]
        r = min(rng.uniform(lo, hi), room[k] - sweep.need - 0.015 * rng.beta(1.0, 3.0))
        if r < MIN_RADIUS or np.linalg.norm(c - (robot.b, 0.0)) <= r + robot.body_radius + 0.005:
            continue
        if any(np.linalg.norm(c - o.center) < r + o.radius + 0.002 for o in placed):
            continue
        placed.append(Obstacle((float(c[0]), float(c[1])), float(r)))
        return True
    return False


def _fill(rng: np.random.Generator, sweep: _Sweep, placed: list[Obstacle], count: int, q0: NDArray, qg: NDArray,
          straight: float = 0.5, late: float = 0.0) -> None:
    """Place ``count`` more obstacles: a share ``straight`` on the obvious motion's body, the rest beside the sweep."""
    for i in range(count):
        on_straight = i < round(straight * count)
        for _ in range(6):
            pts = (_straight_points(rng, sweep.robot, q0, qg, 48) if on_straight
                   else _near_points(rng, sweep, 48, late))
            if _place(rng, sweep, pts, placed):
                break
        else:
            raise _Retry("no room for an obstacle")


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
        fallback, why, refused = None, "no draw gave a valid scenario", 0
        for attempt in range(ATTEMPTS):
            try:
                sc, witness, facts = self.build(rng, seed)
            except _Refused as exc:
                why, refused = str(exc), refused + 1
                continue
            except (_Retry, ScenarioError) as exc:
                why = str(exc)
                continue
            facts = {**facts, "attempts": attempt + 1, "refused_by_validation": refused}
            if witness_ok(sc, witness):
                return Case(self.name, seed, sc, witness, facts)
            fallback, why = fallback or (sc, facts), "the witness failed its check"
        if fallback is None:
            raise ScenarioError("benchmark", f"{self.name} seed {seed}: {why}")
        return Case(self.name, seed, fallback[0], None, {**fallback[1], "why": why})

    @abc.abstractmethod
    def build(self, rng: np.random.Generator, seed: int) -> tuple[Scenario, NDArray, dict]:
        """One draw: the scenario, its witness and the facts; raises ``_Retry`` or ScenarioError to draw again."""


def _robot(rng: np.random.Generator, lo: int, hi: int) -> Robot:
    """A robot of ``lo``-``hi`` segments and one of :data:`SHAPES`."""
    a, b = SHAPES[int(rng.integers(len(SHAPES)))]
    return Robot(int(rng.integers(lo, hi + 1)), a, b)


def _finish(name: str, robot: Robot, sweep: _Sweep, placed: list[Obstacle], facts: dict
            ) -> tuple[Scenario, NDArray, dict]:
    """The scenario (goal: the last sample's end effector), the shortened witness, and the common facts.

    Raises:
        _Refused: The scenario's validation refused it although the witness passes its check.
    """
    q0, qg = sweep.q[0], sweep.q[-1]
    a, b = robot.a, robot.b
    goal = kinematics.forward(qg, b)[1]
    centers = np.array([o.center for o in placed], dtype=float).reshape(-1, 2)
    radii = np.array([o.radius for o in placed], dtype=float)
    witness = _shorten(sweep.q, robot, centers, radii)
    try:
        sc = Scenario(name, robot, (float(goal[0]), float(goal[1])), tuple(float(v) for v in q0), tuple(placed))
    except ScenarioError as exc:
        if _witness_clear(robot, q0, goal, centers, radii, witness):
            raise _Refused(f"the scenario's validation refused a witnessed draw: {exc}") from None
        raise
    p0 = kinematics.forward(q0, b)[1]
    straight = _clearances(np.linspace(q0, qg, 200), a, b, centers, radii, 1.0)
    facts = {"segments": robot.segments, "a": a, "b": b, "obstacles": len(placed), **facts,
             "straight_motion_clear": bool(body.motion_clear(q0, qg, a, b, centers, radii, WITNESS_CLEARANCE,
                                                             WITNESS_SELF)),
             "straight_motion_clearance": float(straight[:, 0].min()),
             "ee_segment_clear": bool(geometry.segment_circle_clear(p0, goal, centers, radii)),
             "witness_waypoints": len(witness)}
    return sc, witness, facts


def _shorten(states: NDArray, robot: Robot, centers: NDArray, radii: NDArray) -> NDArray:
    """Greedy shortcut: from each kept state, the farthest later sample a checked straight motion reaches."""
    a, b = robot.a, robot.b

    def clear(i: int, j: int) -> bool:
        return bool(body.motion_clear(states[i], states[j], a, b, centers, radii, WITNESS_CLEARANCE, WITNESS_SELF))

    keep, i, last = [0], 0, len(states) - 1
    while i < last:
        lo, hi = i + 1, min(last, i + 400)
        if not clear(i, lo):
            raise _Retry("a sampled motion fails its check")
        if clear(i, hi):
            lo = hi
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if clear(i, mid) else (lo, mid)
        keep.append(lo)
        i = lo
    return states[keep]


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
            raise _Retry("the witness touches itself")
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
            raise _Retry("the witness touches itself")
        placed: list[Obstacle] = []
        blockers = int(rng.integers(1, 3))
        for _ in range(blockers):
            if not _place(rng, sweep, _chord_points(rng, p0, pg, 64), placed):
                break
        if not placed:
            raise _Retry("no room on the straight segment")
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
    raise _Retry("no extended pair of poses")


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
            raise _Retry("the curl is too weak or closes on itself")
        qg = _free_pose(rng, robot, 0.35, 0.85)
        via = np.clip(0.5 * (q0 + qg) + 0.3 * _pose(rng, robot, 0.0, 0.3, 0.0), -0.95 * lim, 0.95 * lim)
        sweep = _Sweep(_smooth([q0, via, qg], a, b), robot)
        if not sweep.self_clear():
            raise _Retry("the witness touches itself")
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
            raise _Retry("the pose family does not span the goal's distance")
        qg = pose(brentq(gap, 0.0, 0.95 * lim, xtol=1e-12))
        q0 = _free_pose(rng, robot, 0.3, 0.9)
        sweep = _Sweep(_smooth([q0, _via(rng, robot, q0, qg), qg], a, b), robot)
        if not sweep.self_clear():
            raise _Retry("the witness touches itself")
        placed: list[Obstacle] = []
        _fill(rng, sweep, placed, int(rng.integers(2, 7)), q0, qg, straight=0.3, late=0.6)
        fraction = float(np.linalg.norm(kinematics.forward(qg, b)[1]) / reach)
        return _finish(name, robot, sweep, placed, {"goal_fraction": fraction})


class Corridor(Category):
    """Curved corridors the distal body must pass through to reach the goal near their closed end, n 10-18.

    The centreline has linearly varying curvature (radius >= 0.3 m, >= 0.5 m for the narrow ones; a
    turn of 0.7 rad where the draw would turn less than 0.35 rad) and a straight lead-in; the goal lies
    3-5 link lengths (``2b``) in, the walls go on for 1-1.5 more and a larger disk caps the end. The
    entrance is placed so that, with the tip at the goal, the links not held on the centreline span
    60-95 % of their length to the lead-in (the corridor must lie 25-95 % of the reach from the base).
    The witness is tip-following: from a configuration with the tip just before the entrance and the
    last joints on the lead-in, bounded least squares (warm-started along the curve, 5 mm steps) keeps
    the end effector on the centreline and the joints behind it on it at chord distances ``b, 2b, ...``,
    so the distal body slides along the centreline; the start is that first configuration bent by a
    random smooth pose. Walls are overlapping disks (spacing 1.1 radii) on both sides at half the width
    from the centreline; disks that the swept body would come closer to than the witness needs are
    dropped (only near the entrance, where the proximal body swings; a draw that would drop one further
    in is drawn again). Seeds ``3k`` and ``3k + 1`` are wide (1.1-1.6 x the disk-cover width
    ``2 (sqrt(a^2+b^2) + 0.01)``), seeds ``3k + 2`` narrow (between ``2a + 2 WITNESS_CLEARANCE`` and
    that width): only exact link geometry passes those. ``facts["width"]`` is the narrowest gap between
    the walls' inner surfaces (disks on opposite sides) [m], ``facts["width_ratio"]`` that over the
    disk-cover width, ``facts["narrow"]`` which kind.
    """

    name = "corridor"

    def build(self, rng: np.random.Generator, seed: int) -> tuple[Scenario, NDArray, dict]:
        """See the class docstring."""
        name = f"{self.name}-{seed:03d}"
        robot = _robot(rng, 10, 18)
        a, b, lim, reach = robot.a, robot.b, robot.working_limit, robot.reach
        cover = 2.0 * (robot.body_radius + 0.01)
        narrow = seed % 3 == 2
        rho = rng.uniform(0.5, 1.0) if narrow else rng.uniform(0.3, 0.8)
        if narrow:
            lo = 2 * a + 2 * (WITNESS_CLEARANCE + 0.0045) + b * b / rho
            width = rng.uniform(lo, 0.99 * cover)
        else:
            width = cover * rng.uniform(1.12, 1.58)
        length = rng.uniform(3.0, 5.0) * 2 * b
        tail = rng.uniform(1.0, 1.5) * 2 * b
        spare = reach - b - length - _HELD * b  # the proximal chain's length at the goal [m]
        if spare < 2 * b:
            raise _Retry("the chain is too short for the corridor")
        curve = _Centreline(rng, reach, length + tail, rho, b + rng.uniform(0.6, 0.95) * spare + 0.8 * _HELD * b)
        if not curve.ok:
            raise _Retry("the corridor leaves the workspace")
        states = _tip_follow(rng, robot, curve, length)
        q_entry = states[0]
        bend = _pose(rng, robot, rng.uniform(-1.0, 1.0), rng.uniform(0.05, 0.25), rng.uniform(-0.3, 0.3))
        q0 = np.clip(q_entry + rng.uniform(0.3, 1.0) * bend, -0.95 * lim, 0.95 * lim)
        sweep = _Sweep(np.vstack((_densify(np.array([q0, q_entry]), a, b, 0.002)[:-1],
                                  _densify(states, a, b, 0.002))), robot)
        if not sweep.self_clear():
            raise _Retry("the witness touches itself")
        r_wall = rng.uniform(0.025, 0.045)
        s = np.arange(0.0, length + tail, 1.1 * r_wall)
        p, nrm = curve.at(s)
        off = 0.5 * width + r_wall
        left, right = p + off * nrm, p - off * nrm
        end, tangent = curve.end()
        cap = end + tangent * (0.5 * width + r_wall) * 0.6
        room = sweep.room(np.vstack((left, right, cap[None])))
        keep = room - sweep.need >= np.append(np.full(2 * len(s), r_wall), 0.5 * width + r_wall)
        base_ok = np.linalg.norm(np.vstack((left, right, cap[None])) - (b, 0.0), axis=1) > (
            r_wall + robot.body_radius + 0.005)
        keep &= base_ok
        where = np.concatenate((s, s, [length + tail]))
        if (~keep & (where > 0.3 * length)).any():
            raise _Retry("a wall disk deep in the corridor is in the witness's way")
        radii = np.append(np.full(2 * len(s), r_wall), 0.5 * width + r_wall)
        centres = np.vstack((left, right, cap[None]))
        placed = [Obstacle((float(c[0]), float(c[1])), float(r)) for c, r, k in zip(centres, radii, keep, strict=True)
                  if k]
        kl, kr = keep[:len(s)], keep[len(s):2 * len(s)]
        gaps = np.linalg.norm(left[kl][:, None] - right[kr][None], axis=2) - 2 * r_wall
        measured = float(gaps.min())
        ratio = measured / cover
        if not (((2 * a + 2 * WITNESS_CLEARANCE) / cover <= ratio < 1.0) if narrow else 1.1 <= ratio <= 1.6):
            raise _Retry("the walls' gap is outside the category's range")
        return _finish(name, robot, sweep, placed,
                       {"narrow": narrow, "width": measured, "width_ratio": ratio, "cover_width": cover,
                        "min_radius_of_curvature": curve.min_radius, "length": length,
                        "dropped_disks": int((~keep).sum())})


class _Centreline:
    """A curve of linearly varying curvature, sampled every 0.5 mm, with a straight lead-in before ``s = 0``."""

    def __init__(self, rng: np.random.Generator, reach: float, total: float, rho: float, distance: float,
                 lead: float = 1.0) -> None:
        ds = 5e-4
        self.ds, self.lead = ds, lead
        k0, k1 = rng.uniform(-1.0, 1.0, 2) / rho
        if abs(k0 + k1) * 0.5 * total < 0.35:  # make it curve
            k1 = np.sign(k0 + k1 + 1e-12) * 0.7 / total * 2 - k0
        s = np.arange(-lead, total + ds, ds)
        kappa = np.where(s < 0, 0.0, k0 + (k1 - k0) * np.clip(s, 0, None) / total)
        kappa = np.clip(kappa, -1 / rho, 1 / rho)
        phi = rng.uniform(-0.7, 0.7)
        start = distance * np.array([np.cos(phi), np.sin(phi)])
        i0 = int(round(lead / ds))
        turned = np.concatenate(([0.0], np.cumsum(kappa[:-1] * ds)))
        heading = phi + rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 0.9) + turned - turned[i0]
        steps = ds * np.stack((np.cos(heading), np.sin(heading)), axis=1)
        pts = np.concatenate(([[0.0, 0.0]], np.cumsum(steps[:-1], axis=0)))
        self.p = pts - pts[i0] + start
        self.u = np.stack((np.cos(heading), np.sin(heading)), axis=1)
        self.s = s
        self.min_radius = float(1.0 / max(np.abs(kappa).max(), 1e-9))
        dist = np.linalg.norm(self.p[i0:], axis=1)
        self.ok = bool(dist.max() <= 0.95 * reach and dist.min() >= 0.25 * reach)

    def index(self, s: float) -> int:
        """The sample at arc length ``s`` [m]."""
        return int(round((s + self.lead) / self.ds))

    def at(self, s: NDArray) -> tuple[NDArray, NDArray]:
        """Points and left normals at arc lengths ``s`` [m]."""
        i = np.clip(np.round((np.asarray(s) + self.lead) / self.ds).astype(int), 0, len(self.s) - 1)
        u = self.u[i]
        return self.p[i], np.stack((-u[:, 1], u[:, 0]), axis=1)

    def end(self) -> tuple[NDArray, NDArray]:
        """The last point and its unit tangent."""
        return self.p[-1], self.u[-1]

    def behind(self, point: NDArray, i: int, d: float) -> tuple[NDArray, float, int]:
        """The point of the curve at chord distance ``d`` before ``point`` (at or after sample ``i``).

        Returns:
            ``(point, arc length, sample index before it)``; index -1 if the curve is too short.
        """
        lo = max(0, i - int(1.5 * d / self.ds) - 2)
        dist = np.linalg.norm(self.p[lo:i + 1] - point, axis=1)
        far = np.nonzero(dist >= d)[0]
        if not len(far):
            return point, -np.inf, -1
        k = lo + int(far[-1])
        d0, d1 = np.linalg.norm(self.p[k] - point), np.linalg.norm(self.p[k + 1] - point)
        t = (d0 - d) / (d0 - d1) if d0 > d1 else 0.0
        return self.p[k] + t * (self.p[k + 1] - self.p[k]), float(self.s[k] + t * self.ds), k


def _tip_follow(rng: np.random.Generator, robot: Robot, curve: _Centreline, length: float) -> NDArray:
    """Configurations sliding the distal body along ``curve``, the tip from before the entrance to ``length``."""
    n, a, b, lim = robot.segments, robot.a, robot.b, 0.95 * robot.working_limit
    lead = _HELD * b  # joints are held on the curve back to this arc length before the entrance

    def targets(sigma: float) -> list[tuple[int, NDArray, float]]:
        """(point index, target, weight): index n the end effector, j < n the joint centre p_{j+1}."""
        i = curve.index(sigma)
        point = curve.p[i]
        out = [(n, point, 1.0)]
        d = b
        for j in range(n - 1, 2, -1):
            point, s, i = curve.behind(point, i, d)
            if i < 0 or s < -lead:
                break
            out.append((j, point, min(1.0, (s + lead) / (2 * b))))  # joints enter the set gently
            d = 2 * b
        return out

    def solve(q: NDArray, sigma: float, reg: float) -> NDArray:
        tg = targets(sigma)
        idx = np.array([j for j, _, _ in tg])
        goal = np.array([t for _, t, _ in tg])
        w = 1e3 * np.array([wt for _, _, wt in tg])[:, None]  # residuals in mm at full weight
        ref, eye = q.copy(), reg * np.eye(n)

        def res(x: NDArray) -> NDArray:
            joints, ee, _, _ = kinematics.kernel(x, b)
            return np.concatenate(((w * (np.vstack((joints, ee[None]))[idx] - goal)).ravel(), reg * (x - ref)))

        def jac(x: NDArray) -> NDArray:
            _, _, jj, je = kinematics.kernel(x, b)
            return np.vstack(((w[:, :, None] * np.concatenate((jj, je[None]))[idx]).reshape(-1, n), eye))

        sol = least_squares(res, q, jac=jac, bounds=(-lim, lim), xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=60)
        full = np.repeat(w[:, 0] >= 1e3, 2)
        if np.abs(sol.fun[:2 * len(tg)][full]).max() > 0.5:  # [mm]
            raise _Retry("the chain cannot follow the corridor")
        return sol.x

    sigma0 = -rng.uniform(0.3, 1.0) * 2 * b
    best = None
    for c in rng.permutation(np.linspace(-0.6, 0.6, 7)):
        try:
            q = solve(np.full(n, c * lim / 2), sigma0, 1e-3)
        except _Retry:
            continue
        if body.self_clearance(q, a, b) > 0.05:
            best = q
            break
    if best is None:
        raise _Retry("no configuration enters the corridor")
    states = [best]
    for sigma in np.arange(sigma0 + 0.005, length + 1e-9, 0.005):
        states.append(solve(states[-1], sigma, 0.05))
    return np.array(states)


#: Registered categories by name, in table order.
CATEGORIES: dict[str, Category] = {c.name: c for c in (Clutter(), Blocking(), Corridor(), Curled(), FarGoal(),
                                                       Long())}


def cases(count_per_category: int, seed: int = 0, categories: list[str] | None = None) -> list[Case]:
    """``count_per_category`` cases of each category (all by default), deterministic in ``seed``.

    Case ``i`` of a category has seed ``1000 * seed + i``.

    Raises:
        UnknownNameError: A category is not registered.
    """
    names = list(CATEGORIES) if categories is None else list(categories)
    for name in names:
        if name not in CATEGORIES:
            raise UnknownNameError("benchmark category", name, list(CATEGORIES))
    return [CATEGORIES[name].make(1000 * seed + i) for name in names for i in range(count_per_category)]
