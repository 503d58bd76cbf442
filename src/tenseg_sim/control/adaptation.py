"""Controller adaptation: the preset a run uses, and the reference's pace.

:func:`adapted` makes the preset for a scenario (the acceleration a long chain can hold back,
:func:`held_back`; the declared faults' derated bandwidth and raised margins); :func:`pace` slows
the reference down while it needs steps the hinges cannot follow (:data:`SLOW_DOWN`,
:data:`SPEED_UP`, :data:`MIN_PACE`).

Documentation: *The closed loop* (``docs/closed-loop.md``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.control.controller import Controller
from tenseg_sim.control.estimation import uncertainty_margin
from tenseg_sim.control.reference import StepReport
from tenseg_sim.control.tracking import acceleration_limit, derated_bandwidth

#: Pace kept after a forced step (:func:`pace`).
SLOW_DOWN = 0.8
#: Pace regained per step otherwise (back to full speed in a second at 100 Hz).
SPEED_UP = 0.01
#: Smallest pace.
MIN_PACE = 0.02


def pace(current: float, report: StepReport) -> float:
    """The reference's next speed factor: slower while it needs steps the hinges cannot follow.

    A forced step (:mod:`tenseg_sim.control.governor`) changed the reference's increment by more than the
    springs can exert back, because a gentler step failed the exact check: the reference is
    pressing against a limit, and the solver's steps jump (an active set or the exact check's
    halving switching from step to step). Those jumps scale with the step length, so the reference
    slows down, by :data:`SLOW_DOWN` per forced step, and speeds up again by :data:`SPEED_UP` per
    step after. The pace scales the whole step (:meth:`~tenseg_sim.control.reference.Reference.advance`),
    not the driver's displacement alone: pressed between obstacles, a long chain's steps are
    push-outs and self-motion more than end-effector motion (``long-001``, 44 segments, ``paper``:
    at the slowest pace of the driver alone its body still moved at the step bound, and hinge 22,
    0.01 rad from its working limit, snapped through).
    """
    if report.forced:
        return max(MIN_PACE, SLOW_DOWN * current)
    return min(1.0, current + SPEED_UP)


def held_back(ctl: Controller, scenario: Scenario) -> Controller:
    """The preset at the acceleration a long chain's springs can hold back (:func:`.tracking.acceleration_limit`).

    Where the limit is below ``loop.accel`` by the factor ``f``, ``accel`` is scaled by ``f`` and
    the reference's speeds by ``sqrt(f)`` (:meth:`~tenseg_sim.control.controller.Controller.slowed`:
    ``speed``, the step bound, the rows' push-outs): every acceleration of the reference, along the
    path and ``v^2`` times its curvature, then scales by ``f``. The velocity dampers of the limits (a
    ``gain`` below 1) scale by ``sqrt(f)`` too: a damper's deceleration is ``gain v / h``, so it
    stays matched to the slowed loop. Without the step bound and the push-outs, a long chain
    pressed between obstacles moved its body at the full step bound (2 mm per step) at the
    slowest pace, in push-outs alone (``long-001``, 44 segments, ``paper``), and no step the exact
    check admitted could stop it within what its weakest hinge could exert.
    """
    scale = acceleration_limit(scenario.robot, ctl.tracking) / ctl.loop.accel
    if scale >= 1.0:
        return ctl
    slowed = ctl.slowed(np.sqrt(scale))
    return replace(slowed, loop=replace(slowed.loop, accel=scale * ctl.loop.accel),
                   step=slowed.step.damped(np.sqrt(scale)))


def adapted(ctl: Controller, scenario: Scenario) -> tuple[Controller, float]:
    """The preset for the scenario's declared faults, and the clearance ``B`` [m] they cost.

    First the acceleration limit of long chains (:func:`held_back`); last the limits computed for the
    robot, the tracker and the loop as adapted (``Controller.resolved``). Without faults: the preset,
    no integral action (the robot is its model), ``B = 0``. With faults: the bandwidth derated to
    keep its phase margin with the velocity estimate and the delay
    (:func:`~tenseg_sim.control.tracking.derated_bandwidth`), the reference slowed by the same factor
    (speed and step bound: the tracking lag, speed over bandwidth, stays as it was), and every
    margin raised by ``B`` (:func:`~tenseg_sim.control.estimation.uncertainty_margin`, of the slowed step).
    """
    ctl = held_back(ctl, scenario)
    f, tr = scenario.faults, ctl.tracking
    if not f.active:
        return replace(ctl, tracking=replace(tr, integral_time=0.0)).resolved(scenario.robot), 0.0
    bandwidth = derated_bandwidth(tr.bandwidth, f.delay, 1.0 / ctl.loop.rate, tr.velocity_cutoff)
    ctl = replace(ctl.slowed(bandwidth / tr.bandwidth), tracking=replace(tr, bandwidth=bandwidth))
    margin = uncertainty_margin(f.sensor_noise, f.sensor_bias, f.delay, scenario.robot, ctl.loop.rate,
                                tr.velocity_cutoff, ctl.step.point_step)
    return ctl.with_margin(margin).resolved(scenario.robot), margin
