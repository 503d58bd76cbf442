"""Forward kinematics and Jacobians of the spatial chain (alternating yaw and pitch modules).

Conventions of ``docs/spatial.md``: the base is fixed at the origin, ``z`` is up and the chain
points along ``+x`` when every angle is 0. Module ``k`` (``k = 1 .. n``, stored 0-based as
``q[k - 1]``) turns link ``k`` about the local axis ``e_k`` of link ``k - 1``: ``e_k = z`` (yaw)
for odd ``k``, ``e_k = y`` (pitch) for even ``k``. With ``R_0 = I``::

    R_k = R_{k-1} Rot(e_k, q_k)
    p_1 = (b, 0, 0),   p_{k+1} = p_k + 2b R_k x,   ee = p_n + b R_n x

Joint ``k`` sits at ``p_k`` with the world axis ``a_k = R_{k-1} e_k``, and it moves every link
from ``k`` on, so a point ``r`` rigid with link ``i`` has the Jacobian column
``J_r[:, k] = a_k x (r - p_k)`` for ``k <= i`` and 0 otherwise. With every pitch angle 0 the chain
is the planar chain of :mod:`tenseg_sim.robot.kinematics` in the plane ``z = 0``.

Public API (arrays are 0-based: row ``k - 1`` holds joint ``k``):

- :func:`hinge_axes` ``(n) -> (n, 3)``: the local axes ``e_k``.
- :func:`kernel` ``(q, b) -> (joints (n, 3), rotations (n + 1, 3, 3), ee (3,), axes (n, 3),
  ee_jacobian (3, n))``: ``rotations[k]`` is ``R_k`` (``k = 0 .. n``), ``axes`` the world axes
  ``a_k``. Compiled (numba), callable from other kernels.
- :func:`forward` ``(q, b) -> (joints, ee)``: the positions only.
- :func:`point_jacobian` ``(joints, axes, point, link) -> (3, n)``: the Jacobian of a point rigid
  with link ``link`` (``0 .. n``; link 0 is the base). Compiled.
- :func:`reach` ``(n, b)``: ``2bn``, the straight chain's distance from the base.

Documentation: *The spatial manipulator* (``docs/spatial.md``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

_JIT = {"cache": True, "nogil": True}


@numba.njit(**_JIT)
def hinge_axes(n: int) -> NDArray:
    """Local hinge axes ``e_k``: ``z`` for odd ``k`` (yaw), ``y`` for even ``k`` (pitch), shape (n, 3)."""
    out = np.zeros((n, 3))
    for j in range(n):
        if j % 2 == 0:
            out[j, 2] = 1.0
        else:
            out[j, 1] = 1.0
    return out


@numba.njit(**_JIT)
def _turn(r: NDArray, t: float, pitch: bool, out: NDArray) -> None:
    """``out = r Rot(e, t)`` with ``e = y`` (pitch) or ``z`` (yaw)."""
    c, s = np.cos(t), np.sin(t)
    for i in range(3):
        x, y, z = r[i, 0], r[i, 1], r[i, 2]
        if pitch:  # Rot(y, t): x' = c x - s z, z' = s x + c z
            out[i, 0], out[i, 1], out[i, 2] = c * x - s * z, y, s * x + c * z
        else:  # Rot(z, t): x' = c x + s y, y' = -s x + c y
            out[i, 0], out[i, 1], out[i, 2] = c * x + s * y, -s * x + c * y, z


@numba.njit(**_JIT)
def point_jacobian(joints: NDArray, axes: NDArray, point: NDArray, link: int) -> NDArray:
    """Jacobian of a point rigid with link ``link``: column ``k`` is ``a_k x (point - p_k)`` for joints ``k <= link``.

    Args:
        joints: Joint centres, shape (n, 3) [m].
        axes: World hinge axes, shape (n, 3).
        point: The point, shape (3,) [m].
        link: Its link, ``0 .. n`` (0: the base, whose points never move).

    Returns:
        ``dpoint/dq``, shape (3, n) [m/rad]; the columns of joints beyond ``link`` are 0.
    """
    n = joints.shape[0]
    out = np.zeros((3, n))
    for j in range(min(link, n)):
        rx, ry, rz = point[0] - joints[j, 0], point[1] - joints[j, 1], point[2] - joints[j, 2]
        out[0, j] = axes[j, 1] * rz - axes[j, 2] * ry
        out[1, j] = axes[j, 2] * rx - axes[j, 0] * rz
        out[2, j] = axes[j, 0] * ry - axes[j, 1] * rx
    return out


@numba.njit(**_JIT)
def kernel(q: NDArray, b: float) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """Forward kinematics with the end-effector Jacobian (see the module docstring).

    Args:
        q: Joint angles, shape (n,) [rad].
        b: Triangle height [m].

    Returns:
        ``(joints (n, 3) [m], rotations (n + 1, 3, 3), ee (3,) [m], axes (n, 3),
        ee_jacobian (3, n) [m/rad])``.
    """
    n = q.size
    rot = np.empty((n + 1, 3, 3))
    rot[0] = np.eye(3)
    joints = np.empty((n, 3))
    axes = np.empty((n, 3))
    joints[0, 0], joints[0, 1], joints[0, 2] = b, 0.0, 0.0
    for k in range(n):
        e = 1 if k % 2 == 1 else 2
        _turn(rot[k], q[k], e == 1, rot[k + 1])
        for c in range(3):
            axes[k, c] = rot[k, c, e]  # R_{k-1} e_k
            if k + 1 < n:
                joints[k + 1, c] = joints[k, c] + 2.0 * b * rot[k + 1, c, 0]
    ee = joints[n - 1] + b * rot[n][:, 0]
    return joints, rot, ee, axes, point_jacobian(joints, axes, ee, n)


def forward(q: ArrayLike, b: float) -> tuple[NDArray, NDArray]:
    """Joint centres and end effector.

    Args:
        q: Joint angles, shape (n,) [rad].
        b: Triangle height [m].

    Returns:
        ``(joints, ee)``: shapes (n, 3) and (3,) [m].
    """
    joints, _, ee, _, _ = kernel(np.ascontiguousarray(q, dtype=float), float(b))
    return joints, ee


def reach(n: int, b: float) -> float:
    """Distance from the base to the end effector of the straight chain [m]."""
    return 2.0 * b * n
