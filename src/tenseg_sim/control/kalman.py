"""A Kalman filter of the hinges' dynamics: angles, velocities and the springs' unknown torque from noisy angles.

:class:`HingeFilter` estimates the state ``x = (q, v, tau_e)`` of the chain, ``tau_e`` the torque
the springs exert beyond what the nominal statics predict, from the measured angles ``y = q + n``,
``n ~ N(0, sigma^2)`` (``sigma`` the sensor's declared noise). Its model is the chain's dynamics
with the spring torques of the commanded rest lengths (:func:`tenseg_sim.robot.statics.torque`, the
command that reaches the springs now, ``delay`` periods late)::

    M(q) qdd + C(q, v) + c v = tau_s(q, u) + tau_e,      tau_e a random walk,

linearised each period about the estimate (the joint stiffness ``K = -d tau_s / dq``) and
integrated over the period in backward-Euler steps of the physics' timestep (stable for the
light distal hinges, whose damping acts within a millisecond). The process noise is the declared
stiffness uncertainty ``s`` (uniform in ``[-s, s]`` per spring, standard deviation ``s / sqrt(3)``):
a spring whose tension ``T`` is off by that fraction exerts ``s T A / sqrt(3)`` more torque, so
``tau_e`` starts with that standard deviation, and each period it changes by the same fraction of
the change of ``T A`` (the unknown part of a torque change), plus :data:`DRIFT` of it per second.
A constant mismatch (a rest-length error, a stiffness off by a constant factor) is learnt into
``tau_e``; what is left of the noise in the estimate is well below the raw noise.

The innovations ``nu = y - q_predicted`` are white with covariance ``S`` while the robot is its
model within the declared uncertainty: :meth:`HingeFilter.surprise` is the sum of each hinge's
normalised squared innovations ``nu_j^2 / S_jj`` over the last :data:`WINDOW` periods, chi-square
with :data:`WINDOW` degrees of freedom; a broken spring, whose torque vanishes at once, makes it
leap (:class:`tenseg_sim.control.supervisor.Supervisor` stops the run where it passes
:func:`surprise_limit`).

Documentation: the documentation's *Faults* page (``docs/faults.md``).
"""

from __future__ import annotations

import collections

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from tenseg_sim.config.scenario import Robot
from tenseg_sim.control.dynamics import ChainDynamics
from tenseg_sim.robot import segment, statics

#: Periods of innovations a hinge's surprise sums (50 ms at 100 Hz).
WINDOW = 5
#: Chance per hinge and period that the surprise passes its limit on the model alone (a false alarm).
FALSE_ALARM = 1e-9
#: Smallest declared noise the filter takes [rad] (a sensor declared exact is an encoder's resolution).
SIGMA_FLOOR = 1e-5
#: The share of the torque uncertainty the unknown torque may drift per second at rest [1/s].
DRIFT = 0.01
#: Standard deviation of the velocity at the first measurement [rad/s] (the body starts at rest).
START_SPEED = 0.01


def surprise_limit(window: int = WINDOW, false_alarm: float = FALSE_ALARM) -> float:
    """The surprise (chi-square, ``window`` degrees of freedom) a model-following hinge passes with ``false_alarm``."""
    return float(chi2.isf(false_alarm, window))


def spring_terms(q: NDArray, u: NDArray, robot: Robot) -> tuple[NDArray, NDArray, NDArray]:
    """Each spring's torque ``T A`` (shape (2, n)), the hinge torque and the joint stiffness, nominal springs.

    Args:
        q: Joint angles, shape (n,) [rad].
        u: Rest lengths in actuator order ``u_1_left, u_1_right, ...`` [m].
        robot: The nominal robot.

    Returns:
        ``(T A [N m], tau_s [N m], K [N m/rad])``; a slack spring has no tension and no stiffness.
    """
    a, b, k = robot.a, robot.b, robot.stiffness
    lengths = np.array(segment.spring_lengths(q, a, b))
    arms = np.array(segment.moment_arms(q, a, b))
    tension = k * np.maximum(lengths - np.stack((u[0::2], u[1::2])), 0.0)
    taut = tension > 0.0
    stiffness = (k * taut * arms ** 2 - tension * lengths / 4.0).sum(axis=0)
    return tension * arms, statics.torque(q, u[0::2], u[1::2], a, b, k), stiffness


