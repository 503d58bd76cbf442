"""Segment statics: joint targets to spring rest-length commands and back.

Each spring is a cable in series with a linear spring of stiffness ``k``: ``T = k (L - u)`` for
``L > u``, else 0, with ``u`` the commanded rest length. The hinge torque is
``tau(q) = -(T_l L_l' + T_r L_r')`` and the joint stiffness

    K(q) = k (L_l'^2 + L_r'^2) - (T_l L_l + T_r L_r) / 4

(``L'' = -L/4`` from :mod:`tenseg_sim.robot.segment`). Torque balance fixes only the tensions'
ratio; we fix their sum, ``T_l + T_r = 2 P`` (the preload), so
``T_l,r = P (1 -+ (b/a) tan(q/2))``, positive inside the tension limit.

More: the documentation's *Conventions* page (``docs/conventions.md``).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from tenseg_sim.errors import StaticsError
from tenseg_sim.robot.segment import (
    geometric_limit,
    moment_arms,
    spring_lengths,
    working_limit,
)


class Commands(NamedTuple):
    """Rest-length commands that hold joint targets.

    Attributes:
        left: Rest lengths of the left springs, shape (n,) [m].
        right: Rest lengths of the right springs, shape (n,) [m].
        tension_left: Left tensions at equilibrium, shape (n,) [N].
        tension_right: Right tensions at equilibrium, shape (n,) [N].
        stiffness: Joint stiffness ``K`` at equilibrium, shape (n,) [N m/rad].
    """

    left: NDArray
    right: NDArray
    tension_left: NDArray
    tension_right: NDArray
    stiffness: NDArray

    def interleaved(self) -> NDArray:
        """Controls in actuator order ``u_1_left, u_1_right, u_2_left, ...`` [m]."""
        return np.stack((self.left, self.right), axis=1).reshape(-1)


def joint_stiffness(
    q: ArrayLike, a: float, b: float, k: float, t_left: ArrayLike, t_right: ArrayLike
) -> NDArray:
    """Stiffness ``K = -dtau/dq`` of a hinge held by tensions ``T_l, T_r`` [N m/rad]."""
    dl, dr = moment_arms(q, a, b)
    ll, lr = spring_lengths(q, a, b)
    return k * (dl**2 + dr**2) - (np.asarray(t_left) * ll + np.asarray(t_right) * lr) / 4.0


def inverse(q: ArrayLike, a: float, b: float, k: float, preload: float, limit: float | None = None) -> Commands:
    """Rest lengths that make ``q`` a stable equilibrium of every hinge.

    Args:
        q: Joint targets, shape (n,) [rad].
        a: Half base width [m].
        b: Triangle height [m].
        k: Spring stiffness [N/m].
        preload: Spring tension at ``q = 0`` [N].
        limit: Largest admissible ``|q|`` [rad]; default the working limit.
            Anything below the tension limit keeps both springs in tension.

    Returns:
        The :class:`Commands`.

    Raises:
        StaticsError: A target lies outside the working limit, or the
            springs are too soft for the preload (``K <= 0``) or would need a
            non-positive rest length.
    """
    q = np.atleast_1d(np.asarray(q, dtype=float))
    lim = working_limit(a, b) if limit is None else limit
    bad = np.flatnonzero(~(np.abs(q) <= lim))
    if bad.size:
        i = int(bad[0])
        raise StaticsError(
            f"joint {i + 1} target {q[i]:.4g} rad is outside the {'working ' if limit is None else ''}limit "
            f"[-{lim:.4g}, {lim:.4g}] rad"
        )
    r = (b / a) * np.tan(0.5 * q)
    t_l, t_r = preload * (1.0 - r), preload * (1.0 + r)
    ll, lr = spring_lengths(q, a, b)
    u_l, u_r = ll - t_l / k, lr - t_r / k
    stiff = joint_stiffness(q, a, b, k, t_l, t_r)
    if np.any(stiff <= 0) or np.any(u_l <= 0) or np.any(u_r <= 0):
        raise StaticsError(
            f"stiffness {k:g} N/m is too low for preload {preload:g} N with a={a:g}, b={b:g} m "
            f"(joint stiffness min {stiff.min():.3g} N m/rad, rest length min "
            f"{min(u_l.min(), u_r.min()):.3g} m; both must be > 0)"
        )
    return Commands(u_l, u_r, t_l, t_r, stiff)


def torque_commands(
    q: ArrayLike, tau: ArrayLike, a: float, b: float, k: float, preload: float, min_tension: float = 0.1,
    max_tension: float = 3.0,
) -> tuple[Commands, NDArray]:
    """Rest lengths that make the springs exert hinge torques ``tau`` at the angles ``q``.

    With the moment arms ``A_l = b s + a c`` and ``A_r = a c - b s`` (``c, s`` of ``q/2``, both
    positive inside the tension limit) the torque is ``tau = T_l A_l - T_r A_r``. The tension
    level is fixed as in :func:`inverse`, ``T_l + T_r = 2 P``, which gives
    ``T_l = (2 P A_r + tau) / (2 a c)``, as long as both tensions stay at or above
    ``min_tension * P`` (the springs are cables). A larger torque keeps the slack side at that
    floor and raises the other, up to ``max_tension * P`` and to the tension at which the joint
    stiffness would fall below a quarter of its spring part ``k (A_l^2 + A_r^2)``; beyond that
    the torque is clamped, and reported.

    Args:
        q: Current joint angles, shape (n,) [rad].
        tau: Desired hinge torques, shape (n,) [N m].
        a: Half base width [m].
        b: Triangle height [m].
        k: Spring stiffness [N/m].
        preload: Spring tension at ``q = 0`` [N].
        min_tension: Smallest tension, as a fraction of the preload.
        max_tension: Largest tension, as a fraction of the preload.

    Returns:
        ``(commands, saturated)``: the :class:`Commands` (their ``stiffness`` is the joint
        stiffness at ``q``) and a boolean mask of the clamped joints.
    """
    q = np.atleast_1d(np.asarray(q, dtype=float))
    tau = np.ascontiguousarray(np.broadcast_to(np.asarray(tau, dtype=float), q.shape)).reshape(-1)
    h = 0.5 * q.reshape(-1)
    out, saturated = _tensions(np.cos(h), np.sin(h), tau, a, b, k, preload, min_tension, max_tension)
    return Commands(*(x.reshape(q.shape) for x in out)), saturated.reshape(q.shape)


@numba.njit(cache=True, nogil=True)
def interleaved_commands(c: NDArray, s: NDArray, tau: NDArray, a: float, b: float, k: float, preload: float,
                         min_tension: float, max_tension: float) -> tuple[NDArray, NDArray]:
    """:func:`torque_commands` at the half angles' cosines ``c`` and sines ``s``, in actuator order.

    Returns:
        ``(controls, saturated)``: the rest lengths ``u_1_left, u_1_right, u_2_left, ...`` [m]
        (:meth:`Commands.interleaved`) and the mask of the clamped joints.
    """
    out, saturated = _tensions(c, s, tau, a, b, k, preload, min_tension, max_tension)
    ctrl = np.empty(2 * c.size)
    for i in range(c.size):
        ctrl[2 * i], ctrl[2 * i + 1] = out[0, i], out[1, i]
    return ctrl, saturated


@numba.njit(cache=True, nogil=True)
def _tensions(c: NDArray, s: NDArray, tau: NDArray, a: float, b: float, k: float, preload: float,
              min_tension: float, max_tension: float) -> tuple[NDArray, NDArray]:
    """:func:`torque_commands` at the half angles' cosines ``c`` and sines ``s``, one hinge at a time.

    Returns:
        ``(rows, saturated)``: the rest lengths, tensions and stiffness, shape (5, n), and the mask.
    """
    n = c.size
    out = np.empty((5, n))
    saturated = np.zeros(n, dtype=np.bool_)
    low = min_tension * preload
    for i in range(n):
        arm_l, arm_r = b * s[i] + a * c[i], a * c[i] - b * s[i]
        ll, lr = 2.0 * (b * c[i] - a * s[i]), 2.0 * (b * c[i] + a * s[i])  # segment.spring_lengths
        t_l = (2.0 * preload * arm_r + tau[i]) / (2.0 * a * c[i])
        t_r = 2.0 * preload - t_l
        spring = 3.0 * k * (arm_l * arm_l + arm_r * arm_r)  # 4 x (3/4 of the spring part): the stiffness floor
        push_l, push_r = t_r < low, t_l < low  # the torque needs the left (right) spring above 2P - low
        if push_l:
            t_l, t_r = (tau[i] + low * arm_r) / arm_l, (low * arm_l - tau[i]) / arm_r if push_r else low
        elif push_r:
            t_l, t_r = low, (low * arm_l - tau[i]) / arm_r
        cap_l = min(max_tension * preload, (spring - low * lr) / ll)
        cap_r = min(max_tension * preload, (spring - low * ll) / lr)
        saturated[i] = (t_l > cap_l) | (t_r > cap_r)
        t_l, t_r = min(t_l, cap_l), min(t_r, cap_r)
        out[0, i], out[1, i], out[2, i], out[3, i] = ll - t_l / k, lr - t_r / k, t_l, t_r
        out[4, i] = k * (arm_l * arm_l + arm_r * arm_r) - (t_l * ll + t_r * lr) / 4.0  # joint_stiffness
    return out, saturated


def restoring_torque(q: ArrayLike, a: float, b: float, k: float, preload: float, min_tension: float = 0.1,
                     max_tension: float = 3.0) -> NDArray:
    """The largest torque the springs can exert back towards ``q = 0`` at the angles ``|q|`` [N m].

    Towards the tension limit the arm of the spring that pulls back, ``A_r = a c - b s``, shrinks
    to zero: a hinge there can be driven further out with ease but hardly pulled back
    (:func:`torque_commands` with a large restoring demand). The shape of ``q``; a float gives a
    0-d array.
    """
    q = np.abs(np.asarray(q, dtype=float))
    h = 0.5 * np.atleast_1d(q).reshape(-1)
    return _restoring(np.cos(h), np.sin(h), a, b, k, preload, min_tension, max_tension).reshape(q.shape)


@numba.njit(cache=True, nogil=True)
def _restoring(c: NDArray, s: NDArray, a: float, b: float, k: float, preload: float, min_tension: float,
               max_tension: float) -> NDArray:
    """:func:`restoring_torque` at the half angles' cosines ``c`` and sines ``s`` [N m]."""
    out = _tensions(c, s, np.full(c.size, -1e9), a, b, k, preload, min_tension, max_tension)[0]
    back = np.empty(c.size)
    for i in range(c.size):
        dl, dr = -(b * s[i] + a * c[i]), a * c[i] - b * s[i]  # segment.moment_arms
        back[i] = out[2, i] * dl + out[3, i] * dr  # minus the springs' torque
    return back


