"""The paper's objective: minimum joint motion, eq. (9)."""

from __future__ import annotations

from dataclasses import dataclass

from numpy.typing import NDArray

from tenseg_sim.redundancy.state import StepState
from tenseg_sim.redundancy.tasks.base import Task, add_identity, check_weight


@dataclass(frozen=True)
class MinimumMotion(Task):
    """``weight |dq|^2`` [1/rad^2]: the least joint motion (eq. 9)."""

    weight: float = 1.0
    name = "minimum_motion"

    def __post_init__(self) -> None:
        check_weight(self.weight, "tasks.minimum_motion.weight")

    def add(self, state: StepState, H: NDArray, c: NDArray) -> None:
        """``H += 2 w I``."""
        add_identity(H, c, self.weight, None)
