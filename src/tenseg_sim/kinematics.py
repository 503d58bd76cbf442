"""Forward kinematics and Jacobians of the planar chain (paper eqs. 1-3).

The base is fixed at the origin and the chain points along +x at ``q = 0``.
With the absolute link angles ``theta_k = q_1 + ... + q_k``, joint centre 1 is
at ``(b, 0)`` and

    p_{i+1} = p_i + 2b (cos theta_i, sin theta_i),   i = 1 .. n-1
    p_e     = p_n + b  (cos theta_n, sin theta_n)

so ``dp_i/dq_s = 2b sum_{k=s}^{i-1} (-sin theta_k, cos theta_k)`` for
``s < i`` and zero otherwise. This is what eq. (2) means; the summation bounds
printed in the paper are garbled (the inner index reuses ``i`` and the column
``s`` lower bound runs past the upper one), so we derive from the geometry.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray


class Kinematics(NamedTuple):
    """Positions and Jacobians of one configuration.

    Attributes:
        joints: Joint centres ``p_1 .. p_n``, shape (n, 2) [m].
        ee: End-effector position ``p_e``, shape (2,) [m].
        joint_jacobians: ``J_i``, shape (n, 2, n) [m/rad].
        ee_jacobian: ``J_e``, shape (2, n) [m/rad].
    """

    joints: NDArray
    ee: NDArray
    joint_jacobians: NDArray
    ee_jacobian: NDArray


def forward(q: ArrayLike, b: float) -> tuple[NDArray, NDArray]:
    """Joint centres and end effector (eq. 1).

    Args:
        q: Joint angles, shape (n,) [rad].
        b: Triangle height [m].

    Returns:
        ``(joints, ee)``: shapes (n, 2) and (2,) [m].
    """
    theta = np.cumsum(np.asarray(q, dtype=float))
    u = np.stack((np.cos(theta), np.sin(theta)), axis=1)
    joints = np.empty_like(u)
    joints[0] = (b, 0.0)
    np.cumsum(2.0 * b * u[:-1], axis=0, out=joints[1:])
    joints[1:] += joints[0]
    return joints, joints[-1] + b * u[-1]


def evaluate(q: ArrayLike, b: float) -> Kinematics:
    """Forward kinematics with all Jacobians (eqs. 1-3), vectorised.

    Args:
        q: Joint angles, shape (n,) [rad].
        b: Triangle height [m].

    Returns:
        The :class:`Kinematics` of ``q``.
    """
    q = np.asarray(q, dtype=float)
    n = q.size
    theta = np.cumsum(q)
    perp = np.stack((-np.sin(theta), np.cos(theta)), axis=0)  # (2, n)
    joints, ee = forward(q, b)
    # C[:, k] = 2b * sum_{k' < k} perp[:, k']  (k = 0..n), so that
    # dp_i/dq_s = C[:, i-1] - C[:, s-1] for s < i (1-based).
    c = np.zeros((2, n + 1))
    np.cumsum(2.0 * b * perp, axis=1, out=c[:, 1:])
    jac = c[:, :n, None].transpose(1, 0, 2) - c[None, :, :n]  # (i, 2, s)
    jac *= np.tril(np.ones((n, n)), -1)[:, None, :]
    ee_jac = jac[-1] + b * perp[:, -1:]
    return Kinematics(joints, ee, jac, ee_jac)


def reach(n: int, b: float) -> float:
    """Distance from the base to the end effector of the straight chain [m]."""
    return 2.0 * b * n
