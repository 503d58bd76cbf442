"""Common interface of the redundancy-resolution solvers."""

from __future__ import annotations

import abc
from dataclasses import dataclass, replace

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
            answered), ``unsafe`` (the pinv baseline: no safety rows).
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
            result = self._solve(problem)
        except SolverError:
            if not np.any(problem.h > 0):
                raise
            problem = problem.without_recovery()
            result = replace(self._solve(problem), detail="recovery push-outs conflicted; asked for no approach")
        result = replace(result, problem=problem)
        if self.safe:
            violation = max_violation(problem, result.dq)
            if violation > SAFETY_TOL:
                raise SolverError(
                    f"{self.name}: step violates a safety row or limit by {violation:.3g} (> {SAFETY_TOL:g})",
                    problem,
                )
        return result

    @abc.abstractmethod
    def _solve(self, problem: StepProblem) -> StepResult: ...

    def reset(self) -> None:
        """Forget warm-start state (start of a new run)."""


def max_violation(problem: StepProblem, dq: NDArray) -> float:
    """Largest violation of the safety rows and the limits (0 when all hold)."""
    p = problem
    v = max(float(np.max(p.lb - dq, initial=0.0)), float(np.max(dq - p.ub, initial=0.0)))
    if p.G.size:
        v = max(v, float(np.max(p.h - p.G @ dq, initial=0.0)))
    return v


def active_keys(problem: StepProblem, dq: NDArray, tol: float = 1e-9) -> NDArray:
    """Keys of the safety rows that hold with equality at ``dq``."""
    if not problem.G.size:
        return np.empty(0, dtype=np.int64)
    return problem.keys[problem.G @ dq - problem.h <= tol]


def ee_error(problem: StepProblem, dq: NDArray) -> float:
    """``|J_e dq - dp|`` [m]."""
    return float(np.linalg.norm(problem.ee_jacobian @ dq - problem.dp))
