"""The authority limit: no hinge turns outwards faster than its softest declared springs can stop it.

Documentation: *The step QP* (``docs/step-qp.md``) and *The closed loop*, *Authority*
(``docs/closed-loop.md``); the statics behind it: :mod:`tenseg_sim.robot.authority`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.scenario import DEFAULT_PRELOAD, DEFAULT_STIFFNESS, Robot
from tenseg_sim.config.settings import LoopSettings, TrackingSettings
from tenseg_sim.errors import ScenarioError
from tenseg_sim.redundancy.limits.base import Limit, check_gain
from tenseg_sim.redundancy.state import StepState
from tenseg_sim.robot import authority

#: Code of this limit in the compiled assembly.
AUTHORITY = 12


class Declared(NamedTuple):
    """What the run declares about the springs and the loop (:meth:`AuthorityLimit.resolved`).

    Attributes:
        stiffness: Nominal spring stiffness [N/m] (the robot's).
        preload: Spring tension at ``q = 0`` [N] (the robot's).
        uncertainty: Declared stiffness uncertainty ``s`` (``tracking.stiffness_uncertainty``).
        min_tension: Smallest commanded tension, a fraction of the preload (``tracking.min_tension``).
        max_tension: Largest commanded tension, a fraction of the preload (``tracking.max_tension``).
        period: The control period: the time of one step [s] (``1 / loop.rate``).
    """

    stiffness: float = DEFAULT_STIFFNESS
    preload: float = DEFAULT_PRELOAD
    uncertainty: float = TrackingSettings.stiffness_uncertainty
    min_tension: float = TrackingSettings.min_tension
    max_tension: float = TrackingSettings.max_tension
    period: float = 1.0 / LoopSettings.rate


@numba.njit(cache=True, nogil=True)
def authority_kernel(p: NDArray, q: NDArray, lb: NDArray, ub: NDArray) -> None:
    """Outward bound ``c_s sqrt W(|q_s|)`` of each joint in place: ``p = [c_1 .. c_n, q*, sqrt W table]``.

    ``sqrt W`` is interpolated linearly on its equal intervals of ``[0, q*]`` (0 from ``q*`` on). A
    joint at ``q > 0`` is bounded above, at ``q < 0`` below, at 0 both; the bound is never negative,
    so ``dq = 0`` stays admissible and a joint carried past ``q*`` may still come back.
    """
    n = q.size
    top, table = p[n], p[n + 1:]
    last = table.size - 1
    for s in range(n):
        t = abs(q[s]) / top * last
        if not t < last:  # at or past q* (or NaN: no index from it)
            root = 0.0
        else:
            j = int(t)
            root = table[j] + (t - j) * (table[j + 1] - table[j])
        bound = p[s] * root
        if q[s] >= 0.0:
            ub[s] = min(ub[s], bound)
        if q[s] <= 0.0:
            lb[s] = max(lb[s], -bound)


@dataclass(frozen=True)
class AuthorityLimit(Limit):
    """``|q + dq|`` grows by at most ``share * h * w_s(|q|)`` in a step (:mod:`tenseg_sim.robot.authority`).

    ``w_s`` is the stopping speed: the outward speed from which springs as soft as the declared
    uncertainty allows still stop the hinge short of its point of no return, with the chain beyond
    it as heavy as it can be. The bound shrinks to 0 at the point of no return, so every pose the
    reference reaches keeps the hinge catchable. The joint-space planners keep the range where the
    step bound's full speed is within it (:meth:`planning_range`).

    Attributes:
        share: Fraction of the stopping speed a step may use, in (0, 1].
        declared: The springs, the tension range and the period it is computed for; the run sets them
            from the robot and the preset's ``[tracking]`` and ``[loop]`` (:meth:`resolved`), not a table.
    """

    share: float = 1.0
    declared: Declared = field(default=Declared())
    name = "authority"

    def __post_init__(self) -> None:
        check_gain(self.share, "limits.authority.share")
        if not isinstance(self.declared, Declared):
            raise ScenarioError("limits.authority.declared", "is set by the run from the robot, [tracking] and "
                                                             "[loop]; a preset sets only share")

    def resolved(self, robot: Robot, tracking: TrackingSettings, loop: LoopSettings) -> AuthorityLimit:
        """This limit for the run's robot, tracker and loop (:class:`Declared`)."""
        return replace(self, declared=Declared(robot.stiffness, robot.preload, tracking.stiffness_uncertainty,
                                               tracking.min_tension, tracking.max_tension, 1.0 / loop.rate))

    def _parameters(self, n: int, a: float, b: float) -> NDArray:
        """``[c_1 .. c_n, q*, sqrt W table]`` of :func:`authority_kernel`, ``c = share h sqrt(2 (1 - s) / I)``."""
        d = self.declared
        top, table = authority.work_table(a, b, d.stiffness, d.preload, d.min_tension, d.max_tension)
        scale = self.share * d.period * np.sqrt(2.0 * (1.0 - d.uncertainty) / authority.distal_inertia(n, a, b))
        return np.concatenate((scale, [top], table))

    def bounds(self, state: StepState, lb: NDArray, ub: NDArray) -> None:
        """See :func:`authority_kernel`."""
        r = state.robot
        authority_kernel(self._parameters(state.n, r.a, r.b), state.q, lb, ub)

    def compiled(self, n: int, a: float, b: float) -> tuple[int, NDArray]:
        """The kernel's parameters."""
        return AUTHORITY, self._parameters(n, a, b)

    def planning_range(self, robot: Robot, speed: NDArray) -> NDArray:
        """The largest ``|q|`` of each hinge at which it may turn outwards at ``speed`` [rad/s] (shape (n,)) [rad]."""
        d = self.declared
        return authority.usable_range(speed / self.share, authority.distal_inertia(robot.segments, robot.a, robot.b),
                                      d.uncertainty, robot.a, robot.b, d.stiffness, d.preload, d.min_tension,
                                      d.max_tension)

    def to_dict(self) -> dict:
        """``share`` (the declared values are the run's robot, tracker and loop, recorded with them)."""
        return {"share": self.share}
