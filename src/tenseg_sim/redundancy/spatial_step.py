"""The step QP of the spatial manipulator: the planar step's tasks and limits with 3D kinematics and exact distances.

:class:`SpatialStep` takes the same :class:`~tenseg_sim.redundancy.tasks.Task` and
:class:`~tenseg_sim.redundancy.limits.Limit` objects as the planar :class:`~tenseg_sim.redundancy.Step`
(a preset's ``[tasks]`` and ``[limits]`` tables, :meth:`SpatialStep.from_tables`, or a planar step's,
:meth:`SpatialStep.of`) and writes the same generic :class:`~tenseg_sim.redundancy.QP` from a
:class:`~tenseg_sim.redundancy.spatial_state.SpatialStepState`, so every registered solver and the
1e-9 safety check of :meth:`~tenseg_sim.redundancy.Solver.solve` apply unchanged:

- ``minimum_motion``, ``posture``, ``joint_target``: the planar cost blocks (the same kernel);
- ``end_effector``: three equality rows ``J_e dq = dp``, weighted ``relax_weight`` when relaxed;
- ``joint_working``: the planar box (every hinge is the planar segment's, with its working limit
  and the velocity-damper ``gain``); ``step_bound``: the planar box (``dq_max``, ``point_step``
  over the lever arm ``2b (n - s) + b + a``, a bound of every distance along the chain in 3D too);
  ``authority``: its box (the distal inertia of the planar chain, every triangle in the plane
  normal to the hinge axis, bounds the spatial one; with ``robot.gravity`` the weight's share of the
  restoring torque is not counted), not its stop rows (they need the planar mass matrix);
- ``obstacle_distance`` and ``obstacle_clearance``: both are the exact rows of every link triangle
  against every obstacle (:mod:`~tenseg_sim.redundancy.spatial_rows`; the planar joint-centre
  disks have no 3D counterpart: the exact distances replace them), with their ``margin``,
  ``recovery`` and ``gain``;
- ``self_distance``: the exact rows between triangles of non-adjacent links.

Any other task or limit (``singularity``, a user's own) is refused (:class:`~tenseg_sim.errors.ScenarioError`
naming it). Rows are left out by the planar activation rule (exact: never changes the solution)
and keep stable slots, ``t m + j`` per obstacle limit and ``t_i T + t_j`` for the self rows
(``T = 2n`` triangles), so DAQP's and OSQP's warm starts carry from one step to the next.

**The exact check** (:meth:`SpatialStep.solve`): the rows linearise the distances, so after
solving, the exact gaps at ``q + dq`` are computed again; every triangle-obstacle gap of each
obstacle limit and every self gap must stay at or above ``min(current gap, margin / 2)`` (a pair
may approach while it is more than half its margin clear, and never approach further below).
A short row has its right-hand side raised by 1.5 times its deficit and the step is solved again
(at most :data:`CORRECTIONS` times, with every row when the short one was left out by
activation); a step still short is halved up to :data:`HALVINGS` times, else not taken
(``dq = 0`` keeps every gap where it is). ``StepResult.detail`` says what the check did.

Documentation: *The step QP* (``docs/step-qp.md``), *The spatial manipulator* (``docs/spatial.md``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.errors import ScenarioError, SolverError
from tenseg_sim.redundancy.assembly import DEFAULT_LIMITS, DEFAULT_TASKS, Step
from tenseg_sim.redundancy.base import Solver, StepResult
from tenseg_sim.redundancy.limits import (
    AuthorityLimit,
    JointWorkingLimit,
    Limit,
    ObstacleClearance,
    ObstacleDistance,
    SelfDistance,
    StepBound,
)
from tenseg_sim.redundancy.qp import QP
from tenseg_sim.redundancy.spatial_assembly import OBSTACLE_LIMITS, Plan, assemble, plan
from tenseg_sim.redundancy.spatial_rows import exact_check
from tenseg_sim.redundancy.spatial_state import SpatialStepState
from tenseg_sim.redundancy.tasks import EndEffector, JointTarget, MinimumMotion, Posture, Task
from tenseg_sim.redundancy.tasks.base import missing_target

#: Tasks and limits a spatial step supports.
SPATIAL_TASKS: tuple[type[Task], ...] = (MinimumMotion, EndEffector, Posture, JointTarget)
SPATIAL_LIMITS: tuple[type[Limit], ...] = (JointWorkingLimit, StepBound, ObstacleDistance, ObstacleClearance,
                                           SelfDistance, AuthorityLimit)
#: Re-solves with raised rows before the step is halved instead.
CORRECTIONS = 4
#: Halvings of the step tried before it is dropped.
HALVINGS = 10


@dataclass(frozen=True)
class SpatialStep:
    """The tasks and limits of a spatial step (see the module docstring).

    Attributes:
        tasks: Cost and equality tasks (of :data:`SPATIAL_TASKS`).
        limits: Box and row limits (of :data:`SPATIAL_LIMITS`; box limits apply first).

    Raises:
        ScenarioError: A task or limit the spatial step does not support, or one named twice.
    """

    tasks: tuple[Task, ...] = DEFAULT_TASKS
    limits: tuple[Limit, ...] = DEFAULT_LIMITS

    def __post_init__(self) -> None:
        Step(self.tasks, self.limits)  # the planar checks (each name once)
        for kind, items, supported in (("tasks", self.tasks, SPATIAL_TASKS), ("limits", self.limits, SPATIAL_LIMITS)):
            for item in items:
                if type(item) not in supported:
                    names = ", ".join(cls.name for cls in supported)
                    raise ScenarioError(f"{kind}.{item.name}", f"not supported for spatial robots (supported: {names})")

    @classmethod
    def of(cls, step: Step) -> SpatialStep:
        """The spatial step of a planar step's tasks and limits (a controller's ``step``)."""
        return cls(step.tasks, step.limits)

    @classmethod
    def from_tables(cls, tasks: Any = None, limits: Any = None) -> SpatialStep:
        """The spatial step of a preset's ``[tasks]`` and ``[limits]`` tables (:meth:`Step.from_tables`)."""
        return cls.of(Step.from_tables(tasks, limits))

    def limit(self, name: str) -> Limit | None:
        """The limit called ``name``, or ``None``."""
        return next((limit for limit in self.limits if limit.name == name), None)

    @property
    def margin(self) -> float:
        """The obstacle margin the step keeps [m] (the largest of its obstacle limits'; 0 without one)."""
        return max((lim.margin for lim in self.limits if isinstance(lim, OBSTACLE_LIMITS)), default=0.0)

    def limit_of(self, slot: int, n: int, m: int) -> tuple[Limit, int]:
        """The limit that row ``slot`` belongs to, for ``n`` joints and ``m`` obstacles, and the row's key in it."""
        offsets = self.offsets(n, m)
        index = int(np.searchsorted(offsets, slot, side="right")) - 1
        return self.limits[index], int(slot - offsets[index])

    def describe(self, slot: int, n: int, m: int) -> tuple[str, str]:
        """What row ``slot`` keeps apart, for ``n`` joints and ``m`` obstacles: ``(what, which part)``."""
        limit, key = self.limit_of(slot, n, m)
        links = (np.arange(2 * n) + 1) // 2  # spatial_body.triangle_links
        if isinstance(limit, SelfDistance):
            return f"link_{links[key // (2 * n)]}", f"link_{links[key % (2 * n)]}"
        return f"obstacles[{key % m}]", f"link_{links[key // m]}"

    @property
    def point_step(self) -> float:
        """The largest displacement of a body point per step by one joint [m] (``inf`` without a step bound)."""
        limit = self.limit("step_bound")
        return limit.point_step if limit is not None else np.inf

    @functools.cached_property
    def _names(self) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
        return (tuple(t.name for t in self.tasks if not t.equality), tuple(t.name for t in self.tasks if t.equality),
                tuple(lim.name for lim in self.limits))

    @functools.cached_property
    def _plans(self) -> dict:
        return {}

    def _plan(self, n: int, m: int, a: float, b: float) -> Plan:
        """The compiled assembly's plan of this shape (made once)."""
        key = n, m, a, b
        if key not in self._plans:
            self._plans[key] = plan(self.tasks, self.limits, n, m, a, b)
        return self._plans[key]

    def offsets(self, n: int, m: int) -> NDArray:
        """Slot offset of each limit and the total slot count, for ``n`` joints and ``m`` obstacles."""
        return plan(self.tasks, self.limits, n, m, 1.0, 1.0).limit_offsets

    def build(self, state: SpatialStepState, activation: bool = True) -> QP:
        """The QP of one step at ``state`` (one compiled call, :mod:`~tenseg_sim.redundancy.spatial_assembly`).

        Args:
            state: Configuration, kinematics, triangles and targets.
            activation: Leave out rows that cannot become active (default); ``False`` keeps every row.

        Raises:
            SolverError: A joint-space task has no joint target in ``state``.
        """
        p = self._plan(state.n, state.m, state.a, state.b)
        if p.target and state.q_target is None:
            raise missing_target(next(t for t in self.tasks if isinstance(t, JointTarget)))
        n, k_eq, most = state.n, p.k_eq, p.most
        H, c, w = np.zeros((n, n)), np.zeros(n), np.empty(k_eq)
        rows, lower, upper = np.empty((k_eq + most, n)), np.empty(n + k_eq + most), np.empty(n + k_eq + most)
        slots, groups = np.empty(most, np.int64), np.empty(most, np.int64)
        target = state.q_target if state.q_target is not None else state.q[:0]
        k = assemble(p.codes, p.starts, p.params, p.offsets, state.q, target, state.dp, state.joints, state.axes,
                     state.ee_jacobian, state.triangles, state.links, state.centres, state.spread, state.bounds,
                     state.starts, state.ends, state.radii, state.b, state.working_limit, activation, H, c, w, rows,
                     lower, upper, slots, groups)
        end = k_eq + k
        return QP.stacked(H, c, rows[:end], lower[:n + end], upper[:n + end], w, slots[:k], groups[:k], self._names,
                          p.limit_offsets)

    def solve(self, solver: Solver, state: SpatialStepState, activation: bool = True) -> StepResult:
        """Build, solve and check one step exactly (see the module docstring).

        Raises:
            Unsupported: The solver cannot solve this kind of problem.
            SolverError: No admissible step exists, or the solver's step violates a row or bound.
        """
        problem = self.build(state, activation)
        result = solver.solve(problem)
        corrections = 0
        while corrections < CORRECTIONS:
            slots, short = self.deficits(state, result.dq)
            if not slots.size:
                return result._replace(detail=_joined(result.detail, corrections, 0))
            if not np.isin(slots, problem.slots).all():  # a row left out by activation: keep every row
                full = self.build(state, activation=False)
                problem = full.with_h(_carried(problem, full))
            h = problem.h.copy()
            h[np.searchsorted(problem.slots, slots)] += 1.5 * short + 1e-12
            problem = problem.with_h(h)
            corrections += 1
            try:
                result = solver.solve(problem)
            except SolverError:
                break
        for halving in range(HALVINGS + 1):
            step = 0.5**halving * result.dq if halving < HALVINGS else np.zeros_like(result.dq)
            if not self.deficits(state, step)[0].size:
                break
        error = float(np.linalg.norm(result.problem.A @ step - result.problem.b))
        return result._replace(dq=step, ee_error=error, detail=_joined(result.detail, corrections, halving))

    def deficits(self, state: SpatialStepState, dq: NDArray) -> tuple[NDArray, NDArray]:
        """``(slots, deficits)`` of the gaps the exact check finds short at ``q + dq`` [m].

        A gap is short below ``min(its value at q, margin / 2)``; its slot is its row's.

        Args:
            state: The state the step was built at.
            dq: The step [rad].
        """
        p = self._plan(state.n, state.m, state.a, state.b)
        return exact_check(p.checked, p.caps, p.checked_offsets, state.q + dq, state.a, state.b, state.triangles,
                           state.joints, state.links, state.centres, state.spread, state.bounds, state.starts,
                           state.ends, state.radii, dq)


def _carried(active: QP, full: QP) -> NDArray:
    """Right-hand sides of ``full`` with the raises already applied to the rows of ``active``."""
    h = full.h.copy()
    h[np.searchsorted(full.slots, active.slots)] = active.h
    return h


def _joined(detail: str, corrections: int, halvings: int) -> str:
    """The solver's detail with what the exact check did."""
    check = ""
    if corrections or halvings:
        check = f"exact check: {corrections} corrections, {halvings} halvings"
        if halvings == HALVINGS:
            check = f"exact check: {corrections} corrections, step not taken"
    return "; ".join(s for s in (detail, check) if s)
