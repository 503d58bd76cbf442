"""Exact dense solver: DAQP (dual active set), warm-started from the last step's active rows.

Chosen over a hand-written primal active set and over quadprog by ``scripts/bench_qp.py``:
DAQP solves the n = 20, m = 10 step in a few microseconds and its Python call costs about
7 us, a third of quadprog's.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

import daqp
import numba
import numpy as np

from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy.base import Infeasible, Solver
from tenseg_sim.redundancy.qp import QP

_EQUALITY, _ACTIVE = 5, 1
_TOL = {"primal_tol": 1e-11, "dual_tol": 1e-11}
#: Tolerances of the one retry of a relaxed problem DAQP called infeasible: its Hessian carries the
#: equality weights (``W = 1e6``, condition numbers near 1e7), and at 1e-11 DAQP reported a problem
#: infeasible that ``dq = 0`` satisfies (dense seed 4061, found by hypothesis). The step returned
#: is checked to 1e-9 all the same (:data:`~tenseg_sim.redundancy.base.SAFETY_TOL`).
_RETRY_TOL = {"primal_tol": 1e-9, "dual_tol": 1e-9}


@numba.njit(cache=True, nogil=True)
def _sense(n, k_eq, slots, warm):
    """The type of each of DAQP's constraints: the equalities, and the rows active at the last step."""
    sense = np.zeros(n + k_eq + slots.size, dtype=np.int32)
    sense[n:n + k_eq] = _EQUALITY
    if warm.size:
        for r in range(slots.size):
            if warm[slots[r]]:
                sense[n + k_eq + r] = _ACTIVE
    return sense


class DaqpSolver(Solver):
    """Any QP by DAQP; the relaxed problem when the equalities are infeasible."""

    name = "daqp"

    def __init__(self) -> None:
        self._warm = np.zeros(0, dtype=np.bool_)  # indexed by row slot

    def reset(self) -> None:
        """Forget the previous active set."""
        self._warm = np.zeros(0, dtype=np.bool_)

    def warm_state(self) -> np.ndarray:
        """The active set of the last step, by row slot."""
        return self._warm

    def restore_warm_state(self, state: np.ndarray) -> None:
        """Start the next step from the active set ``state``."""
        self._warm = state

    def _remember(self, problem: QP, active: np.ndarray) -> None:
        self._warm = np.zeros(problem.total_slots, dtype=np.bool_)
        self._warm[active] = True

    def _solve(self, p: QP) -> tuple[np.ndarray, str, int, str]:
        warm = self._warm if self._warm.size == p.total_slots else self._warm[:0]
        sense = _sense(p.c.size, p.b.size, p.slots, warm)
        x, _, flag, info = daqp.solve(p.H, p.c, p.rows, p.upper, p.lower, sense, **_TOL)
        if flag != 1 and not p.b.size:
            x, _, flag, info = daqp.solve(p.H, p.c, p.rows, p.upper, p.lower, sense, **_RETRY_TOL)
        if flag == 1:
            return np.asarray(x), "optimal", int(info["iterations"]), ""
        if p.b.size:
            raise Infeasible(f"daqp: the equalities conflict with the rows or the box (exit flag {flag})", p)
        raise SolverError(f"daqp: even the relaxed step is infeasible (exit flag {flag})", p)
