"""The chain's rigid-body dynamics at a state, from MuJoCo's own routines: the tracker's and the estimator's model.

Documentation: *The closed loop* (``docs/closed-loop.md``).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray


class ChainDynamics:
    """The joint-space mass matrix and bias forces of a model at ``(q, v)``, in buffers reused by every call.

    Args:
        model: The controller's model of the robot (nominal parameters).
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.mass = np.empty((model.nv, model.nv))
        self.bias = np.empty(model.nv)

    def at(self, q: NDArray, v: NDArray) -> tuple[NDArray, NDArray]:
        """``(M(q), c(q, v))``: the mass matrix [kg m^2] and the bias forces (Coriolis, centrifugal, gravity) [N m].

        Both are this object's buffers, overwritten by the next call.
        """
        m, d = self.model, self.data
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_crb(m, d)
        mujoco.mj_fullM(m, d, self.mass)
        mujoco.mj_comVel(m, d)
        mujoco.mj_rne(m, d, 0, self.bias)
        return self.mass, self.bias
