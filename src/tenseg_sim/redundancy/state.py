"""The per-step state every task and limit reads: evaluated once, in one compiled call.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tenseg_sim.config.scenario import Robot
from tenseg_sim.robot import kinematics


class StepState(NamedTuple):
    """Configuration, its kinematics, the scene and the step's targets.

    Attributes:
        q: Joint angles, shape (n,) [rad].
        joints: Joint centres ``p_1 .. p_n``, shape (n, 2) [m].
        ee: End-effector position, shape (2,) [m].
        joint_jacobians: ``J_i``, shape (n, 2, n) [m/rad].
        ee_jacobian: ``J_e``, shape (2, n) [m/rad].
        robot: Geometry and joint limits.
        centers: Obstacle centres, shape (m, 2) [m].
        radii: Obstacle radii, shape (m,) [m].
        dp: Desired end-effector displacement of this step, shape (2,) [m].
        q_target: Joint configuration a joint-space task tracks, shape (n,) [rad], or ``None``.
    """

    q: NDArray
    joints: NDArray
    ee: NDArray
    joint_jacobians: NDArray
    ee_jacobian: NDArray
    robot: Robot
    centers: NDArray
    radii: NDArray
    dp: NDArray
    q_target: NDArray | None = None

    @classmethod
    def evaluate(cls, q: ArrayLike, robot: Robot, centers: ArrayLike, radii: ArrayLike, dp: ArrayLike = (0.0, 0.0),
                 q_target: ArrayLike | None = None) -> StepState:
        """Forward kinematics and every Jacobian at ``q`` (one call of :func:`tenseg_sim.robot.kinematics.kernel`).

        Args:
            q: Joint angles, shape (n,) [rad].
            robot: The manipulator.
            centers: Obstacle centres, shape (m, 2) [m].
            radii: Obstacle radii, shape (m,) [m].
            dp: Desired end-effector displacement [m].
            q_target: Joint target of a joint-space task [rad].
        """
        q = _floats(q)
        joints, ee, jac, ee_jac = kinematics.kernel(q, robot.b)
        target = None if q_target is None else _floats(q_target)
        return cls(q, joints, ee, jac, ee_jac, robot, _floats(centers).reshape(-1, 2), _floats(radii).reshape(-1),
                   _floats(dp), target)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q.size


def _floats(x: ArrayLike) -> NDArray:
    """``x`` as a contiguous float64 array (itself when it already is one: the per-step fast path)."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.flags.c_contiguous:
        return x
    return np.ascontiguousarray(x, dtype=float)
