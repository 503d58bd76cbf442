"""OSQP, with a workspace per problem shape, updated and warm-started every step.

When the minimum of the objective under the equalities alone (for the paper's objective,
eq. 11) already satisfies every row and bound, it is the optimum and OSQP is not called.
Otherwise OSQP gets ``[A; G; I]``: the rows of this step only, not one per slot (slots without a
row cost ADMM a dense row each iteration: in a dense field at n = 25, the 1,028 slots made an
iteration cost 131 us against 10 us for the 49 rows present). A workspace is kept per shape
``(variables, equalities, rows)`` and updated with the step's values; it is warm-started from the
last solution, its row multipliers carried over by slot. Polishing makes the active rows hold to round-off.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

import functools

import numpy as np
import osqp
import scipy.sparse as sp

from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy.base import SAFETY_TOL, Infeasible, Solver
from tenseg_sim.redundancy.qp import QP, max_violation

SETTINGS = {"eps_abs": 1e-8, "eps_rel": 1e-8, "polishing": True, "polish_refine_iter": 10,
            "max_iter": 4000, "verbose": False, "warm_starting": True}
#: Re-solve settings when polishing fails (the rows then hold only to eps).
TIGHT = {"eps_abs": 1e-12, "eps_rel": 1e-12}
_SOLVED = ("solved",)


class OsqpSolver(Solver):
    """Any QP by OSQP; the relaxed problem when the equalities are infeasible.

    Args:
        reuse: Keep the OSQP workspaces and warm-start between steps (default). ``False`` sets
            OSQP up from scratch every step.
        shortcut: Return the minimum under the equalities without calling OSQP when it is
            feasible (default). ``reuse=False, shortcut=False`` is the benchmark baseline:
            plain OSQP from scratch every step.
    """

    name = "osqp"

    def __init__(self, reuse: bool = True, shortcut: bool = True) -> None:
        self.reuse = reuse
        self.shortcut = shortcut
        self.reset()

    def reset(self) -> None:
        """Drop the workspaces and the warm start."""
        self._workspaces: dict[tuple[int, int, int], osqp.OSQP] = {}
        self._warm: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None  # x, y: eq, slots, box

    def _workspace(self, P: np.ndarray, q: np.ndarray, A: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   k_eq: int) -> osqp.OSQP:
        """The workspace of this problem shape, holding this step's values.

        A new one is set up on an all-ones pattern, then updated: values that are zero this step
        stay structural, so the pattern holds for every later step of the shape.
        """
        key = P.shape[0], k_eq, A.shape[0]
        solver = self._workspaces.get(key) if self.reuse else None
        if solver is None:
            solver = osqp.OSQP()
            solver.setup(_dense_csc(P.shape, upper=True), q, _dense_csc(A.shape), lo, hi, **SETTINGS)
            if self.reuse:
                self._workspaces[key] = solver
        rows, cols = _upper_csc(P.shape[0])
        solver.update(q=q, l=lo, u=hi, Px=P[rows, cols], Ax=A.flatten(order="F"))
        return solver

    def _warm_start(self, solver: osqp.OSQP, p: QP) -> None:
        """Start from the last solution, the row multipliers matched by slot."""
        if not self.reuse or self._warm is None:
            return
        x, y_eq, y_slots, y_box = self._warm
        if x.size != p.n or y_slots.size != p.total_slots:
            return
        y_eq = y_eq if y_eq.size == p.b.size else np.zeros(p.b.size)
        solver.warm_start(x=x, y=np.concatenate((y_eq, y_slots[p.slots], y_box)))

    def _keep(self, p: QP, x: np.ndarray, y: np.ndarray) -> None:
        """Remember a solution for the next warm start, the row multipliers by slot."""
        k_eq, k = p.b.size, p.h.size
        y_slots = np.zeros(p.total_slots)
        y_slots[p.slots] = y[k_eq:k_eq + k]
        self._warm = x, y[:k_eq], y_slots, y[k_eq + k:]

    def _run(self, p: QP, P: np.ndarray, q: np.ndarray):
        """Solve ``p`` (objective ``1/2 x^T P x + q^T x``) with the workspace of its shape."""
        A, lo, hi = stacked(p)
        solver = self._workspace(P, q, A, lo, hi, p.b.size)
        self._warm_start(solver, p)
        res = solver.solve(raise_error=False)
        if res.info.status in _SOLVED and res.info.status_polish != 1:  # polish failed: tighten, warm restart
            solver.update_settings(**TIGHT)
            res = solver.solve(raise_error=False)
            solver.update_settings(eps_abs=SETTINGS["eps_abs"], eps_rel=SETTINGS["eps_rel"])
        if res.info.status in _SOLVED:
            res = self._within_tolerance(solver, p, res, lo, hi)
            self._keep(p, np.asarray(res.x), np.asarray(res.y))
        return res

    def _within_tolerance(self, solver: osqp.OSQP, p: QP, res, lo: np.ndarray, hi: np.ndarray):
        """``res``, or where it misses a row or bound by over half the safety tolerance, one re-solve asking for more.

        ADMM holds the rows only to its tolerance where polishing fails, and now and then that
        misses :data:`~tenseg_sim.redundancy.base.SAFETY_TOL` (dense seeds 807 and 943 of
        ``bench_safety.py``: 1.1e-9 and 6.8e-9, and the run stopped). The re-solve tightens every row
        and bound by twice the miss; its answer is kept where it misses by less.
        """
        miss = max_violation(p, np.asarray(res.x))
        if miss <= 0.5 * SAFETY_TOL:
            return res
        k = p.b.size
        tight_lo, tight_hi = lo.copy(), hi.copy()
        tight_lo[k:] += 2.0 * miss
        tight_hi[k + p.h.size:] -= 2.0 * miss
        solver.update(l=tight_lo, u=tight_hi)
        retry = solver.solve(raise_error=False)
        if retry.info.status in _SOLVED and max_violation(p, np.asarray(retry.x)) < miss:
            return retry
        return res

    def _solve(self, p: QP) -> tuple[np.ndarray, str, int, str]:
        if self.shortcut:
            dq = _equality_minimum(p)
            if np.all(dq >= p.lb) and np.all(dq <= p.ub) and np.all(p.G @ dq >= p.h):
                return dq, "optimal", 0, "unconstrained minimum is feasible"
        res = self._run(p, 0.5 * p.H, 0.5 * p.c)  # the scale its settings were tuned at: 1/2 |dq|^2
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


def stacked(p: QP) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """OSQP's form of ``p``: ``lo <= A dq <= hi`` with ``A = [A_eq; G; I]``."""
    A = np.vstack((p.rows, np.eye(p.n)))
    lo = np.concatenate((p.b, p.h, p.lb))
    hi = np.concatenate((p.b, np.full(p.h.size, np.inf), p.ub))
    return A, lo, hi


def _dense_csc(shape: tuple[int, int], upper: bool = False) -> sp.csc_matrix:
    """CSC matrix with every entry (or the upper triangle) structural; values come from ``update``."""
    pattern = np.ones(shape)
    return sp.csc_matrix(np.triu(pattern) if upper else pattern)


@functools.cache
def _upper_csc(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of an upper triangle in CSC order (by column, then row); read-only, cached."""
    rows, cols = np.triu_indices(n)
    order = np.lexsort((rows, cols))
    rows, cols = rows[order], cols[order]
    rows.flags.writeable = cols.flags.writeable = False
    return rows, cols
