"""OMPL's side of a joint-space plan, for the planar and the spatial chain alike.

A :class:`Space` (the scene's validity and motion checks, counted) becomes OMPL's problem in the box
of the working limit (:func:`ompl_setup`); :func:`ompl_search` runs a planner of
:data:`OMPL_PLANNERS` with restarts of growing budgets (motions checked) and shortcuts its path;
:func:`seed_ompl` restarts OMPL's process-wide seed generator, so that a plan repeats in any
process. States are allocated with ``space.allocState()``; the validity checker returns a Python
``bool``.

More: the documentation's *The global layer* page (``docs/global-layer.md``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from tenseg_sim.errors import PlanningError
from tenseg_sim.motion.budget import WallCap

ou.setLogLevel(ou.LOG_WARN)

#: OMPL's planner classes by name. Not PRM: it grows its roadmap in a thread of its own that calls the Python
#: validity checker while the solving thread holds the interpreter lock, and waits for it for ever.
OMPL_PLANNERS = {"rrtconnect": og.RRTConnect, "bkpiece": og.BKPIECE1, "kpiece": og.KPIECE1, "bitstar": og.BITstar}


class Space(Protocol):
    """The scene as OMPL sees it (``motion_planning``'s planar space, ``spatial_motion.SpatialSpace``).

    Attributes:
        n: Number of joints.
        q_max: The working limit [rad].
        margin: Clearance every checked state keeps [m].
        goal: The end-effector goal [m].
        states: Validity checks so far.
        motions: Motion checks so far.
    """

    n: int
    q_max: float
    margin: float
    goal: NDArray
    states: int
    motions: int

    def valid(self, q: NDArray) -> bool:
        """Whether ``q`` is within the working limit and keeps the margin."""

    def motion(self, q1: NDArray, q2: NDArray) -> bool:
        """Whether the straight motion ``q1 -> q2`` is clear (conservative advancement)."""

    def end_effector(self, q: NDArray) -> NDArray:
        """The end effector of ``q`` [m]."""


def state_vector(state, n: int) -> NDArray:
    """The first ``n`` coordinates of an OMPL state as an array [rad]."""
    return np.fromiter((state[i] for i in range(n)), dtype=float, count=n)


class _Validator(ob.MotionValidator):
    """OMPL motion validator calling :meth:`Space.motion` (conservative advancement)."""

    def __init__(self, si: ob.SpaceInformation, space: Space) -> None:
        super().__init__(si)
        self.space = space

    def checkMotion(self, s1, s2, *last_valid) -> bool:  # noqa: N802 - OMPL's name
        """Whether the straight motion between two states is valid."""
        return self.space.motion(state_vector(s1, self.space.n), state_vector(s2, self.space.n))


@dataclass
class OmplRun:
    """What the OMPL searches of one plan share.

    The checks, the planner (:data:`OMPL_PLANNERS`), the shortcutting's budget (motions checked), the
    plan's record and its wall-time cap.
    """

    space: Space
    planner: str
    simplify: int
    stats: dict
    cap: WallCap

    def until(self, motions: int) -> tuple[ob.PlannerTerminationCondition, list[bool]]:
        """OMPL's termination: ``motions`` more motions checked (the budget) or the cap; whether the cap ended it."""
        limit, capped = self.space.motions + motions, [False]

        def done() -> bool:
            capped[0] = self.space.motions < limit and self.cap.passed()
            return self.space.motions >= limit or capped[0]

        return ob.PlannerTerminationCondition(done), capped


def seed_ompl(seed: int) -> None:
    """Restart OMPL's seed generator from ``seed`` (module docstring); OMPL's error that it restarts is muted."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed % (2**31 - 1) + 1)  # 0 would be ignored
    ou.setLogLevel(level)


def ompl_setup(space: Space, q_from: NDArray, goals: list[NDArray], planner: str) -> tuple[og.SimpleSetup, _Validator]:
    """OMPL's problem: the joint box, the checks, the start and the goal configurations, and the planner."""
    n = space.n
    states = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    bounds.setLow(-space.q_max)
    bounds.setHigh(space.q_max)
    states.setBounds(bounds)
    setup = og.SimpleSetup(states)
    setup.setStateValidityChecker(lambda s: space.valid(state_vector(s, n)))
    si = setup.getSpaceInformation()
    validator = _Validator(si, space)
    si.setMotionValidator(validator)
    start = states.allocState()
    for i in range(n):
        start[i] = q_from[i]
    setup.setStartState(start)
    goal = ob.GoalStates(si)
    for q in goals:
        g = states.allocState()
        for i in range(n):
            g[i] = q[i]
        goal.addState(g)
    setup.setGoal(goal)
    setup.setPlanner(OMPL_PLANNERS[planner](si))
    return setup, validator


def ompl_search(run: OmplRun, q_from: NDArray, goals: list[NDArray], budgets: list[int], seed: int) -> list[NDArray]:
    """OMPL's searches, each from fresh trees with its budget (motions checked), then shortcutting; the waypoints."""
    space, stats = run.space, run.stats
    seed_ompl(seed)  # before the planner, its sampler and the shortcutting exist
    setup, _validator = ompl_setup(space, q_from, goals, run.planner)  # the validator is kept alive here
    t = time.perf_counter()
    for k, budget in enumerate(budgets):
        if k:
            setup.clear()  # fresh trees: the start and goals stay
        until, capped = run.until(budget)
        setup.solve(until)
        if setup.haveExactSolutionPath() or capped[0]:
            break
    stats["search_s"] = stats.get("search_s", 0.0) + time.perf_counter() - t
    stats["searches"] = stats.get("searches", 0) + k + 1
    if not setup.haveExactSolutionPath():
        raise PlanningError(_no_path(run, setup, budgets, k + 1, len(goals), capped[0]))
    t = time.perf_counter()
    until, capped = run.until(run.simplify)
    setup.simplifySolution(until)
    if capped[0]:
        run.cap.end("shortcutting")
    stats["simplify_s"] = stats.get("simplify_s", 0.0) + time.perf_counter() - t
    result = setup.getSolutionPath()
    return [state_vector(result.getState(k), space.n) for k in range(result.getStateCount())]


def _no_path(run: OmplRun, setup: og.SimpleSetup, budgets: list[int], searched: int, goals: int, capped: bool) -> str:
    """What a failed series of searches says: budgets, work done, what ended it, the nearest explored state."""
    space = run.space
    nearest = ""
    if setup.haveSolutionPath():  # approximate: up to the explored state nearest a goal configuration
        approximate = setup.getSolutionPath()
        last = state_vector(approximate.getState(approximate.getStateCount() - 1), space.n)
        gap = np.linalg.norm(space.end_effector(last) - space.goal)
        nearest = f"; the explored state nearest a goal configuration puts the end effector {gap:.3f} m from it"
    tries = ", ".join(f"{b:d}" for b in budgets)
    searches = f"{len(budgets)} searches" if len(budgets) > 1 else "1 search"
    searches = f"{searched} of {searches}" if capped else searches
    ended = f", {run.cap.end(f'{run.planner} search')}" if capped else ""
    return (f"OMPL {run.planner} found no joint-space path in {searches} of {tries} motions checked{ended} "
            f"({space.states} states and {space.motions} motions checked in all, {goals} goal configurations, "
            f"margin {1e3 * space.margin:.1f} mm){nearest}")
