"""Whole-body joint-space planning for the spatial chain: the global layer in 3D.

:func:`plan_spatial_motion` is :func:`tenseg_sim.motion.motion_planning.plan_motion` for a
:class:`~tenseg_sim.config.spatial_scenario.SpatialScenario`: the planners ``settings.planners``
names, in order. ``tip-following`` slides the distal body along behind its tip on the end-effector
path it is given (:mod:`tenseg_sim.motion.spatial_tip_following`); OMPL's RRT-Connect (or another
OMPL planner) searches the box of every hinge's working limit, from the pose to plan from to
several goal configurations (:mod:`tenseg_sim.motion.spatial_goals`). A state is valid when every
link keeps ``margin`` from every obstacle and links two or more apart keep it from each other
(exact triangle distances), a straight motion when conservative advancement
(:func:`.spatial_advance.motion_clear`) proves that every state in between keeps ``margin / 2``;
both planners and OMPL's shortcutting use these checks.

Budgets count work (motions checked: ``settings.motions``, ``attempts``, ``growth``,
``simplify``), ``settings.wall_cap`` only guards (:mod:`tenseg_sim.motion.budget`); OMPL's seed
generator restarts from the plan's seed before each planner is made, so a plan repeats. The
OMPL problem, its seeding and its termination are :mod:`tenseg_sim.motion.ompl_search`'s, as the planar
planner's.

Documentation: *The global layer*, *In 3D* (``docs/global-layer.md``).
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.settings import MotionPlannerSettings
from tenseg_sim.config.spatial_scenario import SpatialScenario
from tenseg_sim.errors import PlanningError, ScenarioError
from tenseg_sim.motion import spatial_advance, spatial_tip_following
from tenseg_sim.motion.budget import WallCap
from tenseg_sim.motion.motion_planning import LIMIT_TOLERANCE, JointPath
from tenseg_sim.motion.ompl_search import OMPL_PLANNERS, OmplRun, ompl_search
from tenseg_sim.motion.spatial_goals import SpatialGoals
from tenseg_sim.robot import spatial_kinematics

#: The name of tip-following in ``motion.planners`` (as the planar registry's).
TIP_FOLLOWING = "tip-following"
#: Smallest margin a plan from a pose inside the setting's margin keeps [m].
MIN_MARGIN = 1e-4


class SpatialSpace:
    """The spatial scene as OMPL sees it: validity and motion checks at ``margin``, counted.

    Args:
        scenario: Robot and obstacles.
        margin: Clearance every checked state keeps [m] (half of it in between).

    Attributes:
        states: Validity checks so far.
        motions: Motion checks so far.
    """

    def __init__(self, scenario: SpatialScenario, margin: float) -> None:
        r = scenario.robot
        self.a, self.b, self.n, self.q_max = float(r.a), float(r.b), r.segments, r.working_limit
        self.obstacles = scenario.arrays()
        self.goal = np.asarray(scenario.goal, dtype=float)
        self.margin = margin
        self.states = self.motions = 0

    def valid(self, q: NDArray) -> bool:
        """Whether ``q`` is within the working limit and keeps the margin (exact)."""
        self.states += 1
        if np.abs(q).max() > self.q_max:
            return False
        obstacle, itself = spatial_advance.clearances(q, self.a, self.b, *self.obstacles, self.margin)
        return bool(obstacle >= self.margin and itself >= self.margin)

    def motion(self, q1: NDArray, q2: NDArray) -> bool:
        """Whether the straight motion ``q1 -> q2`` keeps the margin at its checked states, half of it between."""
        self.motions += 1
        return bool(spatial_advance.motion_clear(q1, q2, self.a, self.b, *self.obstacles, self.margin))

    def end_effector(self, q: NDArray) -> NDArray:
        """The end effector of ``q`` [m]."""
        return spatial_kinematics.forward(q, self.b)[1]


def path_clear(scenario: SpatialScenario, waypoints: NDArray, margin: float) -> bool:
    """Whether a joint path (a witness) keeps ``margin`` at its waypoints and ``margin / 2`` along every edge.

    Args:
        scenario: Robot and obstacles.
        waypoints: Configurations, shape (k, n) [rad]; straight motions in between.
        margin: Clearance [m].
    """
    space = SpatialSpace(scenario, margin)
    q = np.asarray(waypoints, dtype=float)
    return all(space.valid(p) for p in q) and all(space.motion(p1, p2) for p1, p2 in zip(q[:-1], q[1:], strict=True))


def plan_spatial_motion(scenario: SpatialScenario, q_from: NDArray, settings: MotionPlannerSettings, seed: int = 0,
                        stats: dict | None = None, tip_path: NDArray | None = None) -> JointPath:
    """A valid joint-space path from ``q_from`` to a configuration with the end effector on the goal.

    Args:
        scenario: Robot, obstacles, goal.
        q_from: The pose to plan from [rad]; it may lie inside the margin (the current pose): the
            plan then keeps 0.9 of its clearance, at least :data:`MIN_MARGIN`.
        settings: Planners, budgets, margin, goal configurations, wall-time cap (``[motion]``).
        seed: Seed of OMPL and of the goal configurations' random starts
            (:func:`tenseg_sim.motion.budget.plan_seed`).
        stats: Filled in place with what the planner did, also when it fails (``JointPath.stats``).
        tip_path: The end-effector path tip-following slides along, shape (k, 3) [m], ending on the
            goal; ``None``: tip-following has none and fails.

    Returns:
        The :class:`~tenseg_sim.motion.motion_planning.JointPath`: waypoints from ``q_from`` to a
        goal configuration (end effector within :data:`.spatial_goals.ON_GOAL`; within
        :data:`.spatial_tip_following.ARRIVAL` where tip-following planned, ``stats["planner"]``),
        ``length`` the largest travel of a body point (``sum_s |dq_s| max_i L[s, i]``) [m].

    Raises:
        ScenarioError: ``settings.planners`` names neither ``tip-following`` nor an OMPL planner.
        PlanningError: ``q_from`` lies beyond the working limit, no clear goal configuration was
            found, or no path within the work budgets or the wall-time cap (the message says which).
    """
    t0 = time.perf_counter()
    cap = WallCap(settings.wall_cap)
    planners = [name for name in settings.planners if name in (TIP_FOLLOWING, *OMPL_PLANNERS)]
    if not planners:
        raise ScenarioError("motion.planners", f"names no planner for a spatial scenario (allowed: "
                                               f"{', '.join((TIP_FOLLOWING, *OMPL_PLANNERS))}), got "
                                               f"{list(settings.planners)}")
    q_from = _within_limit(np.asarray(q_from, dtype=float), scenario.robot.working_limit)
    space = SpatialSpace(scenario, settings.margin)
    obstacle, itself = spatial_advance.clearances(q_from, space.a, space.b, *space.obstacles, np.inf)
    space.margin = max(MIN_MARGIN, min(settings.margin, 0.9 * obstacle, 0.9 * itself))
    stats = {} if stats is None else stats
    stats.update(margin=space.margin, seed=seed, wall_capped="")
    search = SpatialGoals(scenario, space.margin, [q_from, np.asarray(scenario.start, dtype=float)], seed)
    failures, goals = [], None
    for planner in planners:
        try:
            if planner == TIP_FOLLOWING:
                waypoints = _tip_following(scenario, q_from, tip_path, space, settings, cap, stats)
            else:
                goals = _goals(search, settings.goals, stats) if goals is None else goals
                waypoints = _planned(OmplRun(space, planner, settings.simplify, stats, cap), q_from, search, goals,
                                     settings, seed)
        except PlanningError as exc:
            failures.append(f"{TIP_FOLLOWING}: {exc}" if planner == TIP_FOLLOWING else str(exc))
            stats[planner.replace("-", "_")] = str(exc)
            continue
        finally:
            stats.update(states_checked=space.states, motions_checked=space.motions, wall_capped=cap.ended)
        stats["planner"] = planner
        return _path(waypoints, space, stats, t0)
    raise PlanningError("; then ".join(failures))


def _tip_following(scenario: SpatialScenario, q_from: NDArray, tip_path: NDArray | None, space: SpatialSpace,
                   settings: MotionPlannerSettings, cap: WallCap, stats: dict) -> list[NDArray]:
    """Tip-following's poses along ``tip_path``, within ``settings.tip_steps`` advances."""
    if tip_path is None or len(tip_path) < 2:
        raise PlanningError("no end-effector path to follow")
    t = time.perf_counter()
    try:
        return spatial_tip_following.follow_tip(scenario, q_from, tip_path, space, settings.tip_steps, cap, stats)
    finally:
        stats["tip_following_s"] = time.perf_counter() - t


