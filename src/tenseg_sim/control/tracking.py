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
        r = self.robot
        mass, bias = self.dynamics.at(q, v)
        w = self.settings.bandwidth
        e = q_ref - q
        acc = 2.0 * w * (v_ref - v) + w * w * e
        if a_ref is not None:
            acc = acc + a_ref
        ratio = (r.b / r.a) * np.tan(0.5 * q)
        stiffness = statics.joint_stiffness(q, r.a, r.b, r.stiffness, r.preload * (1 - ratio), r.preload * (1 + ratio))
        if self.settings.integral_time > 0:
            grow = (self.period / self.settings.integral_time) * (w * w * (mass @ e) + stiffness * e)
            self.integral += np.where(self._clamped, 0.0, grow)
            return mass @ acc + bias + self.damping * v_ref + stiffness * e + self.integral
        return mass @ acc + bias + self.damping * v_ref + stiffness * e

    def command(self, q: NDArray, v: NDArray, q_ref: NDArray, v_ref: NDArray,
                a_ref: NDArray | None = None) -> tuple[NDArray, NDArray]:
        """Actuator controls (rest lengths ``u_1_left, u_1_right, ...``) [m] and the clamped joints (:meth:`torque`)."""
        r = self.robot
        tau = self.torque(q, v, q_ref, v_ref, a_ref)
        cmd, saturated = statics.torque_commands(q, tau, r.a, r.b, r.stiffness, r.preload,
                                                 self.settings.min_tension, self.settings.max_tension)
        self._clamped = saturated
        return cmd.interleaved(), saturated

    @property
    def saturated(self) -> NDArray:
        """The hinges whose last torque the springs could not exert (clamped by the tension limits), a mask."""
        return self._clamped.copy()


def acceleration_limit(robot: Robot, settings: TrackingSettings) -> float:
    """The largest body-point acceleration the springs can be trusted to hold back [m/s^2] (module docstring)."""
    mass = robot.segments * 2.0 * robot.a * robot.b * segment.THICKNESS * segment.DENSITY  # two triangles a segment
    length = 2.0 * robot.b * robot.segments
    back = float(statics.restoring_torque(robot.working_limit, robot.a, robot.b, robot.stiffness, robot.preload,
                                          settings.min_tension, settings.max_tension))
    return 0.5 * 3.0 * back / (mass * length)
