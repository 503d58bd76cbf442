"""Fill numba's on-disk cache before the first run: every kernel compiled by running tiny problems.

Every kernel of the package is ``@numba.njit(cache=True)``: the first process that calls one with
a new argument type compiles it (seconds each; about 20 s for a ``global`` run on an idle 2-core
machine) and saves it; later processes load it (well under a second for all). :func:`warm_up`
runs the code paths a run can take on a three-segment scenario, the same calls with the same
argument types as a real run: the end-effector planner (every grid method), a short closed-loop
run with every shipped preset (the rollout, the step rows, every QP solver), and the joint-space
planners and the infeasibility cover of the global layer, and a short spatial run with each preset
the spatial step takes (the lattice planner, the 3D rows, GJK) and a spatial joint-space plan. ``make``'s set-up runs it
(``tenseg-sim warmup``) right after installing, so the first ``make run`` compiles nothing.

Where the cache lives (numba's rules): next to each source file (``__pycache__``) where that is
writable, else in the user's cache folder (``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``), or in
``$NUMBA_CACHE_DIR`` if set. An install into a read-only ``site-packages`` therefore needs one
``tenseg-sim warmup`` by each user (or the same ``NUMBA_CACHE_DIR`` for all); an entry is
reused only by the same source file (path, size and time stamp), Python, numba and CPU.

Documentation: *Running* (``docs/running.md``, *Cold start*).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.settings import PLANNER_METHODS
from tenseg_sim.config.spatial_scenario import SpatialScenario
from tenseg_sim.control.controller import Controller, available
from tenseg_sim.errors import PlanningError
from tenseg_sim.motion import feasibility, motion_planning, spatial_motion, tip_following
from tenseg_sim.path import planning
from tenseg_sim.sim import simulation

#: The tiny task: three segments curving past one obstacle (a short run, a small planning problem).
TINY = {"name": "warmup", "robot": {"segments": 3, "a": 0.03, "b": 0.05},
        "start": {"q": [0.1, 0.1, 0.1]}, "goal": {"position": [0.25, 0.1]},
        "obstacles": [{"center": [0.2, -0.06], "radius": 0.02}]}
#: The tiny spatial task: three modules, the goal out of their plane, one sphere and one capsule.
TINY_SPATIAL = {"name": "warmup-spatial", "robot": {"kind": "spatial", "segments": 3, "a": 0.03, "b": 0.05},
                "start": {"q": [0.1, 0.0, 0.1]}, "goal": {"position": [0.25, 0.05, 0.1]},
                "obstacles": [{"center": [0.2, -0.08, 0.0], "radius": 0.02},
                              {"from": [0.1, 0.15, -0.05], "to": [0.1, 0.15, 0.05], "radius": 0.02}]}
#: One segment for the infeasibility cover (the cheapest cover; the same kernel as for two to four).
ONE = {"name": "warmup-1", "robot": {"segments": 1, "a": 0.03, "b": 0.05}, "goal": {"position": [0.0, 0.09]},
       "obstacles": [{"center": [0.1, 0.1], "radius": 0.02}]}
#: The shipped presets the spatial step takes (the others carry a task it refuses).
SPATIAL_PRESETS = ("global", "paper", "pinv")
#: Work budget of the warm-up's OMPL searches and shortcutting [motions checked]: enough to compile, not to search
#: long (tip-following keeps its own budget).
SEARCH_MOTIONS = 50


def warm_up() -> float:
    """Run every kernel once on :data:`TINY`, so that numba compiles (or loads) and caches it.

    Returns:
        The wall time it took [s] (about a second when the cache was already full).
    """
    t0 = time.perf_counter()
    scenario = Scenario.from_dict(TINY)
    for method in PLANNER_METHODS:
        planning.plan(scenario, replace(scenario.planner.settings(), method=method, grid=(21, 21)))
    for name in available():
        simulation.run(scenario, _short(Controller.load(name)))
    _joint_space(scenario, Controller.load("global"))
    spatial = SpatialScenario.from_dict(TINY_SPATIAL)
    for name in SPATIAL_PRESETS:
        simulation.run(spatial, _short(Controller.load(name)))
    motion = replace(Controller.load("global").motion, motions=SEARCH_MOTIONS, attempts=1, simplify=SEARCH_MOTIONS)
    try:
        spatial_motion.plan_spatial_motion(spatial, np.asarray(spatial.start), motion)
    except PlanningError:
        pass  # compiled all the same
    return time.perf_counter() - t0


def _short(controller: Controller) -> Controller:
    """The preset with a small grid and a time budget of one simulated second."""
    return replace(controller, planner=replace(controller.planner, grid=(21, 21)),
                   loop=replace(controller.loop, timeout=1.0))


def _joint_space(scenario: Scenario, controller: Controller) -> None:
    """The preset's joint-space planners one by one from the start pose, and the infeasibility cover (on :data:`ONE`).

    The OMPL planners share their kernels (the validity and motion checks), so the preset's one compiles them for
    all (OMPL's PRM, moreover, calls the checks from a thread of its own, which waits for the interpreter forever).
    """
    q = np.asarray(scenario.start, dtype=float)
    for name in controller.motion.planners:
        settings = replace(controller.motion, planners=(name,), motions=SEARCH_MOTIONS, attempts=1,
                           simplify=SEARCH_MOTIONS)
        try:
            motion_planning.plan_motion(scenario, q, settings)
        except PlanningError:
            pass  # a failed search has compiled its kernels too
    feasibility.certify(Scenario.from_dict(ONE), np.zeros(1), controller.motion.margin, tip_following.ARRIVAL)
