"""The paper's objective: minimum joint motion, eq. (9).

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.redundancy.tasks.base import IDENTITY, NO_TARGET, IdentityTask, check_weight


@dataclass(frozen=True)
class MinimumMotion(IdentityTask):
    """``weight |dq|^2`` [1/rad^2]: the least joint motion (eq. 9)."""

    weight: float = 1.0
    name = "minimum_motion"

    def __post_init__(self) -> None:
        check_weight(self.weight, "tasks.minimum_motion.weight")

    def compiled(self, n: int) -> tuple[int, NDArray]:
        """``H += 2 w I``."""
        return IDENTITY, np.array([self.weight, NO_TARGET])
