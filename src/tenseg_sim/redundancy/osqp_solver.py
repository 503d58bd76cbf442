"""OSQP, with the problem structure set up once and updated every step.

When the minimum of the objective under the equalities alone (for the paper's objective,
eq. 11) already satisfies every row and bound, it is the optimum and OSQP is not called.
Otherwise the constraint matrix keeps a fixed, dense pattern ``[A; one row per slot; I]``; slots
without a row this step get ``l = -inf``. Each step updates the values and bounds and
warm-starts from the previous solution; polishing makes the active rows hold to round-off.
"""

from __future__ import annotations

import numpy as np
import osqp
import scipy.sparse as sp

from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy.base import Infeasible, Solver
from tenseg_sim.redundancy.qp import QP

SETTINGS = {"eps_abs": 1e-8, "eps_rel": 1e-8, "polishing": True, "polish_refine_iter": 10,
            "max_iter": 4000, "verbose": False, "warm_starting": True}
#: Re-solve settings when polishing fails (the rows then hold only to eps).
TIGHT = {"eps_abs": 1e-12, "eps_rel": 1e-12}
_SOLVED = ("solved",)


class OsqpSolver(Solver):
    """Any QP by OSQP; the relaxed problem when the equalities are infeasible.

    Args:
        reuse: Keep the OSQP workspaces between steps (default). ``False`` sets OSQP up from
            scratch every step.
        shortcut: Return the minimum under the equalities without calling OSQP when it is
            feasible (default). ``reuse=False, shortcut=False`` is the benchmark baseline:
            plain OSQP from scratch every step.
    """

    name = "osqp"

    def __init__(self, reuse: bool = True, shortcut: bool = True) -> None:
        self.reuse = reuse
        self.shortcut = shortcut
        self._workspaces: dict[tuple[int, int], osqp.OSQP] = {}  # by (variables, rows)

    def reset(self) -> None:
        """Drop the workspaces."""
        self._workspaces = {}

    def _run(self, P: np.ndarray, q: np.ndarray, A: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        """Solve with the workspace of this problem shape, setting it up if needed."""
        key = P.shape[0], A.shape[0]
        solver = self._workspaces.get(key) if self.reuse else None
        rows, cols = _upper_csc(P.shape[0])
        if solver is None:
            solver = osqp.OSQP()
            solver.setup(_dense_csc(P.shape, upper=True), q, _dense_csc(A.shape), lo, hi, **SETTINGS)
            self._workspaces[key] = solver
        solver.update(q=q, l=lo, u=hi, Px=P[rows, cols], Ax=A.flatten(order="F"))
        res = solver.solve(raise_error=False)
        if res.info.status in _SOLVED and res.info.status_polish != 1:  # polish failed: tighten, warm restart
            solver.update_settings(**TIGHT)
            res = solver.solve(raise_error=False)
            solver.update_settings(eps_abs=SETTINGS["eps_abs"], eps_rel=SETTINGS["eps_rel"])
        return res

    def _solve(self, p: QP) -> tuple[np.ndarray, str, int, str]:
        if self.shortcut:
            dq = _equality_minimum(p)
            if np.all(dq >= p.lb) and np.all(dq <= p.ub) and np.all(p.G @ dq >= p.h):
                return dq, "optimal", 0, "unconstrained minimum is feasible"
        G, h = np.zeros((p.total_slots, p.n)), np.full(p.total_slots, -np.inf)
        G[p.slots], h[p.slots] = p.G, p.h
        A = np.vstack((p.A, G, np.eye(p.n)))
        lo = np.concatenate((p.b, h, p.lb))
        hi = np.concatenate((p.b, np.full(h.size, np.inf), p.ub))
        res = self._run(0.5 * p.H, 0.5 * p.c, A, lo, hi)  # the scale its settings were tuned at: 1/2 |dq|^2
        if res.info.status in _SOLVED:
            return np.asarray(res.x), "optimal", int(res.info.iter), ""
        if p.b.size:
            raise Infeasible(f"osqp: {res.info.status}", p)
        if "infeasible" in res.info.status or np.any(p.h > 0) or np.any(p.lb > 0) or np.any(p.ub < 0):
            raise SolverError(f"osqp: even the relaxed step failed ({res.info.status})", p)
        # ADMM did not converge; dq = 0 keeps every row (h <= 0) and bound: hold for this step
        return np.zeros(p.n), "held", int(res.info.iter), f"osqp: {res.info.status}; held the pose"


def _equality_minimum(p: QP) -> np.ndarray:
    """The minimum of the objective under the equalities alone (eq. 11 for the paper's objective)."""
    if p.minimum_motion:
        return np.linalg.lstsq(p.A, p.b, rcond=None)[0] if p.b.size else np.zeros(p.n)  # minimum norm if singular
    k = p.b.size
    kkt = np.block([[p.H, p.A.T], [p.A, np.zeros((k, k))]])
    return np.linalg.lstsq(kkt, np.concatenate((-p.c, p.b)), rcond=None)[0][: p.n]


def _dense_csc(shape: tuple[int, int], upper: bool = False) -> sp.csc_matrix:
    """CSC matrix with every entry (or the upper triangle) structural; values come from ``update``."""
    pattern = np.ones(shape)
    return sp.csc_matrix(np.triu(pattern) if upper else pattern)


def _upper_csc(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of an upper triangle in CSC order (by column, then row)."""
    rows, cols = np.triu_indices(n)
    order = np.lexsort((rows, cols))
    return rows[order], cols[order]
