"""The generic QP every solver consumes, and the checks that do not depend on the solver.

::

    minimise    1/2 dq^T H dq + c^T dq
    subject to  A dq  = b            (equality tasks, e.g. the end effector, eq. 10)
                G dq >= h            (the rows of the limits, e.g. eqs. 12-14)
                lb <= dq <= ub       (the box limits)

Every inequality row has a stable identity, its *slot*: the slot offset of the limit that wrote
it plus the limit's own key (for obstacle rows ``(i - 1) m + j``). Slots are the same from one
step to the next for a given problem shape, so solvers warm-start by slot (DAQP's active rows,
OSQP's multipliers), and :meth:`QP.row` names the limit and key of a row.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

#: Bound that means "unbounded" (DAQP's and OSQP's convention).
INF = 1e30


class QP(NamedTuple):
    """One step problem (see the module docstring).

    It is stored twice over without copies: in the stacked form ``lower <= [I; A; G] dq <= upper``
    that DAQP and OSQP take (``rows``, ``lower``, ``upper``, built once by the assembly), and as
    the views ``A``, ``b``, ``G``, ``h``, ``lb``, ``ub`` of it. Change the right-hand sides with
    :meth:`with_h`, which keeps the two consistent. Missing bounds are :data:`INF`.

    Attributes:
        H: Hessian, shape (n, n).
        c: Linear cost, shape (n,).
        A: Equality rows, shape (k_eq, n).
        b: Equality right-hand sides, shape (k_eq,).
        weights: Weight ``W`` of each equality row in the relaxed problem, shape (k_eq,).
        G: Inequality rows ``G dq >= h``, shape (k, n).
        h: Their right-hand sides, shape (k,).
        slots: Stable identity of each row, shape (k,) int64, ascending.
        groups: The joint each row belongs to (the paper's step 3 picks one row per joint), shape (k,).
        lb: Lower bounds of ``dq``, shape (n,) [rad].
        ub: Upper bounds of ``dq``, shape (n,) [rad].
        rows: ``[A; G]``, shape (k_eq + k, n).
        lower: ``[lb; b; h]``, shape (n + k_eq + k,).
        upper: ``[ub; b; INF]``, shape (n + k_eq + k,).
        tasks: Names of the cost tasks, in order.
        equalities: Names of the equality tasks, in order.
        limits: Names of the limits, in slot order.
        offsets: Slot offset of each limit and the total slot count, shape (len(limits) + 1,).
    """

    H: NDArray
    c: NDArray
    A: NDArray
    b: NDArray
    weights: NDArray
    G: NDArray
    h: NDArray
    slots: NDArray
    groups: NDArray
    lb: NDArray
    ub: NDArray
    rows: NDArray
    lower: NDArray
    upper: NDArray
    tasks: tuple[str, ...]
    equalities: tuple[str, ...]
    limits: tuple[str, ...]
    offsets: NDArray

    @classmethod
    def stacked(cls, H: NDArray, c: NDArray, rows: NDArray, lower: NDArray, upper: NDArray, weights: NDArray,
                slots: NDArray, groups: NDArray, names: tuple, offsets: NDArray) -> QP:
        """The QP of the stacked form (``k_eq = weights.size``), with its views."""
        n, k = c.size, weights.size
        return cls(H, c, rows[:k], lower[n:n + k], weights, rows[k:], lower[n + k:], slots, groups, lower[:n],
                   upper[:n], rows, lower, upper, *names, offsets)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.c.size

    @property
    def total_slots(self) -> int:
        """Number of row slots of this problem shape."""
        return int(self.offsets[-1])

    def row(self, slot: int) -> tuple[str, int]:
        """``(limit name, key)`` of a row slot."""
        k = int(np.searchsorted(self.offsets, slot, side="right")) - 1
        return self.limits[k], int(slot - self.offsets[k])

    def with_h(self, h: NDArray) -> QP:
        """The same problem with the inequality right-hand sides ``h``."""
        lower = np.concatenate((self.lower[: self.n + self.b.size], h))
        return self._replace(h=lower[self.n + self.b.size:], lower=lower, b=lower[self.n: self.n + self.b.size],
                             lb=lower[: self.n])

    def without_recovery(self) -> QP:
        """The same step asking rows violated now for no push-out (``h <= 0``); then ``dq = 0`` keeps every row."""
        return self.with_h(np.minimum(self.h, 0.0))

    def relaxed(self) -> QP:
        """The equalities as penalties: ``+ sum_r W_r (A_r dq - b_r)^2``, every row and bound kept."""
        weighted = self.A.T * self.weights  # A^T W
        n, k = self.n, self.b.size
        return QP.stacked(self.H + 2.0 * weighted @ self.A, self.c - 2.0 * weighted @ self.b, self.rows[k:],
                          np.concatenate((self.lower[:n], self.lower[n + k:])),
                          np.concatenate((self.upper[:n], self.upper[n + k:])), self.weights[:0], self.slots,
                          self.groups, (self.tasks, (), self.limits), self.offsets)

    @property
    def minimum_motion(self) -> bool:
        """Whether the objective is the paper's ``w |dq|^2`` (eq. 9) alone, with ``w > 0``."""
        w = self.H[0, 0]
        return w > 0 and not self.c.any() and np.array_equal(self.H, w * np.eye(self.n))


def max_violation(qp: QP, dq: NDArray) -> float:
    """Largest violation of the rows and the box at ``dq`` (0 when all hold).

    Plain numpy, independent of the compiled check :meth:`~tenseg_sim.redundancy.Solver.solve`
    uses, so the tests check the guard against a second implementation.
    """
    v = max(0.0, float((qp.lb - dq).max()), float((dq - qp.ub).max()))
    if qp.h.size:
        v = max(v, float((qp.h - qp.G @ dq).max()))
    return v


def kkt_residuals(qp: QP, dq: NDArray) -> dict[str, float]:
    """KKT residuals of ``dq`` for the exact (equality) problem.

    Multipliers come from non-negative least squares on the stationarity condition
    ``H dq + c = A^T lam + G_act^T nu`` over the active rows and bounds (``nu >= 0``), so a zero
    ``stationarity`` certifies optimality.

    Returns:
        ``primal_eq`` (largest ``|A dq - b|``), ``primal_ineq`` (largest row or bound
        violation) and ``stationarity`` (norm of the residual).
    """
    from scipy.optimize import nnls

    tol = 1e-9
    rows = [qp.G[qp.G @ dq - qp.h <= tol]] if qp.G.size else []
    eye = np.eye(qp.n)
    rows += [eye[dq - qp.lb <= tol], -eye[qp.ub - dq <= tol]]
    active = np.vstack(rows) if rows else np.empty((0, qp.n))
    basis = np.vstack((qp.A, -qp.A, active)).T  # lam is free: lam+ - lam-
    _, resid = nnls(basis, qp.H @ dq + qp.c)
    eq = float(np.abs(qp.A @ dq - qp.b).max(initial=0.0))
    return {"primal_eq": eq, "primal_ineq": max_violation(qp, dq), "stationarity": float(resid)}
