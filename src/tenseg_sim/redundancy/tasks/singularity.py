"""A way out of the straight pose: a curl where the end effector cannot move along its path.

At the straight chain every column of ``J_e`` is perpendicular to the chain, so a step along the
chain (a goal straight inward) has no first-order solution: minimum motion answers ``dq = 0`` and
the reference never leaves the pose. This task acts only there -- where the share of ``J_e`` along
the needed direction ``u = dp / |dp|``, ``|J_e^T u| / |J_e|_F``, is below ``threshold`` -- and
then asks for a uniform curl of ``bend`` [rad]; the end-effector equality's relaxed weight keeps
the curl in the null space of ``J_e`` (the end effector does not swing sideways), which moves the
end effector inward at second order and gives ``J_e`` a component along ``u``. Elsewhere it adds
nothing: the step is bit-identical to the step without it (and the paper's solver still accepts it).

Documentation: *Controllers* (``docs/controllers.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.validation import check_number
from tenseg_sim.errors import ScenarioError
from tenseg_sim.redundancy.state import StepState
from tenseg_sim.redundancy.tasks.base import Task, check_weight

#: Code of this task in the compiled assembly.
SINGULARITY = 3
#: Share of ``J_e`` along the needed direction below which the pose counts as singular.
THRESHOLD = 0.01


@dataclass(frozen=True)
class SingularityEscape(Task):
    """``-2 bend s 1^T dq / sqrt(n)`` where the end effector has no way along ``dp``; nothing elsewhere.

    ``s = ±1`` curls towards the side of the needed direction (counter-clockwise when it lies
    along the chain). With the minimum-motion weight 1 the curl asked for is ``bend`` [rad] in norm.

    Attributes:
        bend: Size of the curl asked for per step [rad].
        threshold: Share ``|J_e^T u| / |J_e|_F`` below which the task acts, in (0, 1).
    """

    bend: float = 0.01
    threshold: float = THRESHOLD
    name = "singularity"

    def __post_init__(self) -> None:
        check_weight(self.bend, "tasks.singularity.bend")
        check_number(self.threshold, "tasks.singularity.threshold", minimum=0.0)
        if self.threshold >= 1.0:
            raise ScenarioError("tasks.singularity.threshold", f"must be in (0, 1), got {self.threshold!r}")

    def add(self, state: StepState, H: NDArray, c: NDArray) -> None:
        """Add the curl's linear cost through the compiled kernel."""
        escape_kernel(np.array([self.bend, self.threshold]), state.ee_jacobian, state.dp, c)

    def compiled(self, n: int) -> tuple[int, NDArray]:
        """The kernel :func:`escape_kernel` with ``[bend, threshold]``."""
        return SINGULARITY, np.array([self.bend, self.threshold])


@numba.njit(cache=True, nogil=True)
def alignment(ee_jac: NDArray, dp: NDArray) -> float:
    """``|J_e^T u| / |J_e|_F`` with ``u = dp / |dp|``, in [0, 1]: 0 where the end effector cannot move along ``dp``.

    Returns 1 for ``dp = 0`` (nothing is needed).
    """
    norm = np.sqrt(dp[0] ** 2 + dp[1] ** 2)
    size = np.sqrt(np.sum(ee_jac * ee_jac))
    if norm == 0.0 or size == 0.0:
        return 1.0
    g = (dp[0] * ee_jac[0] + dp[1] * ee_jac[1]) / norm
    return np.sqrt(np.sum(g * g)) / size


@numba.njit(cache=True, nogil=True)
def escape_kernel(params: NDArray, ee_jac: NDArray, dp: NDArray, c: NDArray) -> None:
    """``c -= 2 bend s / sqrt(n)`` per joint where :func:`alignment` is below the threshold.

    ``params = [bend, threshold]``.
    """
    if alignment(ee_jac, dp) >= params[1]:
        return
    n = c.size
    lateral = np.sum(ee_jac[0]) * dp[0] + np.sum(ee_jac[1]) * dp[1]  # the uniform curl's tip motion along dp
    sign = 1.0 if lateral >= 0.0 else -1.0
    for s in range(n):
        c[s] -= 2.0 * params[0] * sign / np.sqrt(n)
