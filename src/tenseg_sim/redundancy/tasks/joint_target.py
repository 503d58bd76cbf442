"""Track a joint configuration (``StepState.q_target``), e.g. the waypoints of a joint-space plan."""

from __future__ import annotations

from dataclasses import dataclass

from numpy.typing import NDArray

from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy.state import StepState
from tenseg_sim.redundancy.tasks.base import Task, add_identity, check_weight


@dataclass(frozen=True)
class JointTarget(Task):
    """``weight |q + dq - q_target|^2`` [1/rad^2]: move towards the step's joint target."""

    weight: float = 1.0
    name = "joint_target"

    def __post_init__(self) -> None:
        check_weight(self.weight, "tasks.joint_target.weight")

    def add(self, state: StepState, H: NDArray, c: NDArray) -> None:
        """``H += 2 w I``, ``c += 2 w (q - q_target)``.

        Raises:
            SolverError: The state has no joint target.
        """
        if state.q_target is None:
            raise SolverError("the joint_target task needs a joint target (StepState.q_target), and none was given")
        add_identity(H, c, self.weight, state.q - state.q_target)
