"""The joint working limit on ``q + dq``."""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.redundancy.limits.base import Limit
from tenseg_sim.redundancy.state import StepState

#: Code of this limit in the compiled assembly.
WORKING = 10


@numba.njit(cache=True, nogil=True)
def working_kernel(q: NDArray, q_max: float, lb: NDArray, ub: NDArray) -> None:
    """``lb >= min(-q_max - q, 0)``, ``ub <= max(q_max - q, 0)`` in place."""
    for s in range(q.size):
        lb[s] = max(lb[s], min(-q_max - q[s], 0.0))
        ub[s] = min(ub[s], max(q_max - q[s], 0.0))


@dataclass(frozen=True)
class JointWorkingLimit(Limit):
    """``|q + dq| <= q_max`` (the robot's working limit), clipped so that ``dq = 0`` stays admissible.

    A joint that the physics carried past the limit may only come back.
    """

    name = "joint_working"

    def bounds(self, state: StepState, lb: NDArray, ub: NDArray) -> None:
        """See :func:`working_kernel`."""
        working_kernel(state.q, state.robot.working_limit, lb, ub)

    def compiled(self, n: int, a: float, b: float) -> tuple[int, NDArray]:
        """No parameters: the limit comes with the robot."""
        return WORKING, np.zeros(0)
