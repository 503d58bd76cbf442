"""The clearance the uncertainty of the estimated state costs, and the follow limit.

With faults (:mod:`tenseg_sim.config.faults`) the loop reads only the measured angles ``y_k``,
through the Kalman filter of :mod:`tenseg_sim.control.kalman`. The margins and the speed floor of
the settle tests budget the noise a first-order low-pass of cutoff ``f_c`` (``[tracking]
velocity_cutoff``, ``alpha = exp(-2 pi f_c h)``) would leave (:func:`noise_left`; the derated
bandwidth of :func:`tenseg_sim.control.tracking.derated_bandwidth` is computed for its lag too):
the filter's error in the closed loop is below them (``tests/test_kalman.py``).
:func:`uncertainty_margin` is the clearance the true body may lack on top of the tracking error::

    B = K_SIGMA sigma_eps ||R||_2 + |b| ||R||_1 + (d / h) point_step

(noise, bias, delay; ``R`` from :func:`tenseg_sim.robot.body.levers`); every margin is raised by it.
:func:`follow_limit`: the hinge error beyond which a segment is not following its command.

More: the documentation's *Faults* page (``docs/faults.md``).
"""

from __future__ import annotations

import math

import numpy as np

from tenseg_sim.robot import body

#: Standard deviations of the noise the margin covers.
K_SIGMA = 3.0
#: A hinge whose measured error exceeds this (plus the noise and bias it can hold) is not following
#: its command [rad] (:func:`follow_limit`). Measured on the 34 scenarios of
#: ``scripts/bench_faults.py`` without a failure: at most 20 mrad with every fault at its target
#: together (median 14 mrad), 20 mrad with a 40 ms delay alone, 25 mrad at 80 ms; a broken spring
#: exceeds it within 10-20 ms.
FOLLOW_LIMIT = 0.05
#: The same for a hinge whose springs cannot exert the torque its tracker asks (a saturated command)
#: [rad]: without the authority to pull it back it runs off (to a snap-through, at the working limit
#: with a 4 mm rest-length error in ``curl``), so it is held by the stop rules of
#: :mod:`tenseg_sim.control.braking` as soon as it leaves the noise. No fault-free run saturates.
SATURATED_LIMIT = 0.01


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


def follow_limit(sigma: float, bias: float, limit: float = FOLLOW_LIMIT) -> float:
    """The estimated hinge error ``|q - q_ref|`` [rad] beyond which a segment is not following its command.

    ``limit`` (:data:`FOLLOW_LIMIT`, or :data:`SATURATED_LIMIT` for a saturated hinge) plus what
    noise and bias can put in one measurement, ``K_SIGMA sigma + |bias|`` (the estimate it is
    compared with has less noise than that; a broken spring the chi-square test of
    :mod:`tenseg_sim.control.kalman` finds first).
    """
    return limit + K_SIGMA * sigma + abs(bias)
