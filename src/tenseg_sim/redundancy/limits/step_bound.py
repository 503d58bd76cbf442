"""The per-step bound: how far one step may move a joint, and any body point through it.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.validation import check_number
from tenseg_sim.redundancy.limits.base import Limit
from tenseg_sim.redundancy.state import StepState

#: Code of a constant symmetric box in the compiled assembly.
BOX = 11


@numba.njit(cache=True, nogil=True)
def box_kernel(bound: NDArray, lb: NDArray, ub: NDArray) -> None:
    """``-bound <= dq <= bound`` intersected with the box in place."""
    for s in range(bound.size):
        lb[s] = max(lb[s], -bound[s])
        ub[s] = min(ub[s], bound[s])


@dataclass(frozen=True)
class StepBound(Limit):
    """``|dq_s| <= min(dq_max, point_step / R_s)``.

    ``R_s = 2b (n - s) + b + a`` is the longest distance from joint ``s`` to a body point it moves,
    so no single joint's step moves any body point by more than ``point_step``: heavy proximal
    joints (long lever arms) move slowly and the light distal ones carry fast motions.

    Attributes:
        dq_max: Bound of every joint [rad]; at the control rate it bounds the joint speeds.
        point_step: Largest displacement of any body point in one step [m] (the reference also
            scales down a step whose combined motion exceeds it).
    """

    dq_max: float = 0.01
    point_step: float = 0.002
    name = "step_bound"

    def slowed(self, factor: float) -> StepBound:
        """Both per-step bounds scaled by ``factor``."""
        return replace(self, dq_max=self.dq_max * factor, point_step=self.point_step * factor)

    def __post_init__(self) -> None:
        check_number(self.dq_max, "limits.step_bound.dq_max", minimum=0.0)
        check_number(self.point_step, "limits.step_bound.point_step", minimum=0.0)

    def bound(self, n: int, a: float, b: float) -> NDArray:
        """The bound of each joint [rad]."""
        lever = 2.0 * b * (n - 1 - np.arange(n)) + b + a
        return np.minimum(self.dq_max, self.point_step / lever)

    def bounds(self, state: StepState, lb: NDArray, ub: NDArray) -> None:
        """``lb >= -bound``, ``ub <= bound``."""
        box_kernel(self.bound(state.n, state.robot.a, state.robot.b), lb, ub)

    def compiled(self, n: int, a: float, b: float) -> tuple[int, NDArray]:
        """The bound of each joint."""
        return BOX, self.bound(n, a, b)
