"""The faults at run time: how each declared fault changes the simulated robot, one registered class each.

A :class:`Fault` reads its keys of the scenario's ``[faults]`` table
(:class:`~tenseg_sim.config.faults.FaultSettings`) and acts through the hooks the
:class:`~tenseg_sim.sim.plant.Plant` calls while it is active: :meth:`~Fault.model` (the spec
before compiling), :meth:`~Fault.attach` (the compiled model), :meth:`~Fault.actuate` (the command
on its way to the springs, every physics step) and :meth:`~Fault.sense` (the measured angles);
:meth:`~Fault.report` gives its entries of ``metrics.json``'s ``faults``. The built-in ones,
registered in :data:`FAULTS` in the order they act: :class:`SpringMismatch`, :class:`SensorError`,
:class:`Delay`, :class:`TendonBreak`. A new fault is one class passed to :func:`register_fault`,
its keys added to ``FaultSettings``. What the controller is told of the faults (raised margins,
derated bandwidth, follow limit) stays with :mod:`tenseg_sim.control.adaptation` and
:mod:`tenseg_sim.control.supervisor`.

Documentation: *Faults* (``docs/faults.md``).
"""

from __future__ import annotations

import collections
from dataclasses import fields
from typing import Any, ClassVar

import mujoco
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.faults import SIDES, FaultSettings
from tenseg_sim.config.scenario import Robot
from tenseg_sim.sim.monitor import ContactMonitor


class Fault:
    """One kind of fault: its ``[faults]`` keys and what it does to the model, the actuation and the sensing.

    Every hook defaults to doing nothing; a fault overrides the ones it needs.

    Args:
        settings: The scenario's ``[faults]`` table.
        robot: The robot the faults apply to.

    Attributes:
        struck_at: When a fault that strikes during the run struck [s]; ``None`` for one there from
            the start, or not yet struck.
    """

    #: Registry name.
    name: ClassVar[str] = ""
    #: The keys of the ``[faults]`` table it reads (``seed`` is shared, never one's own).
    keys: ClassVar[tuple[str, ...]] = ()

    def __init__(self, settings: FaultSettings, robot: Robot) -> None:
        self.settings, self.robot = settings, robot
        self.struck_at: float | None = None

    @classmethod
    def active_in(cls, settings: FaultSettings) -> bool:
        """Whether ``settings`` sets any of this fault's keys away from its default."""
        defaults = {f.name: f.default for f in fields(settings)}
        return any(getattr(settings, key) != defaults[key] for key in cls.keys)

    def model(self, spec: mujoco.MjSpec) -> None:  # noqa: B027 - a fault overrides the hooks it needs
        """Change the simulated model before it is compiled."""

    def attach(self, m: mujoco.MjModel, d: mujoco.MjData, monitor: ContactMonitor) -> None:  # noqa: B027
        """Take the compiled model, its state and the contact counter (at the home keyframe)."""

    def actuate(self, ctrl: NDArray) -> NDArray:
        """The rest lengths [m] that reach the springs this physics step of the ones ``ctrl`` passed on."""
        return ctrl

    def sense(self, q: NDArray) -> NDArray:
        """The angles [rad] the controller measures of the angles ``q`` passed on."""
        return q

    def report(self, stopped: float) -> dict[str, Any]:
        """Its entries of ``metrics.json``'s ``faults`` (also when inactive: the neutral values).

        Args:
            stopped: When the loop ended (the hold began) [s].
        """
        return {}


class SpringMismatch(Fault):
    """Springs unlike the model's: stiffness factors ``s_i`` and rest-length offsets ``e_i`` (drawn per spring).

    The springs are MuJoCo position actuators with gain ``s_i k`` and a bias ``s_i k e_i`` (force
    ``s_i k (u_i + e_i - L_i)``, tension only), so spring ``i`` has stiffness ``s_i k`` and rest
    length ``u_i + e_i`` for the command ``u_i``. A uniform factor (``stiffness_spread = 0``) scales
    every tension alike and leaves every equilibrium angle where it was; a spread or a rest-length
    error does not (:func:`tenseg_sim.robot.statics.forward` predicts by how much).

    Attributes:
        springs: The drawn values (:meth:`~tenseg_sim.config.faults.FaultSettings.draw`).
    """

    name = "springs"
    keys = ("stiffness_scale", "stiffness_spread", "rest_length_error")

    def __init__(self, settings: FaultSettings, robot: Robot) -> None:
        super().__init__(settings, robot)
        self.springs = settings.draw(robot.segments)

    def model(self, spec: mujoco.MjSpec) -> None:
        """Give the springs of ``spec`` (:func:`tenseg_sim.sim.model.build`) the drawn stiffness and offsets."""
        springs = self.springs
        for i in range(springs.stiffness.size):
            actuator = spec.actuator(f"spring_{i // 2 + 1}_{SIDES[i % 2]}")
            k = springs.stiffness[i] * self.robot.stiffness
            lmax = actuator.ctrlrange[1]
            actuator.gainprm[0] = k
            actuator.biasprm[:3] = [k * springs.rest_length[i], -k, 0.0]
            actuator.forcerange = [-k * lmax, 0.0]

    def report(self, stopped: float) -> dict[str, Any]:
        """The drawn factors and offsets [m]."""
        return {"stiffness_factors": self.springs.stiffness.tolist(),
                "rest_length_offsets": self.springs.rest_length.tolist()}


