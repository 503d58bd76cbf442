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

Documentation: *Conventions* (``docs/conventions.md``).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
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


@numba.njit(cache=True, nogil=True)
def kernel(q: NDArray, b: float) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Compiled core of :func:`evaluate` (callable from other numba kernels).

    Returns:
        ``(joints (n, 2), ee (2,), joint_jacobians (n, 2, n), ee_jacobian (2, n))``.
    """
    n = q.size
    c = np.empty(n)
    s = np.empty(n)
    theta = 0.0
    for k in range(n):
        theta += q[k]
        c[k], s[k] = np.cos(theta), np.sin(theta)
    joints = np.empty((n, 2))
    joints[0, 0], joints[0, 1] = b, 0.0
    for k in range(1, n):
        joints[k, 0] = joints[k - 1, 0] + 2.0 * b * c[k - 1]
        joints[k, 1] = joints[k - 1, 1] + 2.0 * b * s[k - 1]
    ee = np.empty(2)
    ee[0], ee[1] = joints[n - 1, 0] + b * c[n - 1], joints[n - 1, 1] + b * s[n - 1]
    jac = np.zeros((n, 2, n))
    for i in range(1, n):  # dp_i/dq_s = 2b sum_{k=s}^{i-1} (-sin theta_k, cos theta_k), s < i (0-based)
        ax, ay = 0.0, 0.0
        for k in range(i - 1, -1, -1):
            ax -= 2.0 * b * s[k]
            ay += 2.0 * b * c[k]
            jac[i, 0, k], jac[i, 1, k] = ax, ay
    ee_jac = np.empty((2, n))
    for k in range(n):
        ee_jac[0, k] = jac[n - 1, 0, k] - b * s[n - 1]
        ee_jac[1, k] = jac[n - 1, 1, k] + b * c[n - 1]
    return joints, ee, jac, ee_jac


def forward(q: ArrayLike, b: float) -> tuple[NDArray, NDArray]:
    """Joint centres and end effector (eq. 1).

    Args:
        q: Joint angles, shape (n,) [rad].
        b: Triangle height [m].

    Returns:
        ``(joints, ee)``: shapes (n, 2) and (2,) [m].
    """
    joints, ee, _, _ = kernel(np.ascontiguousarray(q, dtype=float), float(b))
    return joints, ee


def evaluate(q: ArrayLike, b: float) -> Kinematics:
    """Forward kinematics with all Jacobians (eqs. 1-3).

    Args:
        q: Joint angles, shape (n,) [rad].
        b: Triangle height [m].

    Returns:
        The :class:`Kinematics` of ``q``.
    """
    return Kinematics(*kernel(np.ascontiguousarray(q, dtype=float), float(b)))


def reach(n: int, b: float) -> float:
    """Distance from the base to the end effector of the straight chain [m]."""
    return 2.0 * b * n


def closest_reachable(goal: ArrayLike, n: int, b: float, q_max: float, starts: int = 6) -> tuple[float, NDArray]:
    """Distance from ``goal`` to the set the end effector can reach with ``|q_i| <= q_max``.

    Bounded least squares (``scipy.optimize.least_squares``, analytic
    Jacobian) from a straight pose and uniform curls of several curvatures
    either way; the best local solution is returned, so a positive distance
    is an upper bound that is tight in practice for these chains.

    Args:
        goal: Target point, shape (2,) [m].
        n: Number of segments.
        b: Triangle height [m].
        q_max: Joint limit [rad].
        starts: Number of curl starting poses (plus the straight one).

    Returns:
        ``(distance [m], q [rad])`` of the best pose found.
    """
    from scipy.optimize import least_squares

    goal = np.asarray(goal, dtype=float)
    best_d, best_q = np.inf, np.zeros(n)
    for c in np.concatenate(([0.0], np.linspace(-0.9, 0.9, starts))) * q_max:
        res = least_squares(lambda q: kernel(q, b)[1] - goal, np.full(n, c), jac=lambda q: kernel(q, b)[3],
                            bounds=(-q_max, q_max), xtol=1e-12, ftol=1e-12, gtol=1e-12)
        d = float(np.linalg.norm(res.fun))
        if d < best_d:
            best_d, best_q = d, res.x
        if best_d < 1e-9:
            break
    return best_d, best_q
