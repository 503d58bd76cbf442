"""Gravity statics of the spatial chain: the distal chain's weight, the commands that hold it, buckling.

Every module is the planar segment, so its springs hold a hinge torque by the planar tension split
(:func:`tenseg_sim.robot.statics.torque_commands`). With gravity on (``-9.81 z``) the springs of
hinge ``k`` must carry the weight of links ``k .. n``: the generalised gravity force

    tau_g,k = sum_{i >= k} m_i g . J_{c_i}[:, k] = a_k . sum_{i >= k} (c_i - p_k) x m_i g

(``c_i`` the centre of mass of link ``i``, ``a_k`` the world hinge axis), and the commands make the
springs exert ``-tau_g``. A pose is holdable when no hinge saturates and the total stiffness,
the springs' diagonal ``K(q)`` plus the Hessian of the gravitational potential
(``-d tau_g / dq``), is positive definite; otherwise the chain buckles.

Masses: each triangle is a prism of ``DENSITY``, area ``a b`` and thickness ``THICKNESS``, whose
centre of mass is the triangle's centroid, ``2b/3`` from its apex. Link ``k < n`` carries two
(apexes at ``p_k`` and ``p_{k+1}``): centre of mass ``p_k + b R_k x``; link ``n`` one,
``p_n + (2b/3) R_n x``. These are MuJoCo's masses of the model's meshes.

Public API: :func:`link_masses`, :func:`gravity_torques`, :func:`gravity_stiffness`,
:func:`commands` (what the controller sends: rest lengths holding ``q``, raising
:class:`~tenseg_sim.errors.StaticsError` naming the hinge where the pose cannot be held).

Documentation: *The spatial manipulator* (``docs/spatial.md``, *Statics and gravity*).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tenseg_sim.errors import StaticsError
from tenseg_sim.robot import spatial_kinematics, statics
from tenseg_sim.robot.segment import DENSITY, THICKNESS, working_limit
from tenseg_sim.robot.statics import Commands

#: Gravitational acceleration [m/s^2], along -z when the robot's gravity is on.
GRAVITY = 9.81
#: Step of the central differences of the gravity stiffness [rad].
FD_STEP = 1e-6


class Chain(Protocol):
    """What the statics read of a robot (:class:`~tenseg_sim.config.spatial_scenario.SpatialRobot`)."""

    segments: int
    a: float
    b: float
    stiffness: float
    preload: float
    gravity: bool


def link_masses(n: int, a: float, b: float) -> tuple[NDArray, NDArray]:
    """Masses of links ``1 .. n`` and their centres of mass along the link.

    Args:
        n: Number of segments.
        a: Half base width [m].
        b: Triangle height [m].

    Returns:
        ``(mass [kg], offset [m])``, each shape (n,): link ``k``'s centre of mass is
        ``p_k + offset R_k x``.
    """
    triangle = DENSITY * a * b * THICKNESS
    mass, offset = np.full(n, 2.0 * triangle), np.full(n, b)
    mass[-1], offset[-1] = triangle, 2.0 * b / 3.0
    return mass, offset


def gravity_torques(q: ArrayLike, a: float, b: float) -> NDArray:
    """Generalised gravity force on every hinge at the angles ``q`` [N m] (``-dV/dq``).

    Args:
        q: Joint angles, shape (n,) [rad].
        a: Half base width [m].
        b: Triangle height [m].

    Returns:
        ``tau_g``, shape (n,): the torque the distal chain's weight exerts about each hinge.
    """
    q = np.ascontiguousarray(q, dtype=float)
    joints, rot, _, axes, _ = spatial_kinematics.kernel(q, float(b))
    mass, offset = link_masses(q.size, a, b)
    com = joints + offset[:, None] * rot[1:, :, 0]
    force = mass[:, None] * np.array([0.0, 0.0, -GRAVITY])
    distal_force = np.cumsum(force[::-1], axis=0)[::-1]
    distal_moment = np.cumsum(np.cross(com, force)[::-1], axis=0)[::-1]  # about the origin
    return np.einsum("ij,ij->i", axes, distal_moment - np.cross(joints, distal_force))


def gravity_stiffness(q: ArrayLike, a: float, b: float) -> NDArray:
    """Hessian of the gravitational potential, ``-d tau_g / dq`` (central differences, symmetrised) [N m/rad].

    Args:
        q: Joint angles, shape (n,) [rad].
        a: Half base width [m].
        b: Triangle height [m].

    Returns:
        Shape (n, n); negative directions soften the springs (the chain buckles where the sum
        with the springs' stiffness is not positive definite).
    """
    q = np.asarray(q, dtype=float)
    step = FD_STEP * np.eye(q.size)
    cols = [(gravity_torques(q - d, a, b) - gravity_torques(q + d, a, b)) / (2.0 * FD_STEP) for d in step]
    hessian = np.array(cols).T
    return 0.5 * (hessian + hessian.T)


def commands(q: ArrayLike, robot: Chain, min_tension: float = 0.1, max_tension: float = 3.0) -> Commands:
    """Rest lengths that hold the angles ``q``, against gravity if ``robot.gravity``.

    Without gravity these are :func:`tenseg_sim.robot.statics.inverse`; with it
    :func:`tenseg_sim.robot.statics.torque_commands` of ``-tau_g`` (the same tension split, floor and cap).

    Args:
        q: Joint targets, shape (n,) [rad].
        robot: Its ``a``, ``b``, ``stiffness``, ``preload`` and ``gravity``.
        min_tension: Smallest tension, as a fraction of the preload.
        max_tension: Largest tension, as a fraction of the preload.

    Returns:
        The :class:`~tenseg_sim.robot.statics.Commands` (their ``stiffness``: the springs' diagonal).

    Raises:
        StaticsError: A target is outside the working limit, a hinge saturates (its springs cannot
            carry the distal chain's weight) or the total stiffness is not positive definite (the
            chain buckles); the message names the hinge.
    """
    a, b, k, preload = robot.a, robot.b, robot.stiffness, robot.preload
    q = np.atleast_1d(np.asarray(q, dtype=float))
    if not robot.gravity:
        return statics.inverse(q, a, b, k, preload)
    lim = working_limit(a, b)
    bad = np.flatnonzero(~(np.abs(q) <= lim))
    if bad.size:
        i = int(bad[0])
        raise StaticsError(f"hinge {i + 1} target {q[i]:.4g} rad is outside the working limit "
                           f"[-{lim:.4g}, {lim:.4g}] rad")
    tau = gravity_torques(q, a, b)
    cmd, saturated = statics.torque_commands(q, -tau, a, b, k, preload, min_tension, max_tension)
    if saturated.any():
        i = int(np.flatnonzero(saturated)[0])
        raise StaticsError(f"hinge {i + 1} saturates: its springs cannot carry the distal chain's weight "
                           f"({-tau[i]:.3g} N m at {q[i]:.4g} rad, tensions capped at {max_tension:g} x preload)")
    eigenvalues, modes = np.linalg.eigh(np.diag(cmd.stiffness) + gravity_stiffness(q, a, b))
    if eigenvalues[0] <= 0.0:
        i = int(np.argmax(np.abs(modes[:, 0])))
        raise StaticsError(f"the chain buckles at hinge {i + 1}: the total stiffness (springs plus gravity) "
                           f"has eigenvalue {eigenvalues[0]:.3g} N m/rad <= 0, its mode largest at hinge {i + 1}")
    return cmd
