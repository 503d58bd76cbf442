"""Joint-level tracking: make the body follow the kinematic reference, whatever its damping.

The springs set every hinge torque (:func:`tenseg_sim.robot.statics.torque_commands`), so the chain
is fully actuated and :class:`Tracker` is a computed-torque controller built from the model::

    tau = M(q) (a_ref + 2 w (v_ref - v) + w^2 (q_ref - q)) + C(q, v) + c v_ref + K(q) (q_ref - q) + tau_I

with bandwidth ``w``, the hinge damping ``c`` fed forward along the reference velocity only, and
``tau_I`` integral action for a robot that is not its model (``integral_time``; used with faults).
:func:`derated_bandwidth` keeps the phase margin with an estimated velocity and a delay;
:func:`acceleration_limit` bounds a long chain's acceleration to what its springs can pull back
at the working limit (``M L A / 3`` within half the restoring torque).

Derivation and measurements: the documentation's *The closed loop* page (``docs/closed-loop.md``).
"""

from __future__ import annotations

import mujoco
import numba
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from tenseg_sim.config.scenario import Robot
from tenseg_sim.config.settings import TrackingSettings
from tenseg_sim.control.dynamics import ChainDynamics
from tenseg_sim.robot import segment, statics

#: Phase margin the tracker keeps with its velocity estimate and the declared delay [rad] (30 deg).
PHASE_MARGIN = np.radians(30.0)


def phase_margin(bandwidth: float, delay: float, period: float, cutoff: float) -> float:
    """Phase margin [rad] of the tracking loop when the velocity is estimated and the commands are late.

    With a perfect model the computed-torque law leaves the error dynamics of a double integrator
    under the loop gain::

        L(s) = exp(-s T) (w^2 + 2 w s F(s)) / s^2,    T = delay + period / 2,
        F(s) = exp(-s period / 2) / (1 + s / (2 pi f_c)),

    ``T`` the actuation delay plus the zero-order hold of the control period, ``F`` the velocity
    estimate of :mod:`tenseg_sim.control.estimation` (a backward difference lags half a period, the
    low-pass of cutoff ``f_c`` its own). The margin is ``arg(w^2 + 2 w j omega_c F) - omega_c T`` at
    the crossover ``|L(j omega_c)| = 1``: 76 deg with the exact velocity and no delay; 29 deg at
    12 rad/s with the 5 Hz estimate; 1.5 deg with a 20 ms delay on top. The springs' own
    stiffness acts undelayed and adds margin the model leaves out.

    Args:
        bandwidth: The tracker's ``w`` [rad/s].
        delay: Actuation delay [s].
        period: Control period ``h`` [s].
        cutoff: Cutoff ``f_c`` of the velocity filter [Hz].
    """
    tau = 1.0 / (2.0 * np.pi * cutoff)

    def numerator(omega: float) -> complex:
        return bandwidth ** 2 + 2j * bandwidth * omega * np.exp(-0.5j * omega * period) / (1.0 + 1j * omega * tau)

    crossover = brentq(lambda omega: abs(numerator(omega)) - omega ** 2, 1e-3 * bandwidth, 1e3 * bandwidth)
    return float(np.angle(numerator(crossover)) - crossover * (delay + 0.5 * period))


def derated_bandwidth(bandwidth: float, delay: float, period: float, cutoff: float) -> float:
    """The largest ``w <= bandwidth`` [rad/s] that keeps :data:`PHASE_MARGIN` (:func:`phase_margin`).

    With the 5 Hz estimate at 100 Hz: 11.5 rad/s without delay, 8.4 at 10 ms, 6.7 at 20 ms, 4.9
    at 40 ms (the margin falls as ``w`` grows).

    Args:
        bandwidth: The preset's ``w`` [rad/s].
        delay: Declared actuation delay [s].
        period: Control period ``h`` [s].
        cutoff: Cutoff of the velocity filter [Hz].
    """
    def excess(w: float) -> float:
        return phase_margin(w, delay, period, cutoff) - PHASE_MARGIN

    if excess(bandwidth) >= 0.0:
        return bandwidth
    return float(brentq(excess, 1e-3 * bandwidth, bandwidth, xtol=1e-6))


