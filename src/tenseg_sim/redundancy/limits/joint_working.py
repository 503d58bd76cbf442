"""The joint working limit on ``q + dq``.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.redundancy.limits.base import Limit, check_gain
from tenseg_sim.redundancy.state import StepState

#: Code of this limit in the compiled assembly.
WORKING = 10


@numba.njit(cache=True, nogil=True)
def working_kernel(q: NDArray, q_max: float, gain: float, lb: NDArray, ub: NDArray) -> None:
    """``lb >= min(-gain (q_max + q), 0)``, ``ub <= max(gain (q_max - q), 0)`` in place."""
    for s in range(q.size):
        lb[s] = max(lb[s], min(-gain * (q_max + q[s]), 0.0))
        ub[s] = min(ub[s], max(gain * (q_max - q[s]), 0.0))


@dataclass(frozen=True)
class JointWorkingLimit(Limit):
    """``|q + dq| <= q_max`` (the robot's working limit), clipped so that ``dq = 0`` stays admissible.

    A joint that the physics carried past the limit may only come back. With ``gain < 1`` a step
    closes at most that fraction of the way left to the limit (a velocity damper, as mink's
    ``ConfigurationLimit``): the joint slows down on its way to the limit instead of stopping
    there within one step, which the hinges of a long chain cannot follow
    (:mod:`tenseg_sim.control.governor`).

    Attributes:
        gain: Fraction of the way to the limit one step may close, in (0, 1]; 1 is the hard limit.
    """

    gain: float = 1.0
    name = "joint_working"

    def __post_init__(self) -> None:
        check_gain(self.gain, "limits.joint_working.gain")

    def bounds(self, state: StepState, lb: NDArray, ub: NDArray) -> None:
        """See :func:`working_kernel`."""
        working_kernel(state.q, state.robot.working_limit, self.gain, lb, ub)

    def compiled(self, n: int, a: float, b: float) -> tuple[int, NDArray]:
        """``[gain]`` (the limit itself comes with the robot)."""
        return WORKING, np.array([self.gain])
