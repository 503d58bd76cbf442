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
    JointWorkingLimit,
    Limit,
    ObstacleClearance,
    ObstacleDistance,
    SelfDistance,
    StepBound,
)
from tenseg_sim.redundancy.limits.joint_working import working_kernel
from tenseg_sim.redundancy.limits.step_bound import box_kernel
from tenseg_sim.redundancy.qp import INF, QP
from tenseg_sim.redundancy.spatial_rows import near, obstacle_rows, reach_prefix, self_rows, short_gaps
from tenseg_sim.redundancy.spatial_state import SpatialStepState
from tenseg_sim.redundancy.tasks import EndEffector, JointTarget, MinimumMotion, Posture, Task
from tenseg_sim.redundancy.tasks.base import STATE_TARGET, identity_kernel, missing_target
from tenseg_sim.robot import spatial_body

#: Tasks and limits a spatial step supports.
SPATIAL_TASKS: tuple[type[Task], ...] = (MinimumMotion, EndEffector, Posture, JointTarget)
SPATIAL_LIMITS: tuple[type[Limit], ...] = (JointWorkingLimit, StepBound, ObstacleDistance, ObstacleClearance,
                                           SelfDistance)
#: Re-solves with raised rows before the step is halved instead.
CORRECTIONS = 4
#: Halvings of the step tried before it is dropped.
HALVINGS = 10
_OBSTACLES = (ObstacleDistance, ObstacleClearance)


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
        return max((lim.margin for lim in self.limits if isinstance(lim, _OBSTACLES)), default=0.0)

    @property
    def point_step(self) -> float:
        """The largest displacement of a body point per step by one joint [m] (``inf`` without a step bound)."""
        limit = self.limit("step_bound")
        return limit.point_step if limit is not None else np.inf

    @functools.cached_property
    def _names(self) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
        return (tuple(t.name for t in self.tasks if not t.equality), tuple(t.name for t in self.tasks if t.equality),
                tuple(lim.name for lim in self.limits))

    def offsets(self, n: int, m: int) -> NDArray:
        """Slot offset of each limit and the total slot count, for ``n`` joints and ``m`` obstacles."""
        sizes = [2 * n * m if isinstance(lim, _OBSTACLES) else (2 * n) ** 2 if isinstance(lim, SelfDistance) else 0
                 for lim in self.limits]
        return np.concatenate(([0], np.cumsum(sizes))).astype(np.int64)

    def build(self, state: SpatialStepState, activation: bool = True) -> QP:
        """The QP of one step at ``state``.

        Args:
            state: Configuration, kinematics, distances and targets.
            activation: Leave out rows that cannot become active (default); ``False`` keeps every row.

        Raises:
            SolverError: A joint-space task has no joint target in ``state``.
        """
        lb, ub = self._box(state)
        H, c = self._costs(state)
        A, b, w = self._equalities(state)
        G, h, slots, groups = self._rows(state, lb, ub, activation)
        return QP.stacked(H, c, np.vstack((A, G)), np.concatenate((lb, b, h)),
                          np.concatenate((ub, b, np.full(h.size, INF))), w, slots, groups, self._names,
                          self.offsets(state.n, state.m))

    def _box(self, state: SpatialStepState) -> tuple[NDArray, NDArray]:
        lb, ub = np.full(state.n, -INF), np.full(state.n, INF)
        for limit in self.limits:
            if isinstance(limit, JointWorkingLimit):
                working_kernel(state.q, state.working_limit, limit.gain, lb, ub)
            elif isinstance(limit, StepBound):
                box_kernel(_step_bound(limit, state.n, state.a, state.b), lb, ub)
        return lb, ub

    def _costs(self, state: SpatialStepState) -> tuple[NDArray, NDArray]:
        H, c = np.zeros((state.n, state.n)), np.zeros(state.n)
        target = state.q_target if state.q_target is not None else state.q[:0]
        for task in self.tasks:
            if not task.equality:
                params = task.compiled(state.n)[1]
                if params[1] == STATE_TARGET and state.q_target is None:
                    raise missing_target(task)
                identity_kernel(params, state.q, target, H, c)
        return H, c

    def _equalities(self, state: SpatialStepState) -> tuple[NDArray, NDArray, NDArray]:
        tasks = [t for t in self.tasks if t.equality]
        A = np.vstack([state.ee_jacobian for _ in tasks]) if tasks else np.empty((0, state.n))
        b = np.concatenate([state.dp for _ in tasks]) if tasks else np.empty(0)
        return A, b, np.concatenate([np.full(3, t.relax_weight) for t in tasks]) if tasks else np.empty(0)

    def _rows(self, state: SpatialStepState, lb: NDArray, ub: NDArray, activation: bool):
        """Every row limit's rows in slot order."""
        n, m, offsets = state.n, state.m, self.offsets(state.n, state.m)
        box = np.maximum(-lb, ub)
        prefix = reach_prefix(state.joints, state.links, state.centres, state.spread, box)
        total = _most(self.limits, n, m)
        G, h = np.empty((total, n)), np.empty(total)
        slots, groups = np.empty(total, np.int64), np.empty(total, np.int64)
        k = 0
        for limit, offset in zip(self.limits, offsets, strict=False):
            if isinstance(limit, _OBSTACLES):
                count = obstacle_rows(_params(limit), state.triangles, state.joints, state.axes, state.links,
                                      state.bounds, state.starts, state.ends, state.radii, prefix, box, activation,
                                      G[k:], h[k:], slots[k:], groups[k:])
            elif isinstance(limit, SelfDistance):
                count = self_rows(_params(limit), state.triangles, state.joints, state.axes, state.links,
                                  state.centres, state.spread, prefix, box, activation, G[k:], h[k:], slots[k:],
                                  groups[k:])
            else:
                continue
            slots[k:k + count] += offset
            k += count
        return G[:k], h[:k], slots[:k], groups[:k]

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
        moved = reach_prefix(state.joints, state.links, state.centres, state.spread, np.abs(dq))
        tris, slots, short = None, [np.empty(0, np.int64)], [np.empty(0)]
        for limit, offset in zip(self.limits, self.offsets(state.n, state.m), strict=False):
            if not isinstance(limit, (*_OBSTACLES, SelfDistance)):
                continue
            pairs, cap = isinstance(limit, SelfDistance), 0.5 * limit.margin
            candidates = near(state.bounds, state.centres, state.spread, state.links, moved, cap, pairs)
            if candidates.size:
                tris = spatial_body.triangles(state.q + dq, state.a, state.b) if tris is None else tris
                width = state.links.size if pairs else state.m
                keys, deficit = short_gaps(state.triangles, tris, state.starts, state.ends, state.radii, candidates,
                                           width, cap, pairs)
                slots.append(offset + keys)
                short.append(deficit)
        return np.concatenate(slots), np.concatenate(short)


def _params(limit: Limit) -> NDArray:
    """``[margin, recovery, gain]`` of a distance limit."""
    return np.array([limit.margin, limit.recovery, limit.gain])


@functools.lru_cache(maxsize=64)
def _step_bound(limit: StepBound, n: int, a: float, b: float) -> NDArray:
    """The step bound of each joint [rad] (its lever arms bound every 3D distance along the chain too)."""
    return limit.bound(n, a, b)


def _most(limits: tuple[Limit, ...], n: int, m: int) -> int:
    """The most rows the limits can write in one step (self rows: one per pair of triangles)."""
    return sum(2 * n * m if isinstance(lim, _OBSTACLES) else n * (2 * n - 1) if isinstance(lim, SelfDistance) else 0
               for lim in limits)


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
