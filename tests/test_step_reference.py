"""The step QP as tasks and limits reproduces the frozen reference of the monolithic step (issue 10).

``tests/data/step_reference.npz`` holds 1,000 random problems (n 3-50, m 0-20, three link
shapes; feasible, infeasible, already-violated and near-limit kinds) and each solver's
cold-started answer, written immediately before the refactor by ``tests/data/make_step_reference.py``
of commit "Freeze a reference of 1,000 steps" (the script used the monolithic API it froze, so it
went with it). Active rows were keyed ``i m + j`` then; the obstacle limit keys them
``(i - 1) m + j`` now, and is the only row limit.
"""

from pathlib import Path

import numpy as np
import pytest

from tenseg_sim.config.scenario import Robot
from tenseg_sim.redundancy import Step, StepState, make_solver
from tenseg_sim.redundancy.assembly import DEFAULT_TASKS, PAPER_LIMITS
from tenseg_sim.redundancy.osqp_solver import SETTINGS

DATA = np.load(Path(__file__).parent / "data" / "step_reference.npz")
TOLERANCE = {"daqp": 1e-9, "paper": 1e-9, "pinv": 1e-9, "osqp": 1e-7}
#: OSQP's answer where ADMM stops at its iteration limit is an iterate, not an optimum: it depends on
#: floating-point rounding (problem 898 moved by 5e-5 rad between two installs of the same versions),
#: so those few steps are held to this [rad] instead of TOLERANCE.
UNCONVERGED = 1e-3
#: Frozen OSQP steps that held the pose (ADMM stopped at its limit on every attempt) and that OSQP
#: now solves: since OSQP gets the rows present rather than one per slot, its iterates differ. Such
#: a step is held to DAQP's frozen answer (the exact optimum) to UNCONVERGED instead. Problem 506
#: is the one.
NOW_SOLVED = 1


def problems():
    n, m = DATA["n"], DATA["m"]
    q_at, c_at = np.concatenate(([0], np.cumsum(n))), np.concatenate(([0], np.cumsum(m)))
    for k in range(n.size):
        centers = DATA["centers"][2 * c_at[k]: 2 * c_at[k + 1]].reshape(-1, 2)
        robot = Robot(int(n[k]), float(DATA["a"][k]), float(DATA["b"][k]))
        state = StepState.evaluate(DATA["q"][q_at[k]: q_at[k + 1]], robot, centers,
                                   DATA["radii"][c_at[k]: c_at[k + 1]], DATA["dp"][k])
        yield k, slice(q_at[k], q_at[k + 1]), int(m[k]), Step(DEFAULT_TASKS, PAPER_LIMITS).build(state)


@pytest.fixture(scope="module")
def frozen_problems():
    """The 1,000 problems, built once for the four solvers (a solver reads a problem, never changes it)."""
    return tuple(problems())


@pytest.mark.parametrize("solver", ["daqp", "paper", "pinv", "osqp"])
def test_every_solver_reproduces_the_frozen_steps_with_the_same_status_and_active_set(solver, frozen_problems):
    active_at = np.concatenate(([0], np.cumsum(DATA[f"{solver}_active_n"])))
    worst, unconverged, now_solved = 0.0, 0, 0
    for k, at, m, qp in frozen_problems:
        r = make_solver(solver).solve(qp)
        if solver == "osqp" and DATA["osqp_status"][k] == "held" and r.status != "held":
            now_solved += 1
            assert r.status == DATA["daqp_status"][k], k
            assert np.abs(r.dq - DATA["daqp_dq"][at]).max() <= UNCONVERGED, k
            continue
        assert r.status == DATA[f"{solver}_status"][k], k
        deviation = float(np.abs(r.dq - DATA[f"{solver}_dq"][at]).max())
        if solver == "osqp" and r.iterations >= SETTINGS["max_iter"]:
            unconverged += 1
            assert deviation <= UNCONVERGED, k
        else:
            worst = max(worst, deviation)
        frozen = DATA[f"{solver}_active"][active_at[k]: active_at[k + 1]] - m
        assert sorted(r.active) == sorted(frozen), k
    assert worst <= TOLERANCE[solver], worst
    assert unconverged <= 60  # 51 of the 1,000 (relaxed steps' first, infeasible attempts among them)
    assert now_solved <= NOW_SOLVED
