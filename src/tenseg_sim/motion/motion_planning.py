"""Whole-body motion planning in joint space: the global layer over the paper's local method.

:func:`plan_motion` searches a joint-space path from a configuration to one of several goal
configurations (:func:`goal_configurations`, by :mod:`tenseg_sim.robot.inverse_kinematics`) with the
registered planners that ``settings.planners`` names, in order (:data:`PLANNERS`, one class each:
``"tip-following"``, :mod:`tenseg_sim.motion.tip_following`, the OMPL planners ``"rrtconnect"``,
``"bkpiece"``, ``"kpiece"``, ``"bitstar"``, and ``"gate-passing"``,
:mod:`tenseg_sim.motion.gate_passing`). A configuration is valid when every link
keeps ``margin`` from every obstacle and non-adjacent links keep it from each other (exact link
shapes); a motion between two is checked by conservative advancement
(:func:`tenseg_sim.robot.body.motion_clear`), so a valid edge keeps at least ``margin / 2``
throughout. OMPL searches restart with growing budgets and, last, towards further goal
configurations; for short chains :func:`tenseg_sim.motion.feasibility.certify` may prove the task
infeasible. A plan is never executed open-loop: the closed loop tracks it with the safety rows on.

Budgets count work (motions checked, tip advances) and the wall-time cap only guards
(:mod:`tenseg_sim.motion.budget`). OMPL draws every seed of its samplers and shortcutting from one
process-wide generator; :func:`~tenseg_sim.motion.ompl_search.ompl_search` (OMPL's side of a plan)
restarts that generator from the plan's seed just before it makes the planner, so a plan repeats in
any process, after any other run.

More: the documentation's *The global layer* page (``docs/global-layer.md``).
"""

from __future__ import annotations

import abc
import time
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.scenario import Robot, Scenario
from tenseg_sim.config.settings import MotionPlannerSettings
from tenseg_sim.errors import PlanningError, ScenarioError
from tenseg_sim.motion import feasibility, gate_passing, tip_following
from tenseg_sim.motion.budget import WallCap
from tenseg_sim.motion.ompl_search import OMPL_PLANNERS, OmplRun, ompl_search
from tenseg_sim.robot import body, inverse_kinematics, kinematics

#: Rounding by which a pose held at the working limit may exceed it [rad].
LIMIT_TOLERANCE = 1e-9

@dataclass(frozen=True)
class JointPath:
    """A planned joint-space path.

    Attributes:
        waypoints: Configurations, shape (k, n) [rad]; straight motions in between.
        length: Largest travel of a body point along it, ``sum_s |dq_s| R_s`` summed [m].
        time_s: Wall time of the search and the shortcutting [s].
        stats: What the planner did (seed, states and motions checked, tip advances, goal
            configurations, what the wall-time cap ended, ...).
    """

    waypoints: NDArray
    length: float
    time_s: float
    stats: dict = field(default_factory=dict)


class _Space:
    """The scene as OMPL sees it: validity and motion checks, counted."""

    def __init__(self, scenario: Scenario, margin: float, usable: NDArray | None = None) -> None:
        r = scenario.robot
        self.a, self.b, self.centers, self.radii = r.a, r.b, scenario.centers, scenario.radii
        self.margin, self.q_max, self.n = margin, r.working_limit, r.segments
        self.usable = np.full(r.segments, r.working_limit) if usable is None else np.minimum(usable, r.working_limit)
        self.goal = np.asarray(scenario.goal, dtype=float)
        self.states = self.motions = 0

    def valid(self, q: NDArray) -> bool:
        self.states += 1
        if np.any(np.abs(q) > self.usable):
            return False
        obstacle, itself = body.configuration_clearance(q, self.a, self.b, self.centers, self.radii, self.margin)
        return bool(obstacle >= self.margin and itself >= self.margin)

    def motion(self, q1: NDArray, q2: NDArray) -> bool:
        self.motions += 1
        return bool(body.motion_clear(q1, q2, self.a, self.b, self.centers, self.radii, self.margin, self.margin))

    def end_effector(self, q: NDArray) -> NDArray:
        """The end effector of ``q`` [m]."""
        return kinematics.forward(q, self.b)[1]


