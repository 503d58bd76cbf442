"""Common interface of the objective terms (tasks) of the step QP.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

import abc
from dataclasses import asdict
from typing import Any, ClassVar

import numba
from numpy.typing import NDArray

from tenseg_sim.config.validation import check_number
from tenseg_sim.redundancy.state import StepState


class Task(abc.ABC):  # noqa: B024 - every method has a default: a task overrides what it needs
    """A term of the step's objective, or (``equality = True``) a set of equality rows.

    A cost task adds ``weight |J dq - e|^2`` to the objective, i.e. ``2 w J^T J`` to ``H`` and
    ``-2 w J^T e`` to ``c`` (:meth:`add`); an equality task gives rows ``J dq = e`` and the
    weight each row gets in the relaxed problem (:meth:`equation`). Subclasses are frozen
    dataclasses of their parameters, validated on construction, with a registry ``name``.
    """

    name: ClassVar[str] = ""
    equality: ClassVar[bool] = False

    def add(self, state: StepState, H: NDArray, c: NDArray) -> None:  # noqa: B027 - cost tasks override
        """Add this task's cost block to ``H`` (n, n) and ``c`` (n,) in place."""

    def equation(self, state: StepState) -> tuple[NDArray, NDArray, NDArray]:
        """Equality tasks: ``(J, e, weights)``, the rows ``J dq = e`` and their relaxed-problem weights."""
        raise NotImplementedError(f"{self.name} is not an equality task")

    def compiled(self, n: int) -> tuple[int, NDArray] | None:
        """``(code, parameters)`` of this task in the compiled assembly; ``None`` assembles it in Python."""
        return None

    def to_dict(self) -> dict[str, Any]:
        """The task's parameters (recorded with every run)."""
        return asdict(self)  # type: ignore[call-overload]


#: Code of the identity tasks ``w |q + dq - target|^2`` in the compiled assembly.
IDENTITY = 1
#: Where an identity task's target comes from: none (``w |dq|^2``), its parameters, or the state.
NO_TARGET, FIXED_TARGET, STATE_TARGET = 0.0, 1.0, 2.0


@numba.njit(cache=True, nogil=True)
def identity_kernel(params: NDArray, q: NDArray, q_target: NDArray, H: NDArray, c: NDArray) -> None:
    """``H += 2 w I``, ``c += 2 w (q - target)``; ``params = [w, source, target...]``."""
    w, source = params[0], params[1]
    for s in range(q.size):
        H[s, s] += 2.0 * w
        if source == FIXED_TARGET:
            c[s] += 2.0 * w * (q[s] - params[2 + s])
        elif source == STATE_TARGET:
            c[s] += 2.0 * w * (q[s] - q_target[s])


class IdentityTask(Task):
    """A task ``w |q + dq - target|^2``: its :meth:`compiled` parameters say which target."""

    def add(self, state: StepState, H: NDArray, c: NDArray) -> None:
        """Add the block through the same kernel the compiled assembly uses."""
        _, params = self.compiled(state.n)
        target = state.q_target if state.q_target is not None else state.q[:0]
        if params[1] == STATE_TARGET and state.q_target is None:
            raise missing_target(self)
        identity_kernel(params, state.q, target, H, c)


def missing_target(task: Task) -> Exception:
    """The error of a joint-space task given no joint target."""
    from tenseg_sim.errors import SolverError

    return SolverError(f"the {task.name} task needs a joint target (StepState.q_target), and none was given")


def check_weight(value: Any, key: str) -> None:
    """A weight must be a finite number > 0 (else :class:`~tenseg_sim.errors.ScenarioError` naming ``key``)."""
    check_number(value, key, minimum=0.0)
