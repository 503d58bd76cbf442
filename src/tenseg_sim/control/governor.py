"""The acceleration governor: reference steps whose accelerations every hinge's springs can follow.

The step QP's increment ``dq`` can jump from one control period to the next (an active set
changing, a halved step), and a hinge held near its tension limit cannot exert back the torque
the tracker then asks. :class:`Governor` bounds the change ``D = dq - dq_prev`` so that::

    |(M(q) D)_i| <= share * R(|q_i|) * h^2        for every hinge i

(``M`` the mass matrix, ``R`` the restoring torque, ``h`` the control period), taking
``dq_prev + s D`` with the largest admissible ``s`` in [0, 1]. Safety beats dynamics: the governed
step must pass the reference's exact check (:mod:`tenseg_sim.control.reference`), else ``s`` is
raised towards 1; where none passes the step is *forced* (the admissible candidate with the least
torque demand).

More: the documentation's *The closed loop* page, *Long chains* (``docs/closed-loop.md``).
"""

from __future__ import annotations

import mujoco
import numba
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
        self._at: bytes | None = None  # the pose of the cached mass matrix and capacity
        self._mass = np.empty((model.nv, model.nv))
        self._capacity = np.empty(model.nv)

    def _evaluate(self, q: NDArray) -> None:
        """Compute the mass matrix and the capacity at ``q``, unless they are those of ``q`` already."""
        key = np.asarray(q, dtype=float).tobytes()
        if key == self._at:
            return
        m, d, r, s = self.model, self.data, self.robot, self.settings
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_crb(m, d)
        mujoco.mj_fullM(m, d, self._mass)
        back = statics.restoring_torque(q, r.a, r.b, r.stiffness, r.preload, s.min_tension, s.max_tension)
        self._capacity = s.authority * np.maximum(back, 0.0)
        self._at = key

    def mass(self, q: NDArray) -> NDArray:
        """The joint-space mass matrix at ``q`` [kg m^2] (computed once per pose; do not modify it)."""
        self._evaluate(q)
        return self._mass

    def capacity(self, q: NDArray) -> NDArray:
        """The torque the reference's accelerations may demand of each hinge at ``q`` [N m] (once per pose)."""
        self._evaluate(q)
        return self._capacity

    def excess(self, q: NDArray, change: NDArray) -> float | NDArray:
        """The largest ratio ``|(M(q) change)_i| / (capacity_i(q) h^2)`` over the hinges (0 for no change).

        Args:
            q: The reference before the step [rad].
            change: ``dq - dq_prev`` [rad], shape (n,); or several, shape (k, n), one ratio each
                (the mass matrix is computed once).
        """
        if not change.any():
            return 0.0 if change.ndim == 1 else np.zeros(change.shape[0])
        demand = change @ self.mass(q).T  # numpy's product (BLAS); the ratios compiled
        ratios = _largest_ratios(np.atleast_2d(demand), self.capacity(q) * self.period ** 2)
        return float(ratios[0]) if change.ndim == 1 else ratios

    def stoppable(self, q: NDArray, change: NDArray) -> bool:
        """Whether the tracker's answer to a change of the increment asks no hinge for more than its springs give.

        A change ``D`` of the reference's increment changes its velocity by ``D / h``, and the tracker
        answers with about ``M(q) D 2w / h`` (bandwidth ``w``): the torque the authority limit's stop
        rows bound for a stop (:mod:`tenseg_sim.robot.authority`). Each hinge may be asked for at most
        what its softest declared springs exert back, ``(1 - s) R(|q_i|)`` towards ``q = 0``
        (``s`` the stiffness uncertainty); outwards, away from zero, the springs are not the limit.
        Within the governor's own bound (``|M D| <= authority R h^2``) every change is stoppable
        while ``2 w h authority <= 1 - s`` (0.12 against 0.6 in the presets).

        Args:
            q: The reference before the step [rad].
            change: ``dq - dq_prev`` [rad].
        """
        s = self.settings
        inward = -np.sign(q) * (self.mass(q) @ change) * (2.0 * s.bandwidth / self.period)
        return bool((inward <= (1.0 - s.stiffness_uncertainty) / s.authority * self.capacity(q)).all())

    def share(self, q: NDArray, change: NDArray) -> float:
        """The largest ``s`` in [0, 1] with ``|M(q) s change| <= capacity(q) h^2`` at every hinge.

        Args:
            q: The reference before the step [rad].
            change: ``dq - dq_prev`` [rad].
        """
        excess = self.excess(q, change)
        return 1.0 if excess <= 1.0 else 1.0 / excess


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _largest_ratios(demand: NDArray, allowed: NDArray) -> NDArray:
    """Per row of ``demand`` (k, n): the largest ``|demand_i| / allowed_i`` over the hinges with a demand (0 if none).

    A zero ``allowed`` with a demand gives ``inf``, a NaN ratio NaN, as numpy's ``where`` and ``max`` would.
    """
    out = np.zeros(demand.shape[0])
    for r in range(demand.shape[0]):
        for i in range(demand.shape[1]):
            d = abs(demand[r, i])
            ratio = d / allowed[i] if d > 0.0 else 0.0
            if ratio > out[r] or ratio != ratio:
                out[r] = ratio
                if ratio != ratio:
                    break
    return out


def make_governor(model: mujoco.MjModel, robot: Robot, settings: TrackingSettings, rate: float) -> Governor | None:
    """The governor of a loop at ``rate`` [Hz], or ``None`` where ``settings.authority`` is 0 (off)."""
    return Governor(model, robot, settings, 1.0 / rate) if settings.authority > 0.0 else None
