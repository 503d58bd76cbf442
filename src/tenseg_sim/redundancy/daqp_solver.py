"""Exact dense solver: DAQP (dual active set), warm-started from the last step's active rows.

Chosen over a hand-written primal active set and over quadprog by ``scripts/bench_qp.py``:
DAQP solves the n = 20, m = 10 step in a few microseconds and its Python call costs about
7 us, a third of quadprog's.
"""

from __future__ import annotations

import daqp
import numba
import numpy as np

from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy.base import Infeasible, Solver
from tenseg_sim.redundancy.qp import QP

_INF = 1e30
_EQUALITY, _ACTIVE = 5, 1
_TOL = {"primal_tol": 1e-11, "dual_tol": 1e-11}


@numba.njit(cache=True, nogil=True)
def _arrays(A, b, G, h, lb, ub, slots, warm):
    """DAQP's stacked rows and bounds: simple bounds first, then ``[A; G]``, with the sense of each."""
    n, k_eq, k = lb.size, b.size, h.size
    rows = np.empty((k_eq + k, n))
    rows[:k_eq] = A
    rows[k_eq:] = G
    upper, lower = np.empty(n + k_eq + k), np.empty(n + k_eq + k)
    sense = np.zeros(n + k_eq + k, dtype=np.int32)
    for s in range(n):
        upper[s], lower[s] = min(ub[s], _INF), max(lb[s], -_INF)
    for r in range(k_eq):
        upper[n + r] = lower[n + r] = b[r]
        sense[n + r] = _EQUALITY
    for r in range(k):
        upper[n + k_eq + r], lower[n + k_eq + r] = _INF, h[r]
        if warm.size and warm[slots[r]]:
            sense[n + k_eq + r] = _ACTIVE
    return rows, upper, lower, sense


class DaqpSolver(Solver):
    """Any QP by DAQP; the relaxed problem when the equalities are infeasible."""

    name = "daqp"

    def __init__(self) -> None:
        self._warm = np.zeros(0, dtype=np.bool_)  # indexed by row slot

    def reset(self) -> None:
        """Forget the previous active set."""
        self._warm = np.zeros(0, dtype=np.bool_)

    def _remember(self, problem: QP, active: np.ndarray) -> None:
        self._warm = np.zeros(problem.total_slots, dtype=np.bool_)
        self._warm[active] = True

    def _solve(self, p: QP) -> tuple[np.ndarray, str, int, str]:
        warm = self._warm if self._warm.size == p.total_slots else self._warm[:0]
        rows, upper, lower, sense = _arrays(p.A, p.b, p.G, p.h, p.lb, p.ub, p.slots, warm)
        x, _, flag, info = daqp.solve(p.H, p.c, rows, upper, lower, sense, **_TOL)
        if flag == 1:
            return np.asarray(x), "optimal", int(info["iterations"]), ""
        if p.b.size:
            raise Infeasible(f"daqp: the equalities conflict with the rows or the box (exit flag {flag})", p)
        raise SolverError(f"daqp: even the relaxed step is infeasible (exit flag {flag})", p)
