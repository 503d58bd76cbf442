"""Common interface of the redundancy-resolution solvers."""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy.problem import StepProblem

#: Largest violation of a safety row or limit any returned step may have [m] / [rad].
SAFETY_TOL = 1e-9


@dataclass(frozen=True)
class StepResult:
    """Outcome of one step.

    Attributes:
        dq: Joint increments, shape (n,) [rad].
        status: ``optimal`` (exact problem solved), ``relaxed`` (end-effector
            equality infeasible: the penalised problem was solved, every
            safety row and limit kept), ``not_optimal`` (the paper's method
            ended on a feasible point that fails the KKT sign conditions),
            ``fallback`` (the paper's method failed; the exact relaxed solver
            answered), ``held`` (OSQP did not converge: ``dq = 0``, which
            keeps every row), ``unsafe`` (the pinv baseline: no safety rows).
        ee_error: ``|J_e dq - dp|`` [m].
        active: Keys of the safety rows active at ``dq``.
        iterations: Solver iterations.
        solver: Solver name.
        detail: Free-text diagnosis (e.g. why the paper's method failed).
        problem: The problem actually solved (the given one, or its
            :meth:`~StepProblem.without_recovery` variant).
    """

    dq: NDArray
    status: str
    ee_error: float
    active: NDArray
    iterations: int
    solver: str
    detail: str = ""
    problem: StepProblem | None = None


class Solver(abc.ABC):
    """A redundancy-resolution method; :meth:`solve` guarantees safety rows hold."""

    name: str = ""
    #: Whether :meth:`solve` enforces the safety rows (False only for pinv).
    safe: bool = True

    def solve(self, problem: StepProblem) -> StepResult:
        """Solve one step.

        Rows violated at the current pose first ask for a bounded push-out;
        if that leaves no admissible step, the step is solved again asking
        them only not to approach (always admissible).

        Raises:
            SolverError: No admissible step exists or a returned step would
                violate a safety row or limit; carries the problem.
        """
        try:
            dq, status, iterations, detail = self._solve(problem)
        except SolverError:
            if not (problem.h > 0).any():
                raise
            problem = problem.without_recovery()
            dq, status, iterations, _ = self._solve(problem)
            detail = "recovery push-outs conflicted; asked for no approach"
        violation, active, error = _check(problem.G, problem.h, problem.keys, problem.lb, problem.ub,
                                          problem.ee_jacobian, problem.dp, dq)
        if self.safe and violation > SAFETY_TOL:
            raise SolverError(
                f"{self.name}: step violates a safety row or limit by {violation:.3g} (> {SAFETY_TOL:g})", problem
            )
        self._remember(problem, active)
        return StepResult(dq, status, error, active, iterations, self.name, detail, problem)

    @abc.abstractmethod
    def _solve(self, problem: StepProblem) -> tuple[NDArray, str, int, str]:
        """Return ``(dq, status, iterations, detail)``; raise SolverError if no step is found."""

    def _remember(self, problem: StepProblem, active: NDArray) -> None:  # noqa: B027 - optional hook
        """Hook for warm starts: the active row keys of the step just returned."""

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget warm-start state (start of a new run)."""


@numba.njit(cache=True, nogil=True)
def _check(G, h, keys, lb, ub, Je, dp, dq):
    """Largest violation, keys of the active rows (slack <= 1e-9), and |J_e dq - dp|, in one pass."""
    slack = G @ dq - h
    violation = max(0.0, np.max(lb - dq), np.max(dq - ub))
    if h.size:
        violation = max(violation, -np.min(slack))
    r = Je @ dq - dp
    return violation, keys[slack <= 1e-9], np.sqrt(r[0] ** 2 + r[1] ** 2)


def max_violation(problem: StepProblem, dq: NDArray) -> float:
    """Largest violation of the safety rows and the limits (0 when all hold).

    Plain numpy, independent of the compiled :func:`_check` that :meth:`Solver.solve`
    uses, so the tests check the guard against a second implementation.
    """
    p = problem
    v = max(0.0, float((p.lb - dq).max()), float((dq - p.ub).max()))
    if p.h.size:
        v = max(v, float((p.h - p.G @ dq).max()))
    return v
