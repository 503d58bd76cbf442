"""The end-effector displacement, eq. (10): the equality of the paper's step.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.redundancy.state import StepState
from tenseg_sim.redundancy.tasks.base import Task, check_weight

#: Code of the end-effector equality in the compiled assembly.
END_EFFECTOR = 2


@dataclass(frozen=True)
class EndEffector(Task):
    """``J_e dq = dp`` (eq. 10), with ``dp`` the step's desired displacement (``StepState.dp``).

    Attributes:
        relax_weight: Weight ``W`` [1/m^2] of ``W |J_e dq - dp|^2`` in the relaxed problem,
            solved when the equality conflicts with the rows or the box.
    """

    relax_weight: float = 1e6
    name = "end_effector"
    equality = True

    def __post_init__(self) -> None:
        check_weight(self.relax_weight, "tasks.end_effector.relax_weight")

    def equation(self, state: StepState) -> tuple[NDArray, NDArray, NDArray]:
        """``(J_e, dp, [W, W])``."""
        return state.ee_jacobian, state.dp, np.full(2, self.relax_weight)

    def compiled(self, n: int) -> tuple[int, NDArray]:
        """Two equality rows ``J_e dq = dp`` weighted ``W`` when relaxed."""
        return END_EFFECTOR, np.array([self.relax_weight])
