"""Tip-following in 3D: a joint-space path on which the distal body slides along behind its tip.

A snake arm enters a curved tube the way its links follow its tip, which uniform sampling in joint
space almost never finds. The core (:func:`behind`, :func:`slide`) is one bounded least-squares
solve per advance of the tip: the end effector on the tip's point, the joint centres behind it at
``b, 3b, 5b, ...`` back along the path (those whose place lies on it), a small pull to the previous
pose. The benchmark's tube witness (:mod:`tenseg_sim.studies.spatial_tube`) slides along the tube's
centreline with it; :func:`follow_tip` plans with it along the end-effector path (the lattice
path), each pose also pushed clear of the obstacles and of itself
(:class:`~tenseg_sim.motion.spatial_goals.SpatialGoals`' clearance residuals), every pose checked
with the exact clearances and every motion with :func:`.spatial_advance.motion_clear` (margin at
the checked states, half of it in between), the advance halved up to :data:`HALVINGS` times where a
check fails. The planar counterpart is :mod:`tenseg_sim.motion.tip_following`.

Documentation: *The global layer*, *In 3D* (``docs/global-layer.md``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from tenseg_sim.config.spatial_scenario import SpatialScenario
from tenseg_sim.errors import PlanningError
from tenseg_sim.motion.budget import WallCap
from tenseg_sim.motion.spatial_goals import ClearancePenalty, SpatialGoals
from tenseg_sim.robot import spatial_kinematics

#: Advance of the tip per pose [m].
STEP = 0.005
#: Halvings of the advance before a pose or motion that leaves the margin ends the attempt.
HALVINGS = 5
#: The last pose's end effector is this close to the goal [m] (the loop's goal tolerance is 5 mm).
ARRIVAL = 0.004
#: Clearance the poses are pushed to beyond the margin [m].
CUSHION = 0.001
#: Spacing of the resampled tip path [m].
SAMPLE = 0.001
#: Centring (:func:`centred`): iterations, the nudge per iteration [m], the reach of the obstacles [m] and the
#: smoothing weight [-].
CENTRING, NUDGE, NEAR, SMOOTHING = 150, 0.0005, 0.05, 0.1


class TipPath:
    """A polyline by arclength: ``at(s)`` on it, before its start along its first direction (a lead-in).

    Args:
        points: The path, shape (k, 3) [m], k >= 2; resampled every :data:`SAMPLE`.
    """

    def __init__(self, points: NDArray) -> None:
        p = np.asarray(points, dtype=float)
        p = p[np.concatenate(([True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-12))]
        s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))))
        self.s = np.linspace(0.0, s[-1], max(2, int(np.ceil(s[-1] / SAMPLE)) + 1))
        self.p = np.column_stack([np.interp(self.s, s, p[:, c]) for c in range(3)])
        self.length = float(s[-1])
        self.lead = (self.p[1] - self.p[0]) / np.linalg.norm(self.p[1] - self.p[0])

    def at(self, s: float) -> NDArray:
        """The point at arclength ``s`` (negative: on the lead-in; beyond the end: the end) [m]."""
        if s <= 0.0:
            return self.p[0] + s * self.lead
        return np.array([np.interp(s, self.s, self.p[:, c]) for c in range(3)])

    def nearest(self, point: NDArray) -> float:
        """The arclength of the sample nearest ``point`` [m]."""
        return float(self.s[int(np.argmin(np.linalg.norm(self.p - point, axis=1)))])


def centred(points: NDArray, starts: NDArray, ends: NDArray, radii: NDArray) -> NDArray:
    """The path's samples moved towards the middle of the passages it runs through [m].

    The lattice's shortest path hugs the obstacles (inflated by ``a`` and the margin), and a body
    following it cuts the inside of every bend. So, :data:`CENTRING` times, every sample within
    :data:`NEAR` of an obstacle moves :data:`NUDGE` away from its nearest obstacle, across the path
    (the gradient of its clearance without its component along the path), then the path is
    smoothed a little; the ends stay. In a tube of even width the samples settle within a nudge of
    its centreline. A heuristic: the body's clearances are checked exactly all the same.
    """
    p = TipPath(points).p.copy()
    if not len(radii) or len(p) < 3:
        return p
    e = ends - starts
    ee = np.maximum(np.einsum("ij,ij->i", e, e), 1e-24)
    for _ in range(CENTRING):
        t = np.clip(np.einsum("kij,ij->ki", p[:, None] - starts[None], e) / ee, 0.0, 1.0)
        away = p[:, None] - (starts[None] + t[..., None] * e[None])
        dist = np.linalg.norm(away, axis=2)
        k = np.argmin(dist - radii[None], axis=1)
        rows = np.arange(len(p))
        grad = away[rows, k] / np.maximum(dist[rows, k], 1e-12)[:, None]
        tangent = np.gradient(p, axis=0)
        tangent /= np.maximum(np.linalg.norm(tangent, axis=1), 1e-12)[:, None]
        grad -= np.einsum("ij,ij->i", grad, tangent)[:, None] * tangent
        near = (dist[rows, k] - radii[k] < NEAR)[:, None]
        p[1:-1] += (NUDGE * near * grad)[1:-1] + SMOOTHING * (p[:-2] - 2 * p[1:-1] + p[2:])
    return p


def behind(at: Callable[[float], NDArray], s_tip: float, s_back: float, n: int, b: float
           ) -> tuple[NDArray, list[int], NDArray]:
    """The tip's point and the joint centres' places behind it (joint ``n - j`` at ``s_tip - b - 2bj``).

    Args:
        at: The path by arclength [m].
        s_tip: The tip's arclength [m].
        s_back: Joints whose place lies before it are left free [m].
        n: Modules.
        b: Triangle height [m].

    Returns:
        ``(tip (3,), rows, targets (len(rows), 3))``: ``rows`` index the joint centres of
        :func:`~tenseg_sim.robot.spatial_kinematics.forward` [m].
    """
    back = [j for j in range(n) if s_tip - b - 2 * b * j >= s_back]
    targets = np.array([at(s_tip - b - 2 * b * j) for j in back]).reshape(-1, 3)
    return at(s_tip), [n - 1 - j for j in back], targets


class Extra(Protocol):
    """Further residuals of :func:`slide` with their Jacobian (e.g. clearance deficits)."""

    def residual(self, q: NDArray) -> NDArray:
        """The residuals at ``q``."""

    def jacobian(self, q: NDArray) -> NDArray:
        """Their Jacobian at ``q``, shape (rows, n)."""


def slide(prev: NDArray, tip: NDArray, rows: list[int], targets: NDArray, b: float, limit: float,
          weights: NDArray | None = None, extra: Extra | None = None) -> NDArray:
    """The pose with the end effector on ``tip`` and joints ``rows`` on ``targets``, near ``prev`` [rad].

    Bounded least squares within ``+-limit``: ``10 (ee - tip)``, ``weights (joints[rows] - targets)``,
    ``0.01 (q - prev)`` [m, rad], then ``extra``'s residuals. Without ``extra`` (the tube witness's
    solve) the Jacobian is by differences and the tolerance 1e-10; with it, analytic, at most 40
    evaluations (the planar tip-following's budget).
    """
    w = np.ones(len(rows)) if weights is None else np.asarray(weights, dtype=float)

    def residual(x: NDArray) -> NDArray:
        joints, ee = spatial_kinematics.forward(x, b)
        held = w[:, None] * (joints[rows] - targets)
        parts = [10.0 * (ee - tip), held.ravel(), 0.01 * (x - prev)]
        return np.concatenate(parts if extra is None else [*parts, extra.residual(x)])

    def jacobian(x: NDArray) -> NDArray:
        joints, _, _, axes, jee = spatial_kinematics.kernel(np.ascontiguousarray(x), b)
        held = [wk * spatial_kinematics.point_jacobian(joints, axes, joints[k], k) for wk, k in zip(w, rows,
                                                                                                  strict=True)]
        return np.vstack([10.0 * jee, *held, 0.01 * np.eye(x.size), extra.jacobian(x)])

    if extra is None:
        return least_squares(residual, np.clip(prev, -limit, limit), bounds=(-limit, limit), xtol=1e-10).x
    return least_squares(residual, np.clip(prev, -limit, limit), jac=jacobian, bounds=(-limit, limit), xtol=1e-8,
                         ftol=1e-8, gtol=1e-8, max_nfev=40).x


class Checks(Protocol):
    """The validity and motion checks at a margin (:class:`~tenseg_sim.motion.spatial_motion.SpatialSpace`)."""

    margin: float

    def valid(self, q: NDArray) -> bool:
        """Whether ``q`` keeps the margin."""

    def motion(self, q1: NDArray, q2: NDArray) -> bool:
        """Whether the straight motion keeps it at its checked states, half of it between."""


class _Clear:
    """The clearance deficits of :class:`~tenseg_sim.motion.spatial_goals.SpatialGoals`' penalty, as an ``Extra``."""

    def __init__(self, scenario: SpatialScenario, want: float) -> None:
        self.penalty = ClearancePenalty(SpatialGoals(scenario, want, []), want)

    def residual(self, q: NDArray) -> NDArray:
        return self.penalty.residual(q)[3:]

    def jacobian(self, q: NDArray) -> NDArray:
        return self.penalty.jacobian(q)[3:]


def follow_tip(scenario: SpatialScenario, q_from: NDArray, points: NDArray, space: Checks, steps: int,
               cap: WallCap | None = None, stats: dict | None = None) -> list[NDArray]:
    """Poses from ``q_from`` sliding the distal body along the end-effector path ``points`` to the goal.

    The tip starts at the path's sample nearest the end effector of ``q_from`` and advances
    :data:`STEP` at a time; joints are held only where their place lies on the path already passed
    (its arclength >= 0), with a weight rising from 0 where a place enters the path to 1 a length
    ``b`` in, so that a joint joins the path smoothly.

    Args:
        scenario: Robot, obstacles, goal.
        q_from: The pose to start from, within the working limit [rad].
        points: The end-effector path, shape (k, 3) [m], ending on the goal.
        space: The checks (:class:`~tenseg_sim.motion.spatial_motion.SpatialSpace`) at the plan's margin.
        steps: The work budget: advances of the tip (least-squares solves, halved ones included).
        cap: The plan's wall-time cap, or ``None``.
        stats: Updated in place with ``tip_advances``.

    Returns:
        The thinned poses, the first ``q_from``, the last with the end effector within :data:`ARRIVAL`
        of the goal.

    Raises:
        PlanningError: A pose or motion that leaves the margin after every halving, the budget spent,
            the cap passed, or an end short of the goal (each with the arclength reached).
    """
    stats = {} if stats is None else stats
    r = scenario.robot
    n, b, lim = r.segments, float(r.b), r.working_limit
    path = TipPath(centred(points, *scenario.arrays()))
    push = _Clear(scenario, space.margin + CUSHION)
    states, step = [np.asarray(q_from, dtype=float)], STEP
    sigma = path.nearest(spatial_kinematics.forward(q_from, b)[1])
    stats["tip_advances"] = 0
    while sigma < path.length:
        where = f"{sigma:.3f} m along the {path.length:.3f} m end-effector path"
        if stats["tip_advances"] >= steps:
            raise PlanningError(f"tip-following spent its budget of {steps} advances {where}")
        if cap is not None and cap.passed():
            raise PlanningError(f"tip-following {cap.end('tip-following')} {where}")
        stats["tip_advances"] += 1
        ahead = min(sigma + step, path.length)
        tip, rows, targets = behind(path.at, ahead, 0.0, n, b)
        places = ahead - b - 2 * b * (n - 1 - np.asarray(rows, dtype=float))  # their arclengths [m]
        q = slide(states[-1], tip, rows, targets, b, lim, np.minimum(1.0, places / b), push)
        if space.valid(q) and space.motion(states[-1], q):
            states.append(q)
            sigma, step = ahead, min(STEP, 2.0 * step)
        elif step > STEP / 2**HALVINGS:
            step *= 0.5
        else:
            raise PlanningError(f"tip-following left the margin {1e3 * space.margin:.1f} mm {where}")
    miss = float(np.linalg.norm(spatial_kinematics.forward(states[-1], b)[1] - scenario.goal))
    if miss > ARRIVAL:
        raise PlanningError(f"tip-following ends {1e3 * miss:.1f} mm from the goal (held by the working limit or the "
                            "margin)")
    return _thinned(states, space)


def _thinned(states: list[NDArray], space: Checks) -> list[NDArray]:
    """``states`` with runs merged while the straight motion from the last kept pose stays valid."""
    kept = [states[0]]
    for j in range(2, len(states)):
        if not space.motion(kept[-1], states[j]):
            kept.append(states[j - 1])
    kept.append(states[-1])
    return kept