def torque(q: ArrayLike, u_left: ArrayLike, u_right: ArrayLike, a: float, b: float, k: ArrayLike,
           k_right: ArrayLike | None = None) -> NDArray:
    """Hinge torque of the springs, tension-only [N m] (``k_right``: the right springs' stiffness, default ``k``)."""
    ll, lr = spring_lengths(q, a, b)
    dl, dr = moment_arms(q, a, b)
    t_l = np.asarray(k) * np.maximum(ll - np.asarray(u_left), 0.0)
    t_r = np.asarray(k if k_right is None else k_right) * np.maximum(lr - np.asarray(u_right), 0.0)
    return -(t_l * dl + t_r * dr)


def forward(
    u_left: ArrayLike, u_right: ArrayLike, a: float, b: float, k: ArrayLike, samples: int = 721,
    k_right: ArrayLike | None = None,
) -> NDArray:
    """Stable equilibrium angle of each hinge for given rest lengths.

    Scans ``tau(q)`` across the geometric range for sign changes from + to -
    (stable roots), refines each with Brent's method, and returns the one
    nearest to ``q = 0``.

    Args:
        u_left: Left rest lengths, shape (n,) [m].
        u_right: Right rest lengths, shape (n,) [m].
        a: Half base width [m].
        b: Triangle height [m].
        k: Spring stiffness [N/m], one value or one per joint (of the left springs if ``k_right``
            is given).
        samples: Scan resolution over the geometric range.
        k_right: Stiffness of the right springs [N/m], one value or one per joint (default ``k``).

    Returns:
        Equilibrium angles, shape (n,) [rad].

    Raises:
        StaticsError: Some hinge has no stable equilibrium in its range.
    """
    u_left, u_right = np.atleast_1d(u_left), np.atleast_1d(u_right)
    lim = geometric_limit(a, b)
    grid = np.linspace(-lim, lim, samples)
    out = np.empty(u_left.shape)
    k_left = np.broadcast_to(np.asarray(k, dtype=float), u_left.shape)
    k_right = k_left if k_right is None else np.broadcast_to(np.asarray(k_right, dtype=float), u_left.shape)
    for i, (ul, ur) in enumerate(zip(u_left, u_right, strict=True)):
        springs = (ul, ur, a, b, float(k_left[i]), float(k_right[i]))
        tau = torque(grid, *springs)
        idx = np.flatnonzero((tau[:-1] > 0) & (tau[1:] <= 0))
        if idx.size == 0:
            raise StaticsError(f"joint {i + 1}: rest lengths ({ul:.4g}, {ur:.4g}) m hold no stable angle")
        j = idx[np.argmin(np.abs(grid[idx]))]
        lo, hi = grid[j], grid[j + 1]
        tau_hi = float(torque(hi, *springs))
        out[i] = hi if tau_hi == 0 else brentq(torque, lo, hi, args=springs, xtol=1e-15, rtol=1e-15)
    return out
