"""The acceleration governor: reference steps whose accelerations every hinge's springs can follow.

Near the tension limit a hinge's springs can drive it further out with ease but hardly pull it
back (:func:`tenseg_sim.robot.statics.restoring_torque`; :mod:`tenseg_sim.control.tracking`, *Authority*). The
loop's ``accel`` bounds the reference's acceleration along a smooth path
(:func:`~tenseg_sim.control.tracking.acceleration_limit`), but the step QP's increment ``dq`` can change
from one control period to the next by far more: an active set changing (a row, a joint reaching
its limit), the exact check halving a step, the gate stopping the reference. The tracker turns a
jump of the reference velocity into a torque at every hinge that carries the accelerated links,
and a hinge held near its limit cannot exert it back. Measured on the benchmark's ``long-016``
(48 segments, hinge 1 held at the working limit, ``global``): at t = 27.39 s every joint's
increment grew by 40 % in one step; the tracker asked 0.15 N m of hinge 1, whose springs exert at
most 0.069 N m back; hinge 1 ran away and passed the tension limit 0.11 s later, and the body hit
an obstacle. ``long-023`` (one step changing by 70 %, 0.22 N m asked of 0.096 N m) did the same.

The governor bounds the change ``D = dq - dq_prev`` of the reference's increment so that the
torque to accelerate the body along it stays within a share of what each hinge can exert back::

    |(M(q) D)_i| <= share * R(|q_i|) * h^2        for every hinge i

(``M`` the mass matrix from MuJoCo, ``R`` the restoring torque, ``h`` the control period): the
step taken is ``dq_prev + s D`` with the largest ``s`` in [0, 1] that satisfies it. ``R`` is the
smaller of the two directions' capacities, so the bound holds whichever way the hinge is pushed.
The share left over covers the tracker's feedback and the velocity-dependent forces.

Safety beats dynamics: the governed step is clipped to the step's box (the working limit, the
step bound) and must pass the same exact check as the solver's own (no distance below its floor,
:mod:`tenseg_sim.control.reference`). Where it does not, ``s`` is raised towards 1 (four times halving
the distance). If none passes, the step is *forced* (``metrics.json``: ``forced_steps``): of the
solver's checked step and the governed step shortened (by half, a quarter, or to no step, which
every check admits), the admissible one with the smallest torque demand is taken. The solver's
step alone, which an earlier version took, can demand far more: on the benchmark's ``long-001``
(44 segments, ``paper``, hinge 22 held 0.01 rad from its working limit and the body pressing on
three obstacles' disks), the exact check corrected almost every step at the slowest pace, the
solver's steps demanded up to 90 times what hinge 22 could exert back, and it snapped through.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.scenario import Robot
from tenseg_sim.config.settings import TrackingSettings
from tenseg_sim.robot import statics


class Governor:
    """The largest admissible share of a change of the reference's increment (module docstring).

    Args:
        model: The controller's model of the robot (its inertia is used).
        robot: Geometry, spring stiffness and preload.
        settings: The tension range and the ``authority`` share.
        period: The control period ``h`` [s].
    """

    def __init__(self, model: mujoco.MjModel, robot: Robot, settings: TrackingSettings, period: float) -> None:
        self.model, self.robot, self.settings, self.period = model, robot, settings, period
        self.data = mujoco.MjData(model)
        self._mass = np.empty((model.nv, model.nv))

    def mass(self, q: NDArray) -> NDArray:
        """The joint-space mass matrix at ``q`` [kg m^2]."""
        m, d = self.model, self.data
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_crb(m, d)
        mujoco.mj_fullM(m, d, self._mass)
        return self._mass

    def capacity(self, q: NDArray) -> NDArray:
        """The torque the reference's accelerations may demand of each hinge at ``q`` [N m]."""
        r, s = self.robot, self.settings
        back = statics.restoring_torque(q, r.a, r.b, r.stiffness, r.preload, s.min_tension, s.max_tension)
        return s.authority * np.maximum(back, 0.0)

    def excess(self, q: NDArray, change: NDArray) -> float | NDArray:
        """The largest ratio ``|(M(q) change)_i| / (capacity_i(q) h^2)`` over the hinges (0 for no change).

        Args:
            q: The reference before the step [rad].
            change: ``dq - dq_prev`` [rad], shape (n,); or several, shape (k, n), one ratio each
                (the mass matrix is computed once).
        """
        if not change.any():
            return 0.0 if change.ndim == 1 else np.zeros(change.shape[0])
        demand = np.abs(change @ self.mass(q).T)
        allowed = self.capacity(q) * self.period ** 2
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(demand > 0.0, demand / allowed, 0.0)
        return float(ratio.max()) if change.ndim == 1 else ratio.max(axis=-1)

    def share(self, q: NDArray, change: NDArray) -> float:
        """The largest ``s`` in [0, 1] with ``|M(q) s change| <= capacity(q) h^2`` at every hinge.

        Args:
            q: The reference before the step [rad].
            change: ``dq - dq_prev`` [rad].
        """
        excess = self.excess(q, change)
        return 1.0 if excess <= 1.0 else 1.0 / excess


def make_governor(model: mujoco.MjModel, robot: Robot, settings: TrackingSettings, rate: float) -> Governor | None:
    """The governor of a loop at ``rate`` [Hz], or ``None`` where ``settings.authority`` is 0 (off)."""
    return Governor(model, robot, settings, 1.0 / rate) if settings.authority > 0.0 else None
