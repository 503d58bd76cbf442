"""State estimation from noisy joint angles, and the clearance its uncertainty costs.

With faults (:mod:`tenseg_sim.config.faults`) the loop reads only the measured angles ``y_k``,
through an :class:`Estimator`: the velocity is a finite difference through a first-order low-pass
filter of cutoff ``f_c`` (``[tracking] velocity_cutoff``), ``alpha = exp(-2 pi f_c h)``; the pose
the gate sees is ``q_ref`` plus the filtered tracking error. :func:`uncertainty_margin` is the
clearance the true body may lack on top of the tracking error::

    B = K_SIGMA sigma_eps ||R||_2 + |b| ||R||_1 + (d / h) point_step

(noise, bias, delay; ``R`` from :func:`tenseg_sim.robot.body.levers`); every margin is raised by it.
:func:`follow_limit`: the hinge error beyond which a segment is not following its command.

More: the documentation's *Faults* page (``docs/faults.md``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.robot import body

#: Standard deviations of the noise the margin covers.
K_SIGMA = 3.0
#: A hinge whose measured error exceeds this (plus the noise and bias it can hold) is not following
#: its command [rad] (:func:`follow_limit`). Measured on the 34 scenarios of
#: ``scripts/bench_faults.py`` without a failure: at most 20 mrad with every fault at its target
#: together (median 14 mrad), 20 mrad with a 40 ms delay alone, 25 mrad at 80 ms; a broken spring
#: exceeds it within 10-20 ms.
FOLLOW_LIMIT = 0.05


def smoothing(rate: float, cutoff: float) -> float:
    """The filter coefficient ``alpha = exp(-2 pi f_c / rate)`` of a cutoff ``f_c`` [Hz] at ``rate`` [Hz]."""
    return math.exp(-2.0 * math.pi * cutoff / rate)


def noise_left(sigma: float, rate: float, cutoff: float) -> tuple[float, float]:
    """Standard deviations of white angle noise ``sigma`` [rad] after the filters.

    Returns:
        ``(sigma_eps [rad], sigma_v [rad/s])``: in the filtered error and in the velocity estimate.
    """
    alpha, h = smoothing(rate, cutoff), 1.0 / rate
    return (sigma * math.sqrt((1.0 - alpha) / (1.0 + alpha)),
            sigma * (1.0 - alpha) / h * math.sqrt(2.0 / (1.0 + alpha)))


def uncertainty_margin(sigma: float, bias: float, delay: float, robot, rate: float, cutoff: float,
                       point_step: float) -> float:
    """The clearance ``B`` [m] that noise, bias and delay cost (see the module docstring).

    Args:
        sigma: Declared standard deviation of the angle noise [rad].
        bias: Declared bound of the angle bias [rad].
        delay: Declared actuation delay [s].
        robot: The :class:`tenseg_sim.config.scenario.Robot`.
        rate: Control rate [Hz].
        cutoff: Cutoff of the estimator's filters [Hz].
        point_step: Largest motion of a body point per reference step [m] (``inf``: none, then
            the delay is not covered).
    """
    levers = body.levers(robot.segments, robot.a, robot.b)
    sigma_eps = noise_left(sigma, rate, cutoff)[0]
    moved = delay * rate * point_step if delay > 0 and np.isfinite(point_step) else 0.0
    return float(K_SIGMA * sigma_eps * np.linalg.norm(levers) + abs(bias) * levers.sum() + moved)


def follow_limit(sigma: float, bias: float) -> float:
    """The measured hinge error ``|y - q_ref|`` [rad] beyond which a segment is not following its command.

    :data:`FOLLOW_LIMIT` plus what noise and bias can put in one measurement,
    ``K_SIGMA sigma + |bias|``. The raw measurement, not the filtered error, is compared: the
    filter would add its lag (32 ms at 5 Hz) to the detection, and at the noise levels accepted
    :data:`FOLLOW_LIMIT` is already many standard deviations.
    """
    return FOLLOW_LIMIT + K_SIGMA * sigma + abs(bias)


class Estimator:
    """Velocity and pose from the measured angles (see the module docstring).

    Args:
        rate: Control rate [Hz] (the measurements' rate).
        cutoff: Cutoff of the low-pass filters [Hz].
    """

    def __init__(self, rate: float, cutoff: float) -> None:
        self.alpha, self.h = smoothing(rate, cutoff), 1.0 / rate
        self.last: NDArray | None = None
        self.velocity: NDArray | None = None
        self.error: NDArray | None = None

    def update(self, y: NDArray, q_ref: NDArray) -> tuple[NDArray, NDArray]:
        """Take the measurement ``y`` [rad] taken while the reference was ``q_ref`` [rad].

        The first measurement starts the filters at rest, on it.

        Returns:
            ``(v [rad/s], pose [rad])``: the velocity estimate and ``q_ref + eps``.
        """
        a = self.alpha
        if self.last is None:
            self.velocity, self.error = np.zeros_like(y), y - q_ref
        else:
            self.velocity = a * self.velocity + (1.0 - a) * (y - self.last) / self.h
            self.error = a * self.error + (1.0 - a) * (y - q_ref)
        self.last = y.copy()
        return self.velocity.copy(), q_ref + self.error
