"""A posture (mid-range) term: keeps the joints near a reference configuration.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.errors import ScenarioError
from tenseg_sim.redundancy.tasks.base import FIXED_TARGET, IDENTITY, IdentityTask, check_weight


@dataclass(frozen=True)
class Posture(IdentityTask):
    """``weight |q + dq - q_ref|^2`` [1/rad^2].

    Attributes:
        weight: Weight of the term.
        target: ``q_ref`` [rad]; empty means the middle of the working range, ``q = 0``.
    """

    weight: float = 1e-3
    target: tuple[float, ...] = ()
    name = "posture"

    def __post_init__(self) -> None:
        check_weight(self.weight, "tasks.posture.weight")
        if not all(np.isfinite(self.target)):
            raise ScenarioError("tasks.posture.target", f"must be finite, got {list(self.target)}")

    def compiled(self, n: int) -> tuple[int, NDArray]:
        """``H += 2 w I``, ``c += 2 w (q - q_ref)``."""
        if self.target and len(self.target) != n:
            raise ScenarioError("tasks.posture.target", f"must have {n} angles, got {len(self.target)}")
        target = np.asarray(self.target, dtype=float) if self.target else np.zeros(n)
        return IDENTITY, np.concatenate(([self.weight, FIXED_TARGET], target))
