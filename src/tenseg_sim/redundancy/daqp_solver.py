"""Exact dense solver: DAQP (dual active set), warm-started from the last step's active rows.

Chosen over a hand-written primal active set and over quadprog by
``scripts/bench_qp.py``: DAQP solves the n = 20, m = 10 step in a few
microseconds and its Python call costs about 10 us, a third of quadprog's.
"""

from __future__ import annotations

import daqp
import numpy as np

from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy.base import Solver
from tenseg_sim.redundancy.problem import StepProblem

_INF = 1e30
_EQUALITY, _ACTIVE = 5, 1
_TOL = {"primal_tol": 1e-11, "dual_tol": 1e-11}


class DaqpSolver(Solver):
    """``min |dq|^2`` by DAQP; relaxed problem ``|dq|^2 + W |J_e dq - dp|^2`` when infeasible."""

    name = "daqp"

    def __init__(self) -> None:
        self._warm = np.zeros(0, dtype=bool)  # indexed by row key

    def reset(self) -> None:
        """Forget the previous active set."""
        self._warm = np.zeros(0, dtype=bool)

    def _remember(self, problem: StepProblem, active: np.ndarray) -> None:
        self._warm = np.zeros((problem.n + 1) * max(problem.obstacles, 1), dtype=bool)
        self._warm[active] = True

    def _sense(self, p: StepProblem, extra: int) -> np.ndarray:
        sense = np.zeros(p.n + extra + p.h.size, dtype=np.int32)
        if p.h.size and self._warm.size == (p.n + 1) * max(p.obstacles, 1):
            sense[p.n + extra:][self._warm[p.keys]] = _ACTIVE
        return sense

    def _solve(self, p: StepProblem) -> tuple[np.ndarray, str, int, str]:
        n = p.n
        A = np.vstack((p.ee_jacobian, p.G))
        upper = np.concatenate((p.ub, p.dp, np.full(p.h.size, _INF)))
        lower = np.concatenate((p.lb, p.dp, p.h))
        sense = self._sense(p, 2)
        sense[n:n + 2] = _EQUALITY
        x, _, flag, info = daqp.solve(np.eye(n), np.zeros(n), A, upper, lower, sense, **_TOL)
        if flag == 1:
            return np.asarray(x), "optimal", int(info["iterations"]), ""
        W = p.relax_weight
        H = np.eye(n) + W * p.ee_jacobian.T @ p.ee_jacobian
        f = -W * p.ee_jacobian.T @ p.dp
        x, _, flag, info = daqp.solve(H, f, p.G, np.concatenate((p.ub, np.full(p.h.size, _INF))),
                                      np.concatenate((p.lb, p.h)), self._sense(p, 0), **_TOL)
        if flag != 1:
            raise SolverError(f"daqp: even the relaxed step is infeasible (exit flag {flag})", p)
        return np.asarray(x), "relaxed", int(info["iterations"]), ""
