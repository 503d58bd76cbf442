"""The paper's active-set heuristic (Section 4, steps 1-4, eqs. 15-16), faithfully.

1. Solve with no inequality rows: ``dq = J_e^T (J_e J_e^T)^-1 dp`` (eq. 11).
2. Check every row; if none is violated, stop.
3. For each joint (the row's group, :attr:`~tenseg_sim.redundancy.QP.groups`), turn its most
   violated row into an equality; the paper never releases them.
4. Solve eq. (16) by the pseudo-inverse of ``A = [J_e; J_a]`` and go to step 2.

Because rows are never released, the method can stop feasible but not optimal (``not_optimal``,
reported) or collect inconsistent equalities; an infeasible or stalled step falls back to DAQP on
the exact or relaxed problem (``fallback``), so no step violates a row. Defined for the paper's
objective only (eq. 9).

More: the documentation's *The step QP* page (``docs/step-qp.md``).
"""

from __future__ import annotations

import numpy as np

from tenseg_sim.redundancy.base import Solver, require_minimum_motion
from tenseg_sim.redundancy.daqp_solver import DaqpSolver
from tenseg_sim.redundancy.qp import QP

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

    def check(self, problem: QP) -> None:
        """Only the paper's objective."""
        require_minimum_motion(self, problem)

    def _attempt(self, problem: QP) -> tuple[np.ndarray, str, int, str]:
        return self._solve(problem)  # the method has no relaxed problem of its own: see _give_up

    def _solve(self, p: QP) -> tuple[np.ndarray, str, int, str]:
        n = p.n
        eye = np.eye(n)
        C = np.vstack((p.G, eye, -eye))  # all inequality rows C dq >= c
        c = np.concatenate((p.h, p.lb, -p.ub))
        group = np.concatenate((p.groups, -1 - np.arange(2 * n)))  # the joint of each row
        finite = np.isfinite(c)
        active: list[int] = []
        for iteration in range(1, C.shape[0] + 2):
            A = np.vstack((p.A, C[active]))
            rhs = np.concatenate((p.b, c[active]))
            dq = np.linalg.pinv(A) @ rhs  # eq. (16) via the pseudo-inverse
            if np.linalg.norm(A @ dq - rhs) > TOL:
                return self._give_up(p, iteration, f"{len(active)} equalities are inconsistent")
            slack = C @ dq - c
            violated = np.flatnonzero((slack < -TOL) & finite)
            if violated.size == 0:
                return self._finish(dq, A, p.b.size, iteration)
            new = [int(violated[group[violated] == g][np.argmin(slack[violated][group[violated] == g])])
                   for g in np.unique(group[violated])]
            new = [r for r in new if r not in active]
            if not new:
                return self._give_up(p, iteration, "violated rows are already equalities (stalled)")
            active += new
        return self._give_up(p, iteration, "iteration limit")

    @staticmethod
    def _finish(dq: np.ndarray, A: np.ndarray, k_eq: int, it: int) -> tuple[np.ndarray, str, int, str]:
        # multipliers of 2 dq = A^T [lam; mu]; optimal iff mu >= 0 (inequalities pushing outward)
        mu = np.linalg.lstsq(A.T, 2 * dq, rcond=None)[0][k_eq:]
        if np.any(mu < -1e-9):
            return dq, "not_optimal", it, f"{int(np.sum(mu < -1e-9))} active rows have negative multipliers"
        return dq, "optimal", it, ""

    def _give_up(self, p: QP, it: int, why: str) -> tuple[np.ndarray, str, int, str]:
        # the exact solver on this very problem (exact, else relaxed): if it finds no step either,
        # SolverError reaches Solver.solve, which retries the whole paper method without push-outs
        dq, _, _, _ = self._fallback._attempt(p)
        return dq, "fallback", it, f"paper method failed: {why}"
