"""The authority limit: every step is one the softest declared springs can stop, and catch.

Two parts, both from the statics with the declared stiffness uncertainty ``s``
(:mod:`tenseg_sim.robot.authority`):

- **The stop rows.** Holding still is a stop at once (the tracking gate's argument needs a
  reference that stands), and the tracker then asks ``tau = M(q) 2 w (0 - v)`` of the hinges
  (:mod:`tenseg_sim.control.tracking`, bandwidth ``w``). A hinge near its tension limit can hardly
  pull back, and when it cannot give its share the others' torques push it further out: a chain held
  at once near a hinge's limit snaps through (``tests/test_authority.py``). So for each hinge ``i``,
  with ``sigma_i = sign(q_i)`` the direction it can hardly resist::

      sigma_i (M(q) dq)_i <= share (1 - s) R(|q_i| + o_i) h / (2 w)

  (``dq / h`` the reference's velocity, ``R`` the restoring torque, ``M`` the planar chain's mass
  matrix, :func:`~tenseg_sim.robot.authority.mass_matrix`, ``o_i`` the farthest the box lets the
  hinge step outwards): the torque a stop at once asks of each hinge in its weak direction, the
  other hinges' share included, stays within what springs as soft as ``1 - s`` of nominal exert
  where the step may end (``R`` falls outwards: by up to a fifth over one step of a distal hinge
  near the working limit). ``dq = 0`` always satisfies them; a row that the box cannot make
  binding is left out (exact). At ``q_i = 0`` exactly (a straight start) the row bounds the positive
  direction only: both are equally strong there, with the largest restoring torque (20 times the
  one at the working limit for a = 0.025, b = 0.05), and the next step leaves the zero.
- **The box.** Outwards, ``|q + dq|`` grows by at most ``d``, the largest step with
  ``d <= share h w_s(|q| + d)``: the speed ``d / h`` a step leaves a hinge with is within the
  stopping speed ``w_s`` where the step ends (0 from the point of no return on), so a hinge carried
  outwards is still caught before it runs away, however large the step (``w_s`` falls steeply
  near the point of no return: bounded by its value where the step starts, one step of a light
  distal hinge could end past it).

Documentation: *The step QP* (``docs/step-qp.md``) and *The closed loop*, *Authority*
(``docs/closed-loop.md``).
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
    """What the run declares about the springs, the tracker and the loop (:meth:`AuthorityLimit.resolved`).

    Attributes:
        stiffness: Nominal spring stiffness [N/m] (the robot's).
        preload: Spring tension at ``q = 0`` [N] (the robot's).
        uncertainty: Declared stiffness uncertainty ``s`` (``tracking.stiffness_uncertainty``).
        min_tension: Smallest commanded tension, a fraction of the preload (``tracking.min_tension``).
        max_tension: Largest commanded tension, a fraction of the preload (``tracking.max_tension``).
        bandwidth: The tracker's bandwidth ``w`` [rad/s] (``tracking.bandwidth``, as derated for faults).
        period: The control period: the time of one step [s] (``1 / loop.rate``).
    """

    stiffness: float = DEFAULT_STIFFNESS
    preload: float = DEFAULT_PRELOAD
    uncertainty: float = TrackingSettings.stiffness_uncertainty
    min_tension: float = TrackingSettings.min_tension
    max_tension: float = TrackingSettings.max_tension
    bandwidth: float = TrackingSettings.bandwidth
    period: float = 1.0 / LoopSettings.rate


@numba.njit(cache=True, nogil=True)
def _lookup(table: NDArray, top: float, x: float) -> float:
    """``table`` (on equal intervals of ``[0, top]``) at ``|x|``, linearly; 0 from ``top`` on (and for NaN)."""
    last = table.size - 1
    t = abs(x) / top * last
    if not t < last:
        return 0.0
    j = int(t)
    return table[j] + (t - j) * (table[j + 1] - table[j])


@numba.njit(cache=True, nogil=True)
def _tables(p: NDArray, n: int) -> tuple[NDArray, float, NDArray, NDArray, float]:
    """Views of ``p = [c_1 .. c_n, q*, T, sqrt W (T + 1), R (T + 1), stop factor]``."""
    top, size = p[n], int(p[n + 1]) + 1
    return p[:n], top, p[n + 2:n + 2 + size], p[n + 2 + size:n + 2 + 2 * size], p[n + 2 + 2 * size]


@numba.njit(cache=True, nogil=True)
def _caught_step(root: NDArray, top: float, scale: float, x: float, within: float) -> float:
    """The largest outward step ``d <= within`` from ``|q| = x`` with ``d <= scale sqrt W(x + d)`` [rad].

    ``d - scale sqrt W(x + d)`` grows with ``d`` (``W`` falls), so its zero is found by bisection, keeping
    the end at which the inequality holds as evaluated; ``within`` (the box so far) is returned where it
    holds already, or where it is not positive (the step is not outwards anyway).
    """
    if within <= 0.0 or within <= scale * _lookup(root, top, x + within):
        return within
    low, high = 0.0, min(within, scale * _lookup(root, top, x))
    if high <= scale * _lookup(root, top, x + high):
        return high
    for _ in range(60):
        mid = 0.5 * (low + high)
        if mid <= scale * _lookup(root, top, x + mid):
            low = mid
        else:
            high = mid
    return low


@numba.njit(cache=True, nogil=True)
def authority_kernel(p: NDArray, q: NDArray, lb: NDArray, ub: NDArray) -> None:
    """The box in place: each joint's outward bound :func:`_caught_step` (``p``: :func:`_tables`).

    A joint at ``q > 0`` is bounded above, at ``q < 0`` below, at 0 both; the bound is never negative,
    so ``dq = 0`` stays admissible and a joint carried past ``q*`` may still come back.

    Args:
        p: The limit's parameters.
        q: The reference pose [rad].
        lb: Lower bounds of the step so far, tightened in place [rad].
        ub: Upper bounds of the step so far, tightened in place [rad].
    """
    scale, top, root, _, _ = _tables(p, q.size)
    for s in range(q.size):
        x = abs(q[s])
        if q[s] >= 0.0:
            ub[s] = _caught_step(root, top, scale[s], x, ub[s])
        if q[s] <= 0.0:
            lb[s] = -_caught_step(root, top, scale[s], x, -lb[s])


@numba.njit(cache=True, nogil=True)
def stop_rows(p: NDArray, q: NDArray, joints: NDArray, ee: NDArray, a: float, b: float, lb: NDArray, ub: NDArray,
              activation: bool, G: NDArray, h: NDArray, keys: NDArray, groups: NDArray) -> int:
    """The stop rows ``-sigma_i (M dq)_i >= -factor R(|q_i| + o_i)`` into the buffers; return the count.

    ``o_i`` is the farthest outward step the box allows (``ub_i`` at ``q_i >= 0``, else ``-lb_i``; at
    least 0): ``R`` where the step may end. Row ``i`` (key ``i``, joint ``i + 1``) is left out where
    the box cannot make it bind: ``sum_j |M_ij| max(-lb_j, ub_j) <= factor R(|q_i| + o_i)``.

    Args:
        p: The limit's parameters (:func:`_tables`).
        q: The reference pose [rad].
        joints: Its joint centres, shape (n, 2) [m].
        ee: Its end effector [m].
        a: Half base width [m].
        b: Triangle height [m].
        lb: Lower bounds of the step (the whole box) [rad].
        ub: Upper bounds of the step [rad].
        activation: Whether rows that cannot bind are left out.
        G: Row buffer: ``G dq >= h``, from row 0.
        h: Right-hand side buffer [kg m^2].
        keys: The rows' keys (the hinge index).
        groups: The rows' groups (the joint, ``i + 1``).

    Returns:
        The number of rows written.
    """
    n = q.size
    _, top, _, back, factor = _tables(p, n)
    mass = authority.mass_matrix(joints, ee, a, b)
    box = np.maximum(-lb, ub)
    count = 0
    for i in range(n):
        outward = ub[i] if q[i] >= 0.0 else -lb[i]
        allowed = factor * _lookup(back, top, abs(q[i]) + max(outward, 0.0))
        reach = 0.0
        for j in range(n):
            reach += abs(mass[i, j]) * box[j]
        if activation and reach <= allowed:
            continue
        sign = -1.0 if q[i] >= 0.0 else 1.0
        for j in range(n):
            G[count, j] = sign * mass[i, j]
        h[count] = -allowed
        keys[count] = i
        groups[count] = i + 1
        count += 1
    return count


@dataclass(frozen=True)
class AuthorityLimit(Limit):
    """Steps the softest declared springs can stop at once and catch (the module docstring).

    Attributes:
        share: Fraction of the springs' authority a step may use, in (0, 1].
        declared: The springs, the tension range, the bandwidth and the period it is computed for;
            the run sets them from the robot and the preset's ``[tracking]`` and ``[loop]``
            (:meth:`resolved`), not a table. A step built by hand keeps the defaults (the default
            robot's springs, tracker and loop) until resolved.
    """

    share: float = 1.0
    declared: Declared = field(default=Declared())
    name = "authority"
    guards = "springs"

    def __post_init__(self) -> None:
        check_gain(self.share, "limits.authority.share")
        if not isinstance(self.declared, Declared):
            raise ScenarioError("limits.authority.declared", "is set by the run from the robot, [tracking] and "
                                                             "[loop]; a preset sets only share")

    def resolved(self, robot: Robot, tracking: TrackingSettings, loop: LoopSettings) -> AuthorityLimit:
        """This limit for the run's robot, tracker and loop (:class:`Declared`)."""
        return replace(self, declared=Declared(robot.stiffness, robot.preload, tracking.stiffness_uncertainty,
                                               tracking.min_tension, tracking.max_tension, tracking.bandwidth,
                                               1.0 / loop.rate))

    def describe(self, key: int, n: int, m: int) -> tuple[str, str]:
        """Row ``key`` keeps a stop of hinge ``key + 1`` within what its springs exert."""
        return f"hinge_{key + 1}", ""

    def size(self, n: int, m: int) -> int:
        """One row per hinge."""
        return n

    def _parameters(self, n: int, a: float, b: float) -> NDArray:
        """``[c_1 .. c_n, q*, T, sqrt W, R, stop factor]`` (:func:`_tables`).

        ``c = share h sqrt(2 (1 - s) / I)`` (the box: ``c sqrt W = share h w_s``), the factor
        ``share (1 - s) h / (2 w)`` (the rows).
        """
        d = self.declared
        top, root, back = authority.work_table(a, b, d.stiffness, d.preload, d.min_tension, d.max_tension)
        scale = self.share * d.period * np.sqrt(2.0 * (1.0 - d.uncertainty) / authority.distal_inertia(n, a, b))
        factor = self.share * (1.0 - d.uncertainty) * d.period / (2.0 * d.bandwidth)
        return np.concatenate((scale, [top, root.size - 1], root, back, [factor]))

    def bounds(self, state: StepState, lb: NDArray, ub: NDArray) -> None:
        """See :func:`authority_kernel`."""
        r = state.robot
        authority_kernel(self._parameters(state.n, r.a, r.b), state.q, lb, ub)

    def rows(self, state: StepState, lb: NDArray, ub: NDArray, G: NDArray, h: NDArray, keys: NDArray,
             groups: NDArray, activation: bool) -> int:
        """See :func:`stop_rows`."""
        r = state.robot
        return stop_rows(self._parameters(state.n, r.a, r.b), state.q, state.joints, state.ee, r.a, r.b, lb, ub,
                         activation, G, h, keys, groups)

    def compiled(self, n: int, a: float, b: float) -> tuple[int, NDArray]:
        """The kernels' parameters."""
        return AUTHORITY, self._parameters(n, a, b)

    def planning_range(self, robot: Robot, speed: NDArray) -> NDArray:
        """The largest ``|q|`` of each hinge from which it may turn outwards at ``speed`` [rad/s] (shape (n,)) [rad].

        Where a step at ``speed`` ends within the stopping speed: the box's range (the rows slow a
        motion there further, where stopping it at once would ask more than the springs can give).
        """
        d = self.declared
        return authority.usable_range(speed / self.share, authority.distal_inertia(robot.segments, robot.a, robot.b),
                                      d.uncertainty, robot.a, robot.b, d.stiffness, d.preload, d.min_tension,
                                      d.max_tension, d.period * self.share)

    def to_dict(self) -> dict:
        """``share`` (the declared values are the run's robot, tracker and loop, recorded with them)."""
        return {"share": self.share}
