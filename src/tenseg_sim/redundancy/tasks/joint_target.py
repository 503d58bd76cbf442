"""Track a joint configuration (``StepState.q_target``), e.g. the waypoints of a joint-space plan.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.redundancy.tasks.base import IDENTITY, STATE_TARGET, IdentityTask, check_weight


@dataclass(frozen=True)
class JointTarget(IdentityTask):
    """``weight |q + dq - q_target|^2`` [1/rad^2]: move towards the step's joint target.

    Building a step with this task and no ``StepState.q_target`` raises
    :class:`~tenseg_sim.errors.SolverError`.
    """

    weight: float = 1.0
    name = "joint_target"

    def __post_init__(self) -> None:
        check_weight(self.weight, "tasks.joint_target.weight")

    def compiled(self, n: int) -> tuple[int, NDArray]:
        """``H += 2 w I``, ``c += 2 w (q - q_target)``."""
        return IDENTITY, np.array([self.weight, STATE_TARGET])