class HingeFilter:
    """The Kalman filter of the module docstring, one control period per :meth:`update`.

    Args:
        model: The controller's model of the robot (its inertia and hinge damping are used).
        robot: Geometry, nominal spring stiffness and preload.
        rate: Control rate [Hz] (the measurements' rate).
        sigma: Declared standard deviation of the angle noise [rad].
        uncertainty: Declared stiffness uncertainty ``s`` (each spring within ``[1 - s, 1 + s]`` of nominal).
        delay: Declared actuation delay [s], rounded to whole control periods.

    Attributes:
        x: The estimate ``(q, v, tau_e)``, shape (3n,) [rad, rad/s, N m] (``None`` before the first measurement).
        t: When it was last measured [s].
        P: Its covariance.
        S: The last innovation covariance, shape (n, n) [rad^2].
        nis: The normalised squared innovations of the last :data:`WINDOW` periods, per hinge.
    """

    def __init__(self, model: mujoco.MjModel, robot: Robot, rate: float, sigma: float, uncertainty: float,
                 delay: float = 0.0) -> None:
        self.model, self.robot, self.h = model, robot, 1.0 / rate
        self.substeps = max(1, round(self.h / model.opt.timestep))
        self.dynamics = ChainDynamics(model)
        self.n = n = model.nv
        self.R = max(sigma, SIGMA_FLOOR) ** 2 * np.eye(n)
        self.share = uncertainty / np.sqrt(3.0)
        self.commands: collections.deque = collections.deque(maxlen=round(delay * rate) + 1)
        self.H = np.hstack([np.eye(n), np.zeros((n, 2 * n))])
        self.x: NDArray | None = None
        self.t: float | None = None
        self.P = np.zeros((3 * n, 3 * n))
        self.S = self.R.copy()
        self.nis: collections.deque = collections.deque(maxlen=WINDOW)
        self._terms: NDArray | None = None

    def _start(self, y: NDArray, u: NDArray) -> None:
        """The first estimate: at rest on ``y``, the unknown torque within the declared uncertainty."""
        n = self.n
        terms = spring_terms(y, u, self.robot)[0]
        self.x = np.concatenate([y, np.zeros(2 * n)])
        self.P = np.diag(np.concatenate([np.diag(self.R), np.full(n, START_SPEED ** 2),
                                         self.share ** 2 * (terms ** 2).sum(axis=0)]))
        self._terms = terms

    def _predict(self, u: NDArray) -> None:
        """Propagate the estimate and its covariance over one period under the rest lengths ``u``."""
        n, h, x = self.n, self.h, self.x
        q, v, tau_e = x[:n], x[n:2 * n], x[2 * n:]
        terms, tau_s, stiffness = spring_terms(q, u, self.robot)
        mass, bias = self.dynamics.at(q, v)
        inv = np.linalg.inv(mass)
        damping = self.model.dof_damping
        jac = np.zeros((3 * n, 3 * n))
        jac[:n, n:2 * n] = np.eye(n)
        jac[n:2 * n, :n] = -inv * stiffness
        jac[n:2 * n, n:2 * n] = -inv * damping
        jac[n:2 * n, 2 * n:] = inv
        rate = np.concatenate([v, inv @ (tau_s - bias - damping * v + tau_e), np.zeros(n)])
        dt = h / self.substeps
        back = np.linalg.inv(np.eye(3 * n) - dt * jac)  # one backward-Euler step of the linearised dynamics
        moved = np.zeros(3 * n)
        for _ in range(self.substeps):
            moved = back @ (moved + dt * rate)
        phi = np.linalg.matrix_power(back, self.substeps)
        self.x = x + moved
        change = (terms - self._terms) ** 2 + (DRIFT * h) * self._terms ** 2
        self._terms = terms
        self.P[2 * n:, 2 * n:] += np.diag(self.share ** 2 * change.sum(axis=0))  # the torques changed at the start
        self.P = phi @ self.P @ phi.T

    def update(self, t: float, y: NDArray, u: NDArray) -> tuple[NDArray, NDArray]:
        """Take the measurement ``y`` [rad] at ``t`` [s] and the rest lengths ``u`` [m] of the period that ended.

        The springs felt the command of ``delay`` periods before that; the first call starts the
        filter at rest on ``y``, ``u`` the command in force since before the start. A second
        measurement at the same ``t`` (the loop ended, the hold begins) changes nothing.

        Returns:
            ``(q, v)``: the estimated angles [rad] and velocities [rad/s].
        """
        n = self.n
        if self.t is not None and t <= self.t + 0.5 * self.h:
            return self.x[:n].copy(), self.x[n:2 * n].copy()
        self.t = t
        if self.x is None:
            self.commands.extend([u.copy()] * self.commands.maxlen)
            self._start(y, u)
            return y.copy(), np.zeros(n)
        self.commands.append(u.copy())
        self._predict(self.commands[0])
        nu = y - self.x[:n]
        self.S = self.P[:n, :n] + self.R
        gain = np.linalg.solve(self.S, self.P[:n]).T
        self.x = self.x + gain @ nu
        keep = np.eye(3 * n) - gain @ self.H
        self.P = keep @ self.P @ keep.T + gain @ self.R @ gain.T  # Joseph form: stays symmetric, positive
        self.nis.append(nu ** 2 / np.diag(self.S))
        return self.x[:n].copy(), self.x[n:2 * n].copy()

    def surprise(self) -> NDArray:
        """Each hinge's normalised squared innovations summed over the last :data:`WINDOW` periods (zeros before)."""
        if len(self.nis) < WINDOW:
            return np.zeros(self.n)
        return np.sum(self.nis, axis=0)

    def std(self) -> tuple[NDArray, NDArray]:
        """Standard deviations of the estimated angles [rad] and velocities [rad/s]."""
        d = np.sqrt(np.diag(self.P))
        return d[:self.n], d[self.n:2 * self.n]
