"""Common interface of the objective terms (tasks) of the step QP."""

from __future__ import annotations

import abc
from dataclasses import asdict
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.redundancy.state import StepState
from tenseg_sim.validation import check_number


class Task(abc.ABC):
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

    def to_dict(self) -> dict[str, Any]:
        """The task's parameters (recorded with every run)."""
        return asdict(self)  # type: ignore[call-overload]


def add_identity(H: NDArray, c: NDArray, weight: float, offset: NDArray | None) -> None:
    """Add ``weight |dq + offset|^2`` (``offset = q - target``) to the objective in place."""
    H.flat[:: H.shape[0] + 1] += 2.0 * weight
    if offset is not None:
        c += 2.0 * weight * offset


def check_weight(value: Any, key: str) -> None:
    """A weight must be a finite number > 0 (else :class:`~tenseg_sim.errors.ScenarioError` naming ``key``)."""
    check_number(value, key, minimum=0.0)
