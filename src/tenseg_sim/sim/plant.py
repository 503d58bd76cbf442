"""The simulated robot: MuJoCo's model and state with the declared faults, and its physics.

:class:`Plant` compiles the scenario's model with the faults' springs
(:func:`~tenseg_sim.config.faults.apply_springs`), passes the rest-length commands through the
faulty actuation (:class:`~tenseg_sim.config.faults.Actuation`), reads the joint angles through
the faulty sensor (:class:`~tenseg_sim.config.faults.Sensor`), and steps the physics, counting
contacts (:class:`~tenseg_sim.sim.monitor.ContactMonitor`) and snap-throughs (a hinge past the
tension limit, :func:`~tenseg_sim.robot.segment.tension_limit`).

Documentation: *The closed loop* (``docs/closed-loop.md``).
"""

from __future__ import annotations

import time

import mujoco
import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.faults import FaultSettings
from tenseg_sim.config.scenario import Scenario
from tenseg_sim.robot.segment import tension_limit
from tenseg_sim.sim import model
from tenseg_sim.sim.faults import FAULTS, Fault
from tenseg_sim.sim.monitor import ContactMonitor


@numba.njit(cache=True, nogil=True)
def past_limit(q: NDArray, limit: float) -> bool:
    """Whether any ``|q_i|`` exceeds ``limit`` [rad] (a hinge past the tension limit: a snap-through)."""
    for x in q:
        if x > limit or -x > limit:
            return True
    return False


class Plant:
    """MuJoCo's model and state of one run, with the scenario's faults.

    Args:
        scenario: The task (robot, obstacles, faults).
        rate: Control rate [Hz]: :meth:`step` advances the physics by one period.
        spec: The model to simulate (default the planar scene of ``scenario``, :func:`tenseg_sim.sim.model.build`).
        monitor: The contact counter's class (the spatial robot's measures its own self distances).
        faults: The faults to simulate (default the scenario's ``[faults]`` table).

    Attributes:
        faults: Every registered fault by name, active or not (each reports).
        acting: The active ones, in registry order: their hooks are called.
        actuating: Those of them that change the commands on their way to the springs (their
            :meth:`~tenseg_sim.sim.faults.Fault.actuate` is called every physics step).
        spec: The exact model simulated.
        m: The compiled model.
        d: Its state.
        monitor: The contact counter.
        command_u: The rest-length commands in force [m].
        substeps: Physics steps per control period.
        snaps: Physics steps with a hinge past the tension limit.
        first_snap: ``(time [s], hinge)`` of the first, or ``None``.
        physics_s: Wall time spent in the physics [s].
    """

    def __init__(self, scenario: Scenario, rate: float, spec: mujoco.MjSpec | None = None,
                 monitor: type[ContactMonitor] = ContactMonitor, faults: FaultSettings | None = None) -> None:
        settings = scenario.faults if faults is None else faults
        self.faults: dict[str, Fault] = {name: cls(settings, scenario.robot) for name, cls in FAULTS.items()}
        self.acting = [fault for fault in self.faults.values() if fault.active_in(settings)]
        self.actuating = [fault for fault in self.acting if type(fault).actuate is not Fault.actuate]
        self.spec = model.build(scenario) if spec is None else spec
        for fault in self.acting:
            fault.model(self.spec)
        self.m = self.spec.compile()
        self.d = mujoco.MjData(self.m)
        mujoco.mj_resetDataKeyframe(self.m, self.d, self.m.key("home").id)
        mujoco.mj_forward(self.m, self.d)
        self.command_u = self.d.ctrl.copy()
        self.monitor = monitor(self.m)
        for fault in self.acting:
            fault.attach(self.m, self.d, self.monitor)
        self.substeps = max(1, round(1.0 / rate / self.m.opt.timestep))
        self.snap_limit = tension_limit(scenario.robot.a, scenario.robot.b)
        self.snaps = 0
        self.first_snap: tuple[float, str] | None = None
        self.physics_s = 0.0

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.d.time)

    def measure(self) -> tuple[NDArray, NDArray]:
        """MuJoCo's joint angles and velocities (copies) [rad, rad/s]."""
        return self.d.qpos.copy(), self.d.qvel.copy()

    @property
    def struck(self) -> bool:
        """Whether a fault that strikes during the run (a tendon failure) has struck."""
        return any(fault.struck_at is not None for fault in self.acting)

    def sense(self, q: NDArray) -> NDArray:
        """The joint angles the controller measures of MuJoCo's ``q`` [rad] (through every active fault)."""
        y = q.copy()
        for fault in self.acting:
            y = fault.sense(y)
        return y

    def actuate(self, u: NDArray) -> None:
        """Command the rest lengths ``u`` [m] (they reach the springs through the active faults)."""
        self.command_u = u

    def slacken(self, segment: int, actuator: int | None = None) -> None:
        """Make ``segment`` (index) limp, both its rest lengths at the longest, or only spring ``actuator`` (index)."""
        pair = slice(2 * segment, 2 * segment + 2) if actuator is None else slice(actuator, actuator + 1)
        self.command_u[pair] = self.m.actuator_ctrlrange[pair, 1]

    def step(self, steps: int | None = None) -> None:
        """Advance the physics by ``steps`` physics steps (one control period, :attr:`substeps`, by default).

        Counts the contacts and the snap-throughs at every physics step.
        """
        t = time.perf_counter()
        m, d, qpos, limit = self.m, self.d, self.d.qpos, self.snap_limit
        d.ctrl[:] = self.command_u  # MuJoCo does not write the controls: unless a fault acts on them they stay as set
        for _ in range(self.substeps if steps is None else steps):
            if self.actuating:
                ctrl = self.command_u.copy()
                for fault in self.actuating:
                    ctrl = fault.actuate(ctrl)
                d.ctrl[:] = ctrl
            mujoco.mj_step(m, d)
            if d.ncon:
                self.monitor.count(d)
            if past_limit(qpos, limit):
                self.snaps += 1
                if self.first_snap is None:
                    self.first_snap = (float(d.time), f"hinge_{int(np.argmax(np.abs(qpos) > limit)) + 1}")
        self.physics_s += time.perf_counter() - t

    def clearances(self, a: float, b: float) -> tuple[float, float]:
        """MuJoCo's robot-obstacle and robot-robot clearances at the current pose [m] (links ``a``, ``b`` [m])."""
        mujoco.mj_kinematics(self.m, self.d)  # geom poses of the current qpos (mj_step leaves the previous ones)
        return self.monitor.clearance(self.d, a, b), self.monitor.self_clearance(self.d, a, b)
