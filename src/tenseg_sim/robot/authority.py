"""Authority: how fast a hinge may turn away from ``q = 0`` and still be pulled back by its springs.

Towards the tension limit the springs can hardly pull a hinge back: the restoring torque
``R(|q|)`` (:func:`tenseg_sim.robot.statics.restoring_torque`, the cable limits of the tracker
included) falls to zero at the *point of no return* ``q*`` (0.875 rad for a = 0.025, b = 0.05,
between the working limit 0.835 and the tension limit 0.927 rad: past it the slack spring's
floor tension pushes as hard as the other can pull), and beyond ``q*`` the hinge runs away. A hinge at
``|q|`` turning outwards at ``w`` [rad/s] is stopped short of ``q*`` if the work its springs can do
against the motion exceeds the distal chain's kinetic energy::

    1/2 I w^2 <= (1 - s) W(|q|),        W(|q|) = integral of R from |q| to q*,

with ``s`` the declared stiffness uncertainty (springs as soft as ``1 - s`` of nominal exert ``1 - s``
of every torque the statics command) and ``I`` the distal chain's inertia about the hinge in the
straight pose, the largest it takes (:func:`distal_inertia`, MuJoCo's ``M_ii`` at ``q = 0``). The
hinge's own damping only helps and is left out. So the *stopping speed*

    w_s(|q|) = sqrt(2 (1 - s) W(|q|) / I)

bounds the outward speed at which the softest declared springs still catch the hinge; the
*usable range* at a speed ``w`` is where ``w_s >= w``. The load that the other hinges put on a
hinge is not part of this bound; :func:`mass_matrix` gives it, for the authority limit's stop rows
(:mod:`tenseg_sim.redundancy.limits.authority`).

More: the documentation's *The closed loop* page, *Authority* (``docs/closed-loop.md``).
"""

from __future__ import annotations

import functools

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from tenseg_sim.robot import statics
from tenseg_sim.robot.segment import DENSITY, THICKNESS, tension_limit, working_limit

#: Intervals of the tabulated work ``W`` over ``[0, q*]``.
TABLE_SIZE = 4096


def distal_inertia(n: int, a: float, b: float) -> NDArray:
    """Inertia of the chain beyond each hinge about it, in the straight pose [kg m^2], shape (n,).

    Link ``k`` carries the triangle whose apex is hinge ``k`` (centroid ``2b/3`` beyond it) and, but
    the last, the one whose apex is hinge ``k + 1`` (centroid ``4b/3`` beyond hinge ``k``), each of
    mass ``a b t rho`` and centroidal inertia ``m (a^2/6 + b^2/18)`` (the model's prisms,
    :mod:`tenseg_sim.sim.model`). The straight pose puts every centroid farthest from the hinge.

    Args:
        n: Number of segments.
        a: Half base width [m].
        b: Triangle height [m].
    """
    mass = a * b * THICKNESS * DENSITY
    own = mass * (a * a / 6.0 + b * b / 18.0)
    offsets = [2.0 * b / 3.0] + ([4.0 * b / 3.0] if n > 1 else [])
    centroids = np.concatenate([2.0 * b * k + np.array(offsets if k < n - 1 else offsets[:1]) for k in range(n)])
    return np.array([np.sum(own + mass * (centroids[centroids > 2.0 * b * i] - 2.0 * b * i) ** 2)
                     for i in range(n)])


@numba.njit(cache=True, nogil=True)
def mass_matrix(joints: NDArray, ee: NDArray, a: float, b: float) -> NDArray:
    """The planar chain's joint-space mass matrix [kg m^2], shape (n, n), from its joint centres and end effector.

    ``M_ij = sum over the triangles beyond hinge max(i, j) of m (c - p_i) . (c - p_j) + J`` (``c`` the
    triangle's centroid, ``p_i`` hinge ``i``), by sums from the tip: MuJoCo's ``mj_fullM`` of the model
    to rounding (``tests/test_authority.py``).

    Args:
        joints: Joint centres ``p_1 .. p_n``, shape (n, 2) [m].
        ee: End effector, ``b`` beyond ``p_n`` along the last link [m].
        a: Half base width [m].
        b: Triangle height [m].

    Returns:
        The symmetric matrix ``M`` [kg m^2].
    """
    n = joints.shape[0]
    mass = a * b * THICKNESS * DENSITY
    own = mass * (a * a / 6.0 + b * b / 18.0)
    total, cx, cy, second = 0.0, 0.0, 0.0, 0.0  # sums over the triangles beyond the hinge
    sums = np.empty((n, 4))
    for k in range(n - 1, -1, -1):
        if k < n - 1:
            ux, uy = (joints[k + 1, 0] - joints[k, 0]) / (2.0 * b), (joints[k + 1, 1] - joints[k, 1]) / (2.0 * b)
        else:
            ux, uy = (ee[0] - joints[k, 0]) / b, (ee[1] - joints[k, 1]) / b
        for along in (2.0 * b / 3.0, 4.0 * b / 3.0):
            if k == n - 1 and along > b:
                continue  # the last link has its upper triangle only
            x, y = joints[k, 0] + along * ux, joints[k, 1] + along * uy
            total += mass
            cx += mass * x
            cy += mass * y
            second += mass * (x * x + y * y) + own
        sums[k, 0], sums[k, 1], sums[k, 2], sums[k, 3] = total, cx, cy, second
    out = np.empty((n, n))
    for j in range(n):
        for i in range(j + 1):
            pi, pj = joints[i], joints[j]
            out[i, j] = (sums[j, 3] - (pi[0] + pj[0]) * sums[j, 1] - (pi[1] + pj[1]) * sums[j, 2]
                         + (pi[0] * pj[0] + pi[1] * pj[1]) * sums[j, 0])
            out[j, i] = out[i, j]
    return out


