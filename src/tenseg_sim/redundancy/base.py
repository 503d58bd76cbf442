"""Common interface of the redundancy-resolution solvers: the relaxed problem, the retry, the check.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

import abc
from typing import ClassVar, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy.qp import QP

#: Largest violation of a row or bound any returned step may have [m] / [rad].
SAFETY_TOL = 1e-9


class Infeasible(SolverError):
    """The equality tasks cannot hold together with the rows and the box (the relaxed problem may)."""


class Unsupported(SolverError):
    """The solver cannot solve this kind of problem (e.g. the paper's method and a posture task)."""


class StepResult(NamedTuple):
    """Outcome of one step.

    Attributes:
        dq: Joint increments, shape (n,) [rad].
        status: ``optimal`` (the exact problem solved), ``relaxed`` (the equalities were
            infeasible: the penalised problem was solved, every row and bound kept),
            ``not_optimal`` (the paper's method ended on a feasible point that fails the KKT
            sign conditions), ``fallback`` (the paper's method failed; the exact solver
            answered), ``held`` (OSQP did not converge: ``dq = 0``, which keeps every row),
            ``unsafe`` (the pinv baseline: no rows).
        ee_error: ``|A dq - b|``, the equality residual (the end effector's) [m].
        active: Slots of the rows active at ``dq``.
        iterations: Solver iterations.
        solver: Solver name.
        detail: Free-text diagnosis (e.g. why the paper's method failed).
        problem: The problem actually solved (the given one, or its
            :meth:`~tenseg_sim.redundancy.QP.without_recovery` variant).
    """

    dq: NDArray
    status: str
    ee_error: float
    active: NDArray
    iterations: int
    solver: str
    detail: str = ""
    problem: QP | None = None


class Solver(abc.ABC):
    """A redundancy-resolution method; :meth:`solve` guarantees that the rows and the box hold.

    A subclass implements :meth:`_solve` for the exact problem, raising :class:`Infeasible` when
    its equalities cannot hold; the base class then solves the relaxed problem
    (:meth:`~tenseg_sim.redundancy.QP.relaxed`), retries without recovery push-outs when those
    conflict, and checks the step. Register it with
    :func:`~tenseg_sim.redundancy.register_solver` to make it selectable by presets.
    """

    name: ClassVar[str] = ""
    #: Whether :meth:`solve` enforces the rows (False only for pinv).
    safe: ClassVar[bool] = True

    def solve(self, problem: QP) -> StepResult:
        """Solve one step.

        Rows violated at the current pose first ask for a bounded push-out; if that leaves no
        admissible step, the step is solved again asking them only not to approach (always
        admissible).

        Raises:
            Unsupported: The solver cannot solve this kind of problem.
            SolverError: No admissible step exists, or a returned step would violate a row or
                bound; carries the problem.
        """
        self.check(problem)
        try:
            dq, status, iterations, detail = self._attempt(problem)
        except SolverError:
            if not (problem.h > 0).any():
                raise
            problem = problem.without_recovery()
            dq, status, iterations, _ = self._attempt(problem)
            detail = "recovery push-outs conflicted; asked for no approach"
        violation, active, error = _check(problem.G, problem.h, problem.slots, problem.lb, problem.ub, problem.A,
                                          problem.b, dq)
        if self.safe and violation > SAFETY_TOL:
            raise SolverError(
                f"{self.name}: step violates a safety row or limit by {violation:.3g} (> {SAFETY_TOL:g})", problem
            )
        self._remember(problem, active)
        return StepResult(dq, status, error, active, iterations, self.name, detail, problem)

    def _attempt(self, problem: QP) -> tuple[NDArray, str, int, str]:
        """The exact problem, or the relaxed one when its equalities are infeasible."""
        try:
            return self._solve(problem)
        except Infeasible:
            dq, status, iterations, detail = self._solve(problem.relaxed())
            return dq, "relaxed" if status == "optimal" else status, iterations, detail

    def check(self, problem: QP) -> None:  # noqa: B027 - solvers with restrictions override
        """Raise :class:`Unsupported` if this solver cannot solve ``problem``."""

    @abc.abstractmethod
    def _solve(self, problem: QP) -> tuple[NDArray, str, int, str]:
        """Return ``(dq, status, iterations, detail)``; raise :class:`Infeasible` or :class:`SolverError`."""

    def _remember(self, problem: QP, active: NDArray) -> None:  # noqa: B027 - optional hook
        """Hook for warm starts: the active row slots of the step just returned."""

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget warm-start state (start of a new run)."""

    def warm_state(self) -> NDArray | None:
        """The warm-start state carried to the next step, a boolean array; ``None`` where it cannot be restored.

        With the problem it determines the step, so a reference can take a logged step again
        (:class:`~tenseg_sim.control.reference.StepLog`); a solver without it never replays.
        """
        return None

    def restore_warm_state(self, state: NDArray) -> None:
        """Carry ``state`` (of :meth:`warm_state`) to the next step."""
        raise NotImplementedError(f"{self.name} cannot restore a warm-start state")


def require_minimum_motion(solver: Solver, problem: QP) -> None:
    """The check of the solvers that implement the paper's objective only (eq. 9).

    Raises:
        Unsupported: ``problem`` has another objective; the message names its tasks.
    """
    if not problem.minimum_motion:
        raise Unsupported(f"{solver.name} solves only the paper's objective, minimum joint motion (eq. 9); this "
                          f"step has the cost tasks {', '.join(problem.tasks) or 'none'}: use daqp or osqp", problem)


@numba.njit(cache=True, nogil=True)
def _check(G, h, slots, lb, ub, A, b, dq):
    """Largest violation, slots of the active rows (slack <= 1e-9), and |A dq - b|, in one pass."""
    violation = max(0.0, np.max(lb - dq), np.max(dq - ub))
    active = slots[:0]
    if h.size:
        slack = G @ dq - h
        violation = max(violation, -np.min(slack))
        active = slots[slack <= 1e-9]
    r = A @ dq - b if b.size else np.zeros(1)
    return violation, active, np.sqrt(np.sum(r * r))
