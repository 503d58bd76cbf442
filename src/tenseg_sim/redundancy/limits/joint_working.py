"""The joint working limit on ``q + dq``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.redundancy.limits.base import Limit
from tenseg_sim.redundancy.state import StepState


@dataclass(frozen=True)
class JointWorkingLimit(Limit):
    """``|q + dq| <= q_max`` (the robot's working limit), clipped so that ``dq = 0`` stays admissible.

    A joint that the physics carried past the limit may only come back.
    """

    name = "joint_working"

    def bounds(self, state: StepState, lb: NDArray, ub: NDArray) -> None:
        """``lb >= min(-q_max - q, 0)``, ``ub <= max(q_max - q, 0)``."""
        q_max = state.robot.working_limit
        np.maximum(lb, np.minimum(-q_max - state.q, 0.0), out=lb)
        np.minimum(ub, np.maximum(q_max - state.q, 0.0), out=ub)