def no_return(a: float, b: float, k: float, preload: float, min_tension: float = 0.1,
              max_tension: float = 3.0) -> float:
    """The point of no return ``q*`` [rad]: where the restoring torque falls to zero (module docstring).

    Args:
        a: Half base width [m].
        b: Triangle height [m].
        k: Nominal spring stiffness [N/m].
        preload: Spring tension at ``q = 0`` [N].
        min_tension: Smallest commanded tension, a fraction of the preload.
        max_tension: Largest commanded tension, a fraction of the preload.

    Returns:
        ``q*``, or the tension limit where the torque stays positive up to it. The torque is positive
        at ``q = 0`` for every tension range the settings admit (``min_tension < 1 <= max_tension``).
    """
    def back(q: float) -> float:
        return float(statics.restoring_torque(q, a, b, k, preload, min_tension, max_tension))

    top = tension_limit(a, b) * (1.0 - 1e-12)
    return top if back(top) > 0.0 else float(brentq(back, 0.0, top, xtol=1e-12))


@functools.lru_cache(maxsize=64)
def work_table(a: float, b: float, k: float, preload: float, min_tension: float = 0.1,
               max_tension: float = 3.0) -> tuple[float, NDArray, NDArray]:
    """``(q*, sqrt W, R)``: the root of the work ``W`` and the restoring torque ``R``, tabulated.

    Both on :data:`TABLE_SIZE` equal intervals of ``[0, q*]`` [J^0.5, N m]; the arguments are
    :func:`no_return`'s, and the tables are read-only (cached).

    ``W(x)`` is the trapezoidal integral of ``R`` from ``x`` to ``q*`` [J] (within 1e-6 of
    ``scipy.integrate.quad``'s, ``tests/test_authority.py``). Its square root is nearly linear
    towards ``q*``, where ``R`` falls linearly, so interpolating it is accurate.
    """
    top = no_return(a, b, k, preload, min_tension, max_tension)
    x = np.linspace(0.0, top, TABLE_SIZE + 1)
    back = np.maximum(statics.restoring_torque(x, a, b, k, preload, min_tension, max_tension), 0.0)
    back[-1] = 0.0
    pieces = 0.5 * (back[1:] + back[:-1]) * np.diff(x)
    work = np.concatenate((np.cumsum(pieces[::-1])[::-1], [0.0]))
    table = np.sqrt(work)
    table.flags.writeable = back.flags.writeable = False
    return top, table, back


def stopping_speed(q: NDArray, inertia: NDArray, uncertainty: float, a: float, b: float, k: float, preload: float,
                   min_tension: float = 0.1, max_tension: float = 3.0) -> NDArray:
    """The stopping speed ``w_s(|q_i|)`` of each hinge [rad/s] (module docstring); 0 at and past ``q*``.

    Args:
        q: Joint angles, shape (n,) [rad].
        inertia: The distal inertia of each hinge [kg m^2] (:func:`distal_inertia`).
        uncertainty: Declared stiffness uncertainty ``s`` in [0, 1).
        a: Half base width [m].
        b: Triangle height [m].
        k: Nominal spring stiffness [N/m].
        preload: Spring tension at ``q = 0`` [N].
        min_tension: Smallest tension the tracker commands, a fraction of the preload.
        max_tension: Largest tension the tracker commands, a fraction of the preload.
    """
    top, table, _ = work_table(a, b, k, preload, min_tension, max_tension)
    root = np.interp(np.abs(np.asarray(q, dtype=float)), np.linspace(0.0, top, table.size), table, right=0.0)
    return np.sqrt(2.0 * (1.0 - uncertainty) / np.asarray(inertia)) * root


def usable_range(speed: NDArray, inertia: NDArray, uncertainty: float, a: float, b: float, k: float, preload: float,
                 min_tension: float = 0.1, max_tension: float = 3.0, period: float = 0.0) -> NDArray:
    """The largest ``|q|`` of each hinge (at most the working limit) whose outward step is caught [rad].

    One step of ``period`` at ``speed`` from it ends where the stopping speed is ``speed`` or more
    (``period`` 0: the stopping speed there).

    Args:
        speed: Outward speed each hinge must be able to take, shape (n,) [rad/s].
        inertia: The distal inertia of each hinge [kg m^2].
        uncertainty: Declared stiffness uncertainty ``s``.
        a: Half base width [m].
        b: Triangle height [m].
        k: Nominal spring stiffness [N/m].
        preload: Spring tension at ``q = 0`` [N].
        min_tension: Smallest commanded tension, a fraction of the preload.
        max_tension: Largest commanded tension, a fraction of the preload.
        period: The time of one step [s].
    """
    top, table, _ = work_table(a, b, k, preload, min_tension, max_tension)
    x = np.linspace(0.0, top, table.size)
    needed = np.asarray(speed, dtype=float) * np.sqrt(np.asarray(inertia) / (2.0 * (1.0 - uncertainty)))
    # sqrt W falls monotonically from x = 0 to q*: the last grid point still at or above the need
    reach = x[np.maximum(np.searchsorted(-table, -needed, side="right") - 1, 0)]
    return np.minimum(np.maximum(reach - period * np.asarray(speed, dtype=float), 0.0), working_limit(a, b))