def _within_limit(q: NDArray, q_max: float) -> NDArray:
    """``q`` clipped to the working limit, which it may exceed by rounding only."""
    excess = float(np.abs(q).max()) - q_max
    if excess > LIMIT_TOLERANCE:
        raise PlanningError(f"the pose to plan from lies {excess:.3g} rad beyond the working limit {q_max:.4f} rad")
    return np.clip(q, -q_max, q_max)


def _goals(search: SpatialGoals, count: int, stats: dict) -> list[NDArray]:
    """The first ``count`` goal configurations; a :class:`PlanningError` naming the blocker where none is found."""
    t = time.perf_counter()
    goals = search.take(count)
    stats.update(goal_configurations=len(goals), goal_search_s=time.perf_counter() - t)
    if not goals:
        raise PlanningError(f"no goal configurations: no pose within the working limit puts the end effector on "
                            f"the goal {search.goal.tolist()} with {1e3 * search.margin:.1f} mm of clearance; "
                            f"{len(search.tried)} starts tried, blocked by {search.blocker()} "
                            f"(searched {stats['goal_search_s']:.2f} s)")
    return goals


def _planned(run: OmplRun, q_from: NDArray, search: SpatialGoals, goals: list[NDArray],
             settings: MotionPlannerSettings, seed: int) -> list[NDArray]:
    """Searches with growing budgets, then one more towards ``settings.goals`` further goal configurations."""
    budgets = [round(settings.motions * settings.growth**k) for k in range(settings.attempts)]
    try:
        return ompl_search(run, q_from, goals, budgets, seed)
    except PlanningError as exc:
        if run.cap.ended:
            raise
        failure = str(exc)
    t = time.perf_counter()
    more = search.take(settings.goals)
    run.stats["goal_search_s"] += time.perf_counter() - t
    run.stats["goal_configurations"] += len(more)
    if not more:
        raise PlanningError(f"{failure}; no further goal configuration found")
    try:
        return ompl_search(run, q_from, search.found, [round(budgets[-1] * settings.growth)], seed + 1)
    except PlanningError as exc:
        raise PlanningError(f"{failure}; then with {len(more)} more goal configurations: {exc}") from None


def _path(waypoints: list[NDArray], space: SpatialSpace, stats: dict, t0: float) -> JointPath:
    """The :class:`JointPath` through ``waypoints``, planned since ``t0``."""
    array = np.array(waypoints)
    lever = spatial_advance.levers(space.n, space.a, space.b).max(axis=1)
    length = float(np.abs(np.diff(array, axis=0)).sum(axis=0) @ lever)
    ee = spatial_kinematics.forward(array[-1], space.b)[1]
    stats["goal_error"] = float(np.linalg.norm(ee - space.goal))
    return JointPath(array, length, time.perf_counter() - t0, stats)