class Tracker:
    """Computed-torque tracking through the spring tensions.

    Args:
        model: The controller's model of the robot (nominal parameters); only its inertia and
            hinge damping are used.
        robot: Geometry, spring stiffness and preload the statics assume.
        settings: Bandwidth, the tension range and the integral time.
        period: The control period ``h`` [s] (the time between calls of :meth:`command`).
    """

    def __init__(self, model: mujoco.MjModel, robot: Robot, settings: TrackingSettings, period: float = 0.01) -> None:
        self.model, self.robot, self.settings, self.period = model, robot, settings, period
        self.dynamics = ChainDynamics(model)
        self.damping = model.dof_damping.copy()
        n = model.nv
        self.integral = np.zeros(n)
        self._clamped = np.zeros(n, dtype=bool)

    def torque(self, q: NDArray, v: NDArray, q_ref: NDArray, v_ref: NDArray, a_ref: NDArray | None = None) -> NDArray:
        """The hinge torques that drive ``(q, v)`` onto the reference [N m].

        Args:
            q: Measured joint angles [rad].
            v: Estimated joint velocities [rad/s].
            q_ref: Reference angles now [rad].
            v_ref: Reference velocities over the coming control period [rad/s].
            a_ref: Reference accelerations [rad/s^2] (default none).
        """
        return self._torque(q, v, q_ref, v_ref, a_ref, *_half_angles(q))

    def _torque(self, q: NDArray, v: NDArray, q_ref: NDArray, v_ref: NDArray, a_ref: NDArray | None, c: NDArray,
                s: NDArray, tan: NDArray) -> NDArray:
        """:meth:`torque` with the cosines, sines and tangents of ``q / 2`` (numpy's, as the statics use)."""
        r, w, ti = self.robot, self.settings.bandwidth, self.settings.integral_time
        mass, bias = self.dynamics.at(q, v)
        e, acc, stiffness = _demand(c, s, tan, q, v, q_ref, v_ref, w, r.a, r.b, r.stiffness, r.preload)
        if a_ref is not None:
            acc = acc + a_ref
        if ti > 0:  # the matrix products by numpy (BLAS), the rest one hinge at a time
            return _torques(mass @ acc, mass @ e, bias, self.damping, v_ref, stiffness, e, w, self.period / ti,
                            self.integral, self._clamped)
        return _torques(mass @ acc, e, bias, self.damping, v_ref, stiffness, e, w, 0.0, self.integral, self._clamped)

    def command(self, q: NDArray, v: NDArray, q_ref: NDArray, v_ref: NDArray,
                a_ref: NDArray | None = None) -> tuple[NDArray, NDArray]:
        """Actuator controls (rest lengths ``u_1_left, u_1_right, ...``) [m] and the clamped joints (:meth:`torque`)."""
        r, half = self.robot, _half_angles(q)
        tau = self._torque(q, v, q_ref, v_ref, a_ref, *half)
        ctrl, saturated = statics.interleaved_commands(half[0], half[1], tau, r.a, r.b, r.stiffness, r.preload,
                                                       self.settings.min_tension, self.settings.max_tension)
        self._clamped = saturated
        return ctrl, saturated

    @property
    def saturated(self) -> NDArray:
        """The hinges whose last torque the springs could not exert (clamped by the tension limits), a mask."""
        return self._clamped.copy()


def _half_angles(q: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """``cos``, ``sin`` and ``tan`` of ``q / 2`` (numpy's: the statics' own, to the last bit)."""
    h = 0.5 * q
    return np.cos(h), np.sin(h), np.tan(h)


@numba.njit(cache=True, nogil=True)
def _demand(c: NDArray, s: NDArray, tan: NDArray, q: NDArray, v: NDArray, q_ref: NDArray, v_ref: NDArray, w: float,
            a: float, b: float, k: float, preload: float) -> tuple[NDArray, NDArray, NDArray]:
    """The error ``q_ref - q``, the feedback acceleration and the joint stiffness at the preload split.

    The stiffness is :func:`tenseg_sim.robot.statics.joint_stiffness` with the tensions
    ``P (1 -+ (b/a) tan(q/2))``, the operations in its order.
    """
    n = q.size
    e, acc, stiffness = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        e[i] = q_ref[i] - q[i]
        acc[i] = 2.0 * w * (v_ref[i] - v[i]) + w * w * e[i]
        ratio = (b / a) * tan[i]
        dl, dr = -(b * s[i] + a * c[i]), a * c[i] - b * s[i]  # segment.moment_arms
        ll, lr = 2.0 * (b * c[i] - a * s[i]), 2.0 * (b * c[i] + a * s[i])  # segment.spring_lengths
        stiffness[i] = k * (dl * dl + dr * dr) - (preload * (1.0 - ratio) * ll + preload * (1.0 + ratio) * lr) / 4.0
    return e, acc, stiffness


@numba.njit(cache=True, nogil=True)
def _torques(mass_acc: NDArray, mass_e: NDArray, bias: NDArray, damping: NDArray, v_ref: NDArray, stiffness: NDArray,
             e: NDArray, w: float, rate: float, integral: NDArray, clamped: NDArray) -> NDArray:
    """``M acc + C + c v_ref + K e (+ tau_I)``; with ``rate = h / T_i > 0`` the integral grows (in place) first.

    The integral of a clamped hinge holds (anti-windup): it grows by ``rate (w^2 M e + K e)`` elsewhere.
    """
    tau = np.empty(e.size)
    for i in range(e.size):
        tau[i] = mass_acc[i] + bias[i] + damping[i] * v_ref[i] + stiffness[i] * e[i]
        if rate > 0.0:
            integral[i] += 0.0 if clamped[i] else rate * (w * w * mass_e[i] + stiffness[i] * e[i])
            tau[i] += integral[i]
    return tau


def acceleration_limit(robot: Robot, settings: TrackingSettings) -> float:
    """The largest body-point acceleration the springs can be trusted to hold back [m/s^2] (module docstring)."""
    mass = robot.segments * 2.0 * robot.a * robot.b * segment.THICKNESS * segment.DENSITY  # two triangles a segment
    length = 2.0 * robot.b * robot.segments
    back = float(statics.restoring_torque(robot.working_limit, robot.a, robot.b, robot.stiffness, robot.preload,
                                          settings.min_tension, settings.max_tension))
    return 0.5 * 3.0 * back / (mass * length)
