"""OSQP, with the problem structure set up once and updated every step.

When the unconstrained minimum (eq. 11) already satisfies every row and
bound it is the optimum and OSQP is not called. Otherwise the constraint
matrix keeps a fixed, dense pattern ``[J_e; all n*m safety
rows; I]``; rows left out by the activation test get ``l = -inf``. Each step
updates the values and bounds and warm-starts from the previous solution;
polishing makes the active rows hold to round-off (tolerance 1e-10).
"""

from __future__ import annotations

import numpy as np
import osqp
import scipy.sparse as sp

from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy.base import Solver
from tenseg_sim.redundancy.problem import StepProblem

SETTINGS = {"eps_abs": 1e-8, "eps_rel": 1e-8, "polishing": True, "polish_refine_iter": 10,
            "max_iter": 4000, "verbose": False, "warm_starting": True}
#: Re-solve settings when polishing fails (the rows then hold only to eps).
TIGHT = {"eps_abs": 1e-12, "eps_rel": 1e-12}
_SOLVED = ("solved",)


class OsqpSolver(Solver):
    """``min |dq|^2`` by OSQP; relaxed problem when the equality is infeasible.

    Args:
        reuse: Keep the OSQP workspace between steps (default). ``False``
            sets OSQP up from scratch every step.
        shortcut: Return the unconstrained minimum without calling OSQP when
            it is feasible (default). ``reuse=False, shortcut=False`` is the
            benchmark baseline: plain OSQP from scratch every step.
    """

    name = "osqp"

    def __init__(self, reuse: bool = True, shortcut: bool = True) -> None:
        self.reuse = reuse
        self.shortcut = shortcut
        self._shape: tuple[int, int] | None = None
        self._exact: osqp.OSQP | None = None
        self._relaxed: osqp.OSQP | None = None

    def reset(self) -> None:
        """Drop the workspaces."""
        self._shape, self._exact, self._relaxed = None, None, None

    @staticmethod
    def _full_rows(p: StepProblem) -> tuple[np.ndarray, np.ndarray]:
        k = p.n * p.obstacles
        G = np.zeros((k, p.n))
        h = np.full(k, -np.inf)
        slots = p.keys - p.obstacles  # keys start at point 1
        G[slots] = p.G
        h[slots] = p.h
        return G, h

    def _run(self, which: str, P: np.ndarray, q: np.ndarray, A: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        """Solve with the workspace ``which`` (exact or relaxed), setting it up if needed."""
        solver = getattr(self, f"_{which}")
        rows, cols = _upper_csc(P.shape[0])
        if solver is None or not self.reuse:
            solver = osqp.OSQP()
            solver.setup(_dense_csc(P.shape, upper=True), q, _dense_csc(A.shape), lo, hi, **SETTINGS)
            setattr(self, f"_{which}", solver)
        solver.update(q=q, l=lo, u=hi, Px=P[rows, cols], Ax=A.flatten(order="F"))
        res = solver.solve(raise_error=False)
        if res.info.status in _SOLVED and res.info.status_polish != 1:  # polish failed: tighten, warm restart
            solver.update_settings(**TIGHT)
            res = solver.solve(raise_error=False)
            solver.update_settings(eps_abs=SETTINGS["eps_abs"], eps_rel=SETTINGS["eps_rel"])
        return res

    def _solve(self, p: StepProblem) -> tuple[np.ndarray, str, int, str]:
        if self.shortcut:
            dq = np.linalg.lstsq(p.ee_jacobian, p.dp, rcond=None)[0]  # eq. (11), also at singular poses
            if np.all(dq >= p.lb) and np.all(dq <= p.ub) and np.all(p.G @ dq >= p.h):
                return dq, "optimal", 0, "unconstrained minimum is feasible"
        if self._shape != (p.n, p.obstacles):
            self.reset()
            self._shape = (p.n, p.obstacles)
        G, h = self._full_rows(p)
        eye = np.eye(p.n)
        A = np.vstack((p.ee_jacobian, G, eye))
        lo = np.concatenate((p.dp, h, p.lb))
        hi = np.concatenate((p.dp, np.full(h.size, np.inf), p.ub))
        res = self._run("exact", eye, np.zeros(p.n), A, lo, hi)
        status = "optimal"
        if res.info.status not in _SOLVED:
            W = p.relax_weight
            P = eye + W * p.ee_jacobian.T @ p.ee_jacobian
            res = self._run("relaxed", P, -W * p.ee_jacobian.T @ p.dp, np.vstack((G, eye)), lo[2:], hi[2:])
            status = "relaxed"
            if res.info.status not in _SOLVED:
                if "infeasible" in res.info.status or np.any(p.h > 0):
                    raise SolverError(f"osqp: even the relaxed step failed ({res.info.status})", p)
                # ADMM did not converge; dq = 0 keeps every row (h <= 0): hold for this step
                return np.zeros(p.n), "held", int(res.info.iter), f"osqp: {res.info.status}; held the pose"
        return np.asarray(res.x), status, int(res.info.iter), ""


def _dense_csc(shape: tuple[int, int], upper: bool = False) -> sp.csc_matrix:
    """CSC matrix with every entry (or the upper triangle) structural; values come from ``update``."""
    pattern = np.ones(shape)
    return sp.csc_matrix(np.triu(pattern) if upper else pattern)


def _upper_csc(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of an upper triangle in CSC order (by column, then row)."""
    rows, cols = np.triu_indices(n)
    order = np.lexsort((rows, cols))
    return rows[order], cols[order]