def goal_configurations(scenario: Scenario, settings: MotionPlannerSettings, seed: int = 0,
                        near: NDArray | None = None, within: NDArray | None = None
                        ) -> inverse_kinematics.ClearConfigurations:
    """The search of valid configurations that put the end effector on the goal, drawn on demand.

    Args:
        scenario: Robot, obstacles, goal.
        settings: The margin.
        seed: Seed of the random starts.
        near: A configuration to start from first (e.g. the current pose) [rad].
        within: The largest ``|q|`` of each joint a goal configuration may have (the plan's usable range) [rad].

    Returns:
        The :class:`~tenseg_sim.robot.inverse_kinematics.ClearConfigurations` search: its ``take(k)``
        gives up to ``k`` further configurations.
    """
    r = scenario.robot
    first = ([near] if near is not None else []) + [np.asarray(scenario.start, dtype=float)]
    return inverse_kinematics.ClearConfigurations(np.asarray(scenario.goal, dtype=float), r.segments, r.a, r.b,
                                                  r.working_limit, scenario.centers, scenario.radii,
                                                  settings.margin, first, seed, within)


def plan_motion(scenario: Scenario, q_from: NDArray, settings: MotionPlannerSettings, seed: int = 0,
                stats: dict | None = None, usable: NDArray | None = None) -> JointPath:
    """A valid joint-space path from ``q_from`` to the goal (see the module docstring).

    The path ends on the goal (within 0.1 mm) when OMPL planned it, within
    :data:`tenseg_sim.motion.tip_following.ARRIVAL` when tip-following did (``stats["planner"]``).

    Args:
        scenario: Robot, obstacles, goal.
        q_from: The configuration to plan from [rad] (its margin may be violated: it is the
            current pose; the first motion must still leave it validly).
        settings: Planner, budgets, margin, goal configurations, wall-time cap.
        seed: Seed of OMPL's sampler and shortcutting and of the goal search
            (:func:`tenseg_sim.motion.budget.plan_seed`).
        stats: Filled in place with what the planners did, also when they fail (``JointPath.stats``).
        usable: The largest ``|q|`` of each hinge the path keeps [rad] (default the working limit;
            :func:`tenseg_sim.motion.strategy.planning_range`), widened to ``q_from``'s where it lies beyond.
            The range is a box, so a path whose waypoints keep it keeps it throughout.

    Raises:
        PlanningError: Tip-following failed and OMPL found no goal configuration, or no path
            within its work budget or the wall-time cap; the message says what was tried, what
            ended it, and whether the task is proven infeasible (:mod:`tenseg_sim.motion.feasibility`).
    """
    t0 = time.perf_counter()
    cap = WallCap(settings.wall_cap)
    r = scenario.robot
    planners = [planner_named(name) for name in settings.planners]
    space = _Space(scenario, settings.margin, None if usable is None else np.maximum(usable, np.abs(q_from)))
    excess = float(np.abs(q_from).max()) - space.q_max
    if excess > LIMIT_TOLERANCE:
        raise PlanningError(f"the pose to plan from lies {excess:.3g} rad beyond the working limit "
                            f"{space.q_max:.4f} rad")
    q_from = np.clip(q_from, -space.q_max, space.q_max)  # a reference held at a limit may exceed it by rounding
    # the current pose may lie inside the plan's margin: plan with the margin it has, at most the setting's
    obstacle, itself = body.configuration_clearance(q_from, r.a, r.b, scenario.centers, scenario.radii, np.inf)
    space.margin = max(1e-4, min(settings.margin, 0.9 * obstacle, 0.9 * itself))
    stats = {} if stats is None else stats
    stats.update(margin=space.margin, seed=seed, wall_capped="")
    failures: list[tuple[str, str]] = []
    for planner in planners:
        try:
            return _path(_kept(planner.plan(scenario, q_from, space, settings, seed, stats, cap), space), r, stats, t0)
        except PlanningError as exc:
            failures.append((planner.name, str(exc)))
            stats[planner.name.replace("-", "_")] = str(exc)
        finally:
            stats["wall_capped"] = cap.ended
    raise PlanningError("; then ".join(f"{name}: {why}" for name, why in failures))  # in the order tried


