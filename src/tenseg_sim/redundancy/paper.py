"""The paper's active-set heuristic (Section 4, steps 1-4, eqs. 15-16), faithfully.

1. Solve with no inequality rows: ``dq = J_e^T (J_e J_e^T)^-1 dp`` (eq. 11).
2. Check every row; if none is violated, stop.
3. For each joint, turn its most violated row into an equality (rows once
   made equalities stay so: the paper never releases them).
4. Solve the equality-constrained problem (eq. 16) by the pseudo-inverse of
   ``A = [J_e; J_a]``, ``dq = A^+ [dp; d_a]``, and go to step 2.

Limits are rows too (each bound its own "joint"). Because rows are never
released, the method can stop at a feasible point that is not optimal (a
negative multiplier), or collect inconsistent equalities (infeasible); it is
reported, not hidden: ``not_optimal`` keeps the paper's feasible step,
while an infeasible or stalled run falls back to the exact relaxed solver
(status ``fallback``), so no step ever violates a safety row.
"""

from __future__ import annotations

import numpy as np

from tenseg_sim.redundancy.base import Solver
from tenseg_sim.redundancy.daqp_solver import DaqpSolver
from tenseg_sim.redundancy.problem import StepProblem

#: Feasibility tolerance of the checks in steps 2 and 4 [m] / [rad].
TOL = 1e-10


class PaperSolver(Solver):
    """Steps 1-4 of the paper with the KKT system (15)-(16)."""

    name = "paper"

    def __init__(self) -> None:
        self._fallback = DaqpSolver()

    def reset(self) -> None:
        """Reset the fallback solver's warm start."""
        self._fallback.reset()

    def _solve(self, p: StepProblem) -> tuple[np.ndarray, str, int, str]:
        n = p.n
        eye = np.eye(n)
        C = np.vstack((p.G, eye, -eye))  # all inequality rows C dq >= c
        c = np.concatenate((p.h, p.lb, -p.ub))
        group = np.concatenate((p.keys // max(p.obstacles, 1), -1 - np.arange(2 * n)))  # joint of each row
        active: list[int] = []
        for iteration in range(1, C.shape[0] + 2):
            A = np.vstack((p.ee_jacobian, C[active]))
            rhs = np.concatenate((p.dp, c[active]))
            dq = np.linalg.pinv(A) @ rhs  # eq. (16) via the pseudo-inverse
            if np.linalg.norm(A @ dq - rhs) > TOL:
                return self._give_up(p, iteration, f"{len(active)} equalities are inconsistent")
            slack = C @ dq - c
            violated = np.flatnonzero(slack < -TOL)
            if violated.size == 0:
                return self._finish(dq, A, iteration)
            new = [int(violated[group[violated] == g][np.argmin(slack[violated][group[violated] == g])])
                   for g in np.unique(group[violated])]
            new = [r for r in new if r not in active]
            if not new:
                return self._give_up(p, iteration, "violated rows are already equalities (stalled)")
            active += new
        return self._give_up(p, iteration, "iteration limit")

    @staticmethod
    def _finish(dq: np.ndarray, A: np.ndarray, it: int) -> tuple[np.ndarray, str, int, str]:
        # multipliers of 2 dq = A^T [lam; mu]; optimal iff mu >= 0 (inequalities pushing outward)
        mu = np.linalg.lstsq(A.T, 2 * dq, rcond=None)[0][2:]
        if np.any(mu < -1e-9):
            return dq, "not_optimal", it, f"{int(np.sum(mu < -1e-9))} active rows have negative multipliers"
        return dq, "optimal", it, ""

    def _give_up(self, p: StepProblem, it: int, why: str) -> tuple[np.ndarray, str, int, str]:
        # the exact solver's core on this very problem: if it finds no step either, SolverError reaches
        # Solver.solve, which retries the whole paper method without recovery push-outs
        dq, _, _, _ = self._fallback._solve(p)
        return dq, "fallback", it, f"paper method failed: {why}"