class SensorError(Fault):
    """The joint-angle sensors: the true angles plus the bias and white Gaussian noise (stream 2 of the seed)."""

    name = "sensor"
    keys = ("sensor_noise", "sensor_bias")

    def __init__(self, settings: FaultSettings, robot: Robot) -> None:
        super().__init__(settings, robot)
        self.noise, self.bias = settings.sensor_noise, settings.sensor_bias
        self.rng = np.random.default_rng([settings.seed, 2])

    def sense(self, q: NDArray) -> NDArray:
        """The measured angles of the angles ``q`` [rad]."""
        return q + self.bias + self.noise * self.rng.standard_normal(q.shape)


class Delay(Fault):
    """A delay line: every command reaches the springs ``delay`` later, rounded to whole physics steps.

    Attributes:
        steps: The delay in physics steps.
    """

    name = "delay"
    keys = ("delay",)

    def __init__(self, settings: FaultSettings, robot: Robot) -> None:
        super().__init__(settings, robot)
        self.steps = 0
        self.line: collections.deque = collections.deque()

    def attach(self, m: mujoco.MjModel, d: mujoco.MjData, monitor: ContactMonitor) -> None:
        """Fill the line with the home keyframe's commands."""
        self.steps = round(self.settings.delay / m.opt.timestep)
        self.line = collections.deque([d.ctrl.copy()] * self.steps)

    def actuate(self, ctrl: NDArray) -> NDArray:
        """The command of ``steps`` physics steps ago (``ctrl`` enters the line)."""
        self.line.append(ctrl)
        return self.line.popleft()

    def report(self, stopped: float) -> dict[str, Any]:
        """The delay in physics steps."""
        return {"delay_steps": self.steps}


class TendonBreak(Fault):
    """One spring fails at a given time: ``broken`` (gain and bias zeroed) or ``stuck`` (its rest length kept).

    Attributes:
        before: ``(contacts, self-contacts)`` when it failed, else ``None``.
    """

    name = "tendon_failure"
    keys = ("tendon_failure",)

    def __init__(self, settings: FaultSettings, robot: Robot) -> None:
        super().__init__(settings, robot)
        self.failure = settings.tendon_failure
        self.before: tuple[int, int] | None = None
        self.stuck = 0.0

    def attach(self, m: mujoco.MjModel, d: mujoco.MjData, monitor: ContactMonitor) -> None:
        """Keep the model (a broken spring's gain is zeroed in it), its state and the contact counter."""
        self.m, self.d, self.monitor = m, d, monitor

    def actuate(self, ctrl: NDArray) -> NDArray:
        """Fail the spring once its time has come (within half a physics step); a stuck one keeps its rest length."""
        f, m, d = self.failure, self.m, self.d
        if self.struck_at is None and d.time >= f.time - 0.5 * m.opt.timestep:
            self.struck_at = float(d.time)
            self.stuck = float(d.ctrl[f.actuator])
            self.before = (self.monitor.contacts, self.monitor.self_contacts)
            if f.mode == "broken":
                m.actuator_gainprm[f.actuator, 0] = 0.0
                m.actuator_biasprm[f.actuator, :3] = 0.0
        if self.struck_at is not None and f.mode == "stuck":
            ctrl[f.actuator] = self.stuck
        return ctrl

    def report(self, stopped: float) -> dict[str, Any]:
        """When it failed, how long the loop took to stop after it [s], and the contacts after it.

        The stop is timed only if it failed before the loop ended; a failure during the final hold
        still counts its contacts.
        """
        failed, at = self.struck_at is not None, self.struck_at
        after = (self.monitor.contacts - self.before[0], self.monitor.self_contacts - self.before[1]) if failed \
            else (None, None)
        return {"failed_at": at, "stopped_after_failure": stopped - at if failed and at <= stopped else None,
                "contacts_after_failure": after[0], "self_contacts_after_failure": after[1]}


#: Registered faults by name, in the order they act (on the command, on the measurement).
FAULTS: dict[str, type[Fault]] = {}


def register_fault(cls: type[Fault]) -> type[Fault]:
    """Register a fault class under its ``name`` (usable as a decorator)."""
    FAULTS[cls.name] = cls
    return cls


for _cls in (SpringMismatch, SensorError, Delay, TendonBreak):
    register_fault(_cls)