def _kept(waypoints: list[NDArray], space: _Space) -> list[NDArray]:
    """The waypoints, if every one keeps the space's usable range (OMPL's do: its validity check)."""
    for k, q in enumerate(waypoints[1:], start=1):
        over = np.abs(q) - space.usable
        if over.max() > LIMIT_TOLERANCE:
            i = int(np.argmax(over))
            raise PlanningError(f"waypoint {k} takes hinge {i + 1} to {abs(q[i]):.4f} rad, beyond its usable range "
                                f"{space.usable[i]:.4f} rad (the authority limit at the step bound's speed)")
    return waypoints


class JointPlanner(abc.ABC):
    """A joint-space planner of :data:`PLANNERS`: one way from a pose to the goal, or a :class:`PlanningError`."""

    name: ClassVar[str] = ""

    @abc.abstractmethod
    def plan(self, scenario: Scenario, q_from: NDArray, space: _Space, settings: MotionPlannerSettings, seed: int,
             stats: dict, cap: WallCap) -> list[NDArray]:
        """Waypoints from ``q_from`` [rad] whose straight motions pass ``space``'s motion check.

        Args:
            scenario: Robot, obstacles, goal.
            q_from: The pose to plan from, within the working limit [rad].
            space: The validity and motion checks at the plan's margin.
            settings: Budgets and goal configurations.
            seed: Seed of any random draw.
            stats: What the planner did, updated in place (``stats["planner"]`` names the one that planned).
            cap: The plan's wall-time cap.

        Raises:
            PlanningError: No path; the message says what was tried and what ended it.
        """


class TipFollowing(JointPlanner):
    """No sampling: the distal body slides along the tip's own path (:func:`.tip_following.follow_tip`)."""

    name = "tip-following"

    def plan(self, scenario: Scenario, q_from: NDArray, space: _Space, settings: MotionPlannerSettings, seed: int,
             stats: dict, cap: WallCap) -> list[NDArray]:
        """The tip-following waypoints, within ``settings.tip_steps`` advances."""
        waypoints = tip_following.follow_tip(scenario, q_from, space.margin, settings.tip_steps, cap, stats)
        stats["planner"] = self.name
        return waypoints


class Ompl(JointPlanner):
    """An OMPL planner towards goal configurations, restarted with growing budgets (module docstring)."""

    def __init__(self, name: str) -> None:
        self.name = name

    def plan(self, scenario: Scenario, q_from: NDArray, space: _Space, settings: MotionPlannerSettings, seed: int,
             stats: dict, cap: WallCap) -> list[NDArray]:
        """OMPL's path to one of the goal configurations, shortcut; an infeasibility proof where it fails."""
        t0 = time.perf_counter()
        search = goal_configurations(scenario, settings, seed, near=q_from, within=space.usable)
        goals = search.take(settings.goals)
        stats.update(planner=self.name, goal_configurations=len(goals), goal_search_s=time.perf_counter() - t0)
        if not goals:
            tried = search.tried
            raise PlanningError(f"no configuration within the usable range puts the end effector on the goal "
                                f"{list(scenario.goal)} with {1e3 * settings.margin:g} mm of clearance: the best of "
                                f"{len(tried)} attempts comes too close to {inverse_kinematics.blocker(tried)} "
                                f"(searched {stats['goal_search_s']:.2f} s)")
        budgets = _budgets(settings)
        run = OmplRun(space, self.name, settings.simplify, stats, cap)
        try:
            path = ompl_search(run, q_from, goals, budgets, seed)
        except PlanningError as exc:
            path, failure = _widened(run, q_from, search, round(budgets[-1] * settings.growth), settings, str(exc),
                                     seed + 1)
            if path is None:
                proof = feasibility.certify(scenario, q_from, space.margin, tip_following.ARRIVAL)
                if proof is not None and proof.infeasible:
                    failure = f"{proof}: {feasibility.INFEASIBLE} at this margin; {failure}"
                raise PlanningError(failure) from None
        stats.update(states_checked=space.states, motions_checked=space.motions)
        return path


