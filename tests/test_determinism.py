"""The outcome is a function of the inputs: the same scenario, preset and seed give the same run anywhere.

A joint-space plan's budgets count work and OMPL is seeded per plan (:mod:`tenseg_sim.motion.budget`), so
an OMPL-planned run repeats bit for bit in a fresh process, after other runs in the same process and
beside a CPU hog.
"""

import json
import os
import subprocess
import sys
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from tenseg_sim.config.faults import FaultSettings
from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.settings import RenderSettings
from tenseg_sim.control.controller import Controller
from tenseg_sim.motion import budget, motion_planning
from tenseg_sim.sim import simulation
from tenseg_sim.studies.random_scenario import random_scenario

#: A short OMPL-planned case: the rollout stalls, RRT-Connect plans (tip-following left out), 8 s simulated.
CASE = (5, 6, 3)
FIELDS = ("q", "q_ref", "u", "clearance")


def _controller(seed: int) -> Controller:
    return Controller.load("global").override("motion.planners", ["rrtconnect"]).override("motion.seed", seed)


def _run(seed: int) -> dict:
    """The run's trajectory (the fields compared), its plans and success."""
    result = simulation.run(random_scenario(*CASE), _controller(seed))
    trajectory = {k: np.asarray(getattr(result.trajectory, k)).tolist() for k in FIELDS}
    plans = [{k: p.get(k) for k in ("planner", "seed", "waypoints", "length", "motions_checked")}
             for p in result.metrics["strategy"]["plans"]]
    return {**trajectory, "plans": plans, "success": result.metrics["success"]}


@contextmanager
def _cpu_hog():
    """A busy loop in a second process, for as long as the block runs."""
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        yield
    finally:
        hog.kill()
        hog.wait()


def test_an_ompl_planned_run_repeats_in_a_fresh_process_and_after_other_plans_beside_a_cpu_hog(tmp_path):
    out = tmp_path / "fresh.json"
    code = f"import json, test_determinism as t; json.dump(t._run(0), open({str(out)!r}, 'w'))"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.path.dirname(__file__), *sys.path])}
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
    fresh = json.loads(out.read_text())
    sc, settings = random_scenario(*CASE), _controller(0).motion
    seed = fresh["plans"][0]["seed"]
    with _cpu_hog():
        other = motion_planning.plan_motion(sc, np.asarray(sc.start), settings, seed + 1)  # OMPL draws first
        again = motion_planning.plan_motion(sc, np.asarray(sc.start), settings, seed)
        here = _run(0)
    assert [p["planner"] for p in fresh["plans"]] == ["rrtconnect"] and fresh["success"]
    assert here == fresh  # bit for bit: every trajectory field, the plans' seeds, waypoints and work
    assert not np.array_equal(other.waypoints, again.waypoints)  # the seed matters: the equality is no accident
    assert len(again.waypoints) == fresh["plans"][0]["waypoints"]


def test_a_plans_seed_depends_on_the_task_the_preset_the_seed_field_and_the_plan_only():
    sc, other = Scenario.load("default"), Scenario.load("free")
    seeds = {budget.plan_seed(sc, "global", 0, 0), budget.plan_seed(other, "global", 0, 0),
             budget.plan_seed(sc, "mine", 0, 0), budget.plan_seed(sc, "global", 1, 0),
             budget.plan_seed(sc, "global", 0, 1)}
    assert len(seeds) == 5
    same_task = replace(sc, name="renamed", render=RenderSettings(width=320, height=240),
                        faults=FaultSettings(stiffness_scale=0.8))
    assert budget.plan_seed(same_task, "global", 0, 0) == budget.plan_seed(sc, "global", 0, 0)
