"""Success-benchmark witnesses: the exact check, the swept body and the placement of obstacles around it.

The machinery of :mod:`tenseg_sim.studies.benchmark` (see its docstring): :func:`witness_ok` checks a
witness; :class:`_Sweep` holds a witness's densely sampled states and the room they leave; the pose
draws, obstacle placement (:func:`_place`, :func:`_fill`), the greedy shortcut (:func:`_shorten`) and
:func:`_finish`, which makes a draw's scenario. The underscored names are shared with
:mod:`~tenseg_sim.studies.categories` and :mod:`~tenseg_sim.studies.corridor` only; no API.

Documentation: *Benchmarks* (``docs/benchmarks.md``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import PchipInterpolator

from tenseg_sim.config.scenario import Obstacle, Robot, Scenario
from tenseg_sim.errors import ScenarioError
from tenseg_sim.robot import body, geometry, kinematics
from tenseg_sim.robot.inverse_kinematics import ON_GOAL

#: Clearance from the obstacles every checked witness state keeps (half of it in between) [m].
WITNESS_CLEARANCE = 0.024
#: Distance between non-adjacent links every checked witness state keeps (half of it in between) [m].
WITNESS_SELF = 0.02
#: Largest body-point displacement between sampled witness states [m].
STEP = 0.004
#: Smallest obstacle radius placed [m].
MIN_RADIUS = 0.02
#: Rooms beyond this are not computed exactly [m].
_ROOM_CAP = 0.35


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
    raise Retry("no pose")


def _via(rng: np.random.Generator, robot: Robot, q0: NDArray, qg: NDArray, spread: float = 0.5) -> NDArray:
    """A configuration between ``q0`` and ``qg``, bent away from their mean by a random smooth pose."""
    lim = robot.working_limit
    bend = _pose(rng, robot, rng.uniform(-2.5, 2.5), rng.uniform(0.0, spread), rng.uniform(-0.6, 0.6))
    t = rng.uniform(0.3, 0.7)
    return np.clip((1 - t) * q0 + t * qg + rng.uniform(0.3, 1.0) * bend, -0.95 * lim, 0.95 * lim)


class Retry(Exception):
    """This draw failed; draw again."""


class Refused(Retry):
    """The scenario's validation refused a draw whose witness passes its check; draw again."""


def draw(build: Callable[[], tuple[Any, NDArray, dict]], check: Callable[[Any, NDArray], bool], attempts: int,
         label: str) -> tuple[Any, NDArray | None, dict]:
    """The first of ``attempts`` draws whose witness passes ``check``, else the first valid draw, witness-less.

    A draw that raises :class:`Retry` (:class:`Refused`: validation refused it) or ``ScenarioError`` is
    drawn again. ``facts`` gains ``attempts`` (draws made) and ``refused_by_validation``; a witness-less
    case's, ``why``.

    Args:
        build: One draw: ``(scenario, witness, facts)``.
        check: Whether a draw's witness passes.
        attempts: Draws at most.
        label: The case, for the error.

    Raises:
        ScenarioError: No draw gave a valid scenario, witnessed or not.
    """
    fallback, why, refused = None, "no draw gave a valid scenario", 0
    for attempt in range(attempts):
        try:
            sc, witness, facts = build()
        except Refused as exc:
            why, refused = str(exc), refused + 1
            continue
        except (Retry, ScenarioError) as exc:
            why = str(exc)
            continue
        facts = {**facts, "attempts": attempt + 1, "refused_by_validation": refused}
        if check(sc, witness):
            return sc, witness, facts
        fallback, why = fallback or (sc, facts), "the witness failed its check"
    if fallback is None:
        raise ScenarioError("benchmark", f"{label}: {why}")
    return fallback[0], None, {**fallback[1], "why": why}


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
            raise Retry("no room for an obstacle")



def _finish(name: str, robot: Robot, sweep: _Sweep, placed: list[Obstacle], facts: dict
            ) -> tuple[Scenario, NDArray, dict]:
    """The scenario (goal: the last sample's end effector), the shortened witness, and the common facts.

    Raises:
        Refused: The scenario's validation refused it although the witness passes its check.
    """
    q0, qg = sweep.q[0], sweep.q[-1]
    a, b = robot.a, robot.b
    goal = kinematics.forward(qg, b)[1]
    centers = np.array([o.center for o in placed], dtype=float).reshape(-1, 2)
    radii = np.array([o.radius for o in placed], dtype=float)
    witness = _shorten(sweep.q, robot, centers, radii)
    try:
        sc = Scenario(name, robot, (float(goal[0]), float(goal[1])), tuple(float(v) for v in q0),
                      tuple(placed)).check_reachable()
    except ScenarioError as exc:
        if _witness_clear(robot, q0, goal, centers, radii, witness):
            raise Refused(f"the scenario's validation refused a witnessed draw: {exc}") from None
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
            raise Retry("a sampled motion fails its check")
        if clear(i, hi):
            lo = hi
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if clear(i, mid) else (lo, mid)
        keep.append(lo)
        i = lo
    return states[keep]