class GatePassing(JointPlanner):
    """Through the gate between joint 1 and an obstacle, proximal joints first, then RRT-Connect.

    See :mod:`tenseg_sim.motion.gate_passing`.
    """

    name = "gate-passing"

    def plan(self, scenario: Scenario, q_from: NDArray, space: _Space, settings: MotionPlannerSettings, seed: int,
             stats: dict, cap: WallCap) -> list[NDArray]:
        """The keyframes through the first gate that lets the body across, then RRT-Connect to the goal."""
        gates = gate_passing.gates(scenario, q_from)
        if not gates:
            raise PlanningError("no obstacle's line from joint 1 has the end effector and the goal on opposite sides")
        run = OmplRun(space, "rrtconnect", settings.simplify, stats, cap)
        failures = []
        for j in gates:
            try:
                frames = gate_passing.keyframes(scenario, q_from, j, space.margin, seed, cap)
                path = _joined(frames, run, settings, seed, f"gate passing through obstacles[{j}]")
                goals = goal_configurations(scenario, settings, seed, frames[-1], space.usable).take(settings.goals)
                if not goals:
                    raise PlanningError(f"gate passing through obstacles[{j}]: no goal configuration keeps the margin")
                path += _tail(run, frames[-1], goals, settings, seed, f"gate passing through obstacles[{j}]")
            except PlanningError as exc:
                failures.append(str(exc))
                continue
            stats.update(planner=self.name, gate=f"obstacles[{j}]", keyframes=len(frames) - 1)
            return path
        raise PlanningError("; ".join(failures))


def _joined(frames: list[NDArray], run: OmplRun, settings: MotionPlannerSettings, seed: int, what: str
            ) -> list[NDArray]:
    """The keyframes, OMPL's path (restarts of growing budgets) between two whose straight motion fails the check."""
    path = frames[:1]
    for k, q in enumerate(frames[1:], start=1):
        if run.space.motion(path[-1], q):
            path.append(q)
            continue
        try:
            path += ompl_search(run, path[-1], [q], _budgets(settings), seed)[1:]
        except PlanningError as exc:
            raise PlanningError(f"{what}: from keyframe {k - 1} to {k}: {exc}") from None
    return path


def _tail(run: OmplRun, q_from: NDArray, goals: list[NDArray], settings: MotionPlannerSettings, seed: int,
          what: str) -> list[NDArray]:
    """OMPL's path from the last keyframe to the goal configurations, without its first state."""
    try:
        return ompl_search(run, q_from, goals, _budgets(settings), seed)[1:]
    except PlanningError as exc:
        raise PlanningError(f"{what}: from the last keyframe to the goal: {exc}") from None


#: Joint-space planners by name (``motion.planners`` lists those to try, in order).
PLANNERS: dict[str, JointPlanner] = {p.name: p for p in (TipFollowing(), *(Ompl(name) for name in OMPL_PLANNERS),
                                                         GatePassing())}


def planner_named(name: str) -> JointPlanner:
    """The registered joint-space planner ``name``.

    Raises:
        ScenarioError: No such planner (``motion.planners``, listing the registered ones).
    """
    if name not in PLANNERS:
        raise ScenarioError("motion.planners", f"unknown planner {name!r}; allowed: {', '.join(PLANNERS)}")
    return PLANNERS[name]


def _widened(run: OmplRun, q_from: NDArray, search: inverse_kinematics.ClearConfigurations, budget: int,
             settings: MotionPlannerSettings, failure: str, seed: int) -> tuple[list[NDArray] | None, str]:
    """One more restart, ``budget`` motions checked, towards ``settings.goals`` further goal configurations too.

    The first configurations found start from the current pose and the start pose, so they tend
    to lie in one homotopy class of the body among the obstacles, which may be one the body cannot
    reach; the further ones start from uniform curls and random poses.

    Returns:
        The waypoints, or ``None`` and what every search said.
    """
    t = time.perf_counter()
    more = search.take(settings.goals)
    run.stats["goal_search_s"] += time.perf_counter() - t
    if not more:
        return None, f"{failure}; no further goal configuration found"
    run.stats["goal_configurations"] += len(more)
    try:
        return ompl_search(run, q_from, search.found, [budget], seed), ""
    except PlanningError as exc:
        return None, f"{failure}; then with {len(more)} more: {exc}"


def _budgets(settings: MotionPlannerSettings) -> list[int]:
    """The motions checked by each of OMPL's restarts, growing."""
    return [round(settings.motions * settings.growth**k) for k in range(settings.attempts)]


def _path(waypoints: list[NDArray], robot: Robot, stats: dict, t0: float) -> JointPath:
    """The :class:`JointPath` through ``waypoints``, planned since ``t0``."""
    array = np.array(waypoints)
    length = float(sum(np.abs(np.diff(array, axis=0)) @ body.levers(robot.segments, robot.a, robot.b)))
    return JointPath(array, length, time.perf_counter() - t0, stats)
