"""Tip-following: a joint-space path on which the distal body slides along its end effector's own path.

A fixed-base snake gets through a narrow, curved passage the way its links follow its tip, which
uniform sampling in joint space almost never finds. :func:`follow_tip`: (1) plans the tip's path
(:func:`tip_path`: the shortest path among the obstacles inflated by ``a + margin``, inflated
further as far as a path exists, so that it runs along a passage's middle); (2) advances the tip
``STEP`` at a time, solving bounded least squares that put the end effector and the joint
centres behind it on the path already passed, with clearance rows that outweigh the path;
(3) checks every motion with :func:`tenseg_sim.robot.body.motion_clear`, halving the advance up to
``HALVINGS`` times before giving up with a :class:`~tenseg_sim.errors.PlanningError` (likewise when
its budget of advances is spent, or the plan's wall-time cap passes); (4) thins the configurations
while the motions stay valid.
Registered in :data:`tenseg_sim.motion.motion_planning.PLANNERS` as ``"tip-following"``.

More: the documentation's *The global layer* page (``docs/global-layer.md``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.errors import PlanningError
from tenseg_sim.motion.budget import WallCap
from tenseg_sim.path import planning, visibility
from tenseg_sim.path.grid import Circles, workspace_radius
from tenseg_sim.robot import body, kinematics

#: Advance of the tip per configuration [m].
STEP = 0.005
#: Halvings of the advance before a motion that leaves the margin ends the attempt [-].
HALVINGS = 5
#: The last configuration's end effector is this close to the goal; the closed loop's end-effector
#: task does the rest [m].
ARRIVAL = 0.005
#: Clearance of the tip's path below which the joints are held on it, in triangle heights ``b`` [-].
TIGHT = 3.0
#: Proximal joints left off the path [-].
FREE = 3
#: Weight of the regularisation towards the previous configuration [1/rad], against 1/mm on the path.
REGULARISATION = 1.0
#: Weight of the clearance rows, per millimetre inside the wanted clearance, against 1 on the path.
PUSH = 3.0
#: Clearance the least squares keeps beyond the margin [m].
CUSHION = 0.003


def tip_circles(scenario: Scenario, inflation: float, ends: tuple[NDArray, ...] = ()) -> Circles:
    """The tip's obstacles: each inflated by ``a + inflation``, and the base disk.

    The base disk (radius ``sqrt(a^2 + b^2)`` about joint 1) is inflated by
    ``sqrt(a^2 + b^2) + inflation``, as :func:`tenseg_sim.path.grid.inflated_circles` does. A circle is
    shrunk to 99.9 % of its distance from each point of ``ends`` (start and goal), so that the path
    can leave the one and reach the other.
    """
    r = scenario.robot
    centers = np.vstack((scenario.centers, [[r.b, 0.0]]))
    radii = np.concatenate((scenario.radii + r.a, [2.0 * r.body_radius])) + inflation
    for end in ends:
        radii = np.minimum(radii, 0.999 * np.linalg.norm(centers - end, axis=1))
    labels = tuple(f"obstacles[{j}]" for j in range(len(scenario.obstacles))) + ("base",)
    return Circles(centers, radii, labels)


def tip_path(scenario: Scenario, start: NDArray, margin: float) -> NDArray:
    """The end effector's path from ``start`` to the goal, resampled every millimetre [m].

    The shortest path among :func:`tip_circles` hugs them, and a body following it cuts the inside
    of every bend. So the inflation grows beyond ``margin`` as far as a path still exists (by
    bisection, to within a millimetre, then 80 % of it): in a passage of even width the path then
    runs along its middle.

    Raises:
        PlanningError: No path even with the inflation ``margin``.
    """
    goal, rmax = np.asarray(scenario.goal, dtype=float), workspace_radius(scenario)

    def route(extra: float, ends: tuple[NDArray, ...] = ()) -> visibility.Route:
        return visibility.shortest_path(start, goal, tip_circles(scenario, margin + extra, ends), rmax)

    best = route(0.0, (start, goal))
    lo, hi = 0.0, scenario.robot.body_radius
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        try:
            route(mid, (start, goal))
        except PlanningError:
            hi = mid
        else:
            lo = mid
    if lo > 0.0:
        best = route(0.8 * lo, (start, goal))
    return planning.resample(best.waypoints, 1e-3)


def _behind(path: NDArray, s: NDArray, i: int, point: NDArray, d: float) -> tuple[NDArray, float, int]:
    """The point of ``path`` at chord distance ``d`` before ``point`` (a sample at or after ``i``).

    Returns:
        ``(point, arc length, sample index)``; index -1 where the path is too short.
    """
    dist = np.linalg.norm(path[:i + 1] - point, axis=1)
    far = np.nonzero(dist >= d)[0]
    if not len(far):
        return point, -np.inf, -1
    k = int(far[-1])
    d0, d1 = dist[k], np.linalg.norm(path[k + 1] - point)
    t = (d0 - d) / (d0 - d1) if d0 > d1 else 0.0
    return path[k] + t * (path[k + 1] - path[k]), float(s[k] + t * (s[k + 1] - s[k])), k


def _targets(path: NDArray, s: NDArray, tight: NDArray, sigma: float, n: int, b: float
             ) -> tuple[NDArray, NDArray, NDArray]:
    """Points to pull (index ``n`` the end effector, ``j < n`` joint centre ``j + 1``), targets, weights."""
    i = int(min(np.searchsorted(s, sigma), len(s) - 1))
    point = path[i]
    index, goal, weight = [n], [point], [1.0]
    d = b
    for j in range(n - 1, FREE - 1, -1):
        point, arc, i = _behind(path, s, i, point, d)
        if i < 0:
            break
        index.append(j)
        goal.append(point)
        weight.append(min(1.0, arc / (2.0 * b)) * tight[i])
        d = 2.0 * b
    return np.array(index), np.array(goal), 1e3 * np.array(weight)[:, None]


def _tightness(path: NDArray, scenario: Scenario) -> NDArray:
    """How strongly the joints are held on each path sample [-].

    1 where the tip's clearance from the obstacles is within ``TIGHT b / 2``, falling to 0 at
    ``TIGHT b``: in free space the body need not follow its tip.
    """
    r = scenario.robot
    if not len(scenario.radii):
        return np.zeros(len(path))
    gap = (np.linalg.norm(path[:, None] - scenario.centers[None], axis=2) - scenario.radii - r.a).min(axis=1)
    limit = TIGHT * r.b
    return np.clip(2.0 * (limit - gap) / limit, 0.0, 1.0)


def _solve(q: NDArray, index: NDArray, goal: NDArray, weight: NDArray, scenario: Scenario, want: float) -> NDArray:
    """Bounded least squares: the pulled points on their targets [mm], near ``q``, ``want`` clear.

    The clearance rows, one per link and kind, ``PUSH`` per millimetre that the link comes closer
    than ``want`` to an obstacle or a non-adjacent link, outweigh the path: the body leaves the path
    rather than the margin.
    """
    r = scenario.robot
    n, a, b = q.size, r.a, r.b
    centers, radii = scenario.centers, scenario.radii
    eye = REGULARISATION * np.eye(n)
    cap = 2.0 * want

    def push(x: NDArray) -> tuple[NDArray, NDArray]:
        gaps, grads = body.link_gaps(x, a, b, centers, radii, cap)  # per link and kind: few rows
        near = gaps < want
        return PUSH * 1e3 * np.where(near, want - gaps, 0.0), np.where(near[:, None], -PUSH * 1e3 * grads, 0.0)

    def residual(x: NDArray) -> NDArray:
        joints, ee, _, _ = kinematics.kernel(x, b)
        points = np.vstack((joints, ee[None]))[index]
        return np.concatenate(((weight * (points - goal)).ravel(), REGULARISATION * (x - q), push(x)[0]))

    def jacobian(x: NDArray) -> NDArray:
        _, _, jj, je = kinematics.kernel(x, b)
        return np.vstack(((weight[:, :, None] * np.concatenate((jj, je[None]))[index]).reshape(-1, n), eye, push(x)[1]))

    return least_squares(residual, q, jac=jacobian, bounds=(-r.working_limit, r.working_limit), xtol=1e-8,
                         ftol=1e-8, gtol=1e-8, max_nfev=40).x


def follow_tip(scenario: Scenario, q_from: NDArray, margin: float, steps: int, cap: WallCap | None = None,
               stats: dict | None = None) -> list[NDArray]:
    """Configurations from ``q_from`` sliding the distal body along the tip's path to the goal.

    Args:
        scenario: Robot, obstacles, goal.
        q_from: The configuration to start from [rad], within the working limit.
        margin: Clearance every motion keeps at its checked states, half of it in between [m].
        steps: The work budget: advances of the tip (least-squares solves, halved ones included).
        cap: The plan's wall-time cap, or ``None`` for none.
        stats: Updated in place with ``tip_advances``, the advances made.

    Returns:
        The thinned waypoints, the first ``q_from`` and the last with the end effector on the goal.

    Raises:
        PlanningError: No tip path, a motion along it that is not clear, the budget spent or the
            cap passed (with the arc length reached).
    """
    stats = {} if stats is None else stats
    r = scenario.robot
    n, a, b = r.segments, r.a, r.b
    path = tip_path(scenario, kinematics.forward(q_from, b)[1], margin)
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))))
    tight = _tightness(path, scenario)
    states, sigma, step = [np.asarray(q_from, dtype=float)], 0.0, STEP
    stats["tip_advances"] = 0
    while sigma < s[-1]:
        where = f"{sigma:.3f} m along the {s[-1]:.3f} m tip path"
        if stats["tip_advances"] >= steps:
            raise PlanningError(f"tip-following spent its budget of {steps} advances {where}")
        if cap is not None and cap.passed():
            raise PlanningError(f"tip-following {cap.end('tip-following')} {where}")
        stats["tip_advances"] += 1
        ahead = min(sigma + step, s[-1])
        q = _solve(states[-1], *_targets(path, s, tight, ahead, n, b), scenario, margin + CUSHION)
        if body.motion_clear(states[-1], q, a, b, scenario.centers, scenario.radii, margin, margin):
            states.append(q)
            sigma, step = ahead, min(STEP, 2.0 * step)
        elif step > STEP / 2**HALVINGS:
            step *= 0.5  # a joint entering the path can swing the chain: follow it in smaller steps
        else:
            raise PlanningError(f"tip-following left the margin {1e3 * margin:.1f} mm {sigma:.3f} m along the "
                                f"{s[-1]:.3f} m tip path")
    miss = float(np.linalg.norm(kinematics.forward(states[-1], b)[1] - scenario.goal))
    if miss > ARRIVAL:
        raise PlanningError(f"tip-following ends {1e3 * miss:.1f} mm from the goal (held by the working limit or "
                            f"the margin)")
    return _thinned(states, scenario, margin)


def _thinned(states: list[NDArray], scenario: Scenario, margin: float) -> list[NDArray]:
    """``states`` with runs merged while the straight motion from the last kept state stays valid."""
    r = scenario.robot
    kept = [states[0]]
    for j in range(2, len(states)):
        if not body.motion_clear(kept[-1], states[j], r.a, r.b, scenario.centers, scenario.radii, margin, margin):
            kept.append(states[j - 1])
    kept.append(states[-1])
    return kept
