"""Assembly of the step QP from tasks and limits: the configuration of a controller's step.

:class:`Step` holds the tasks and limits (Python objects, configuration only) and
:meth:`Step.build` turns a :class:`~tenseg_sim.redundancy.StepState` into a
:class:`~tenseg_sim.redundancy.QP`: the box limits tighten ``lb, ub``, then every row limit
writes its rows into one preallocated block, then the cost tasks add their blocks to ``H, c``
and the equality tasks stack their rows. The default is the paper's step -- minimum joint motion
(eq. 9), the end-effector equality (eq. 10), the working limit, the step bound and the disk rows
(eqs. 12-14) -- with the self-distance rows added (the paper ignores self-collision).

**Compiled assembly.** Each built-in task and limit names its kernel and parameters
(``compiled()``); when every block of a step does, the whole QP is written by one compiled call
(:func:`_assemble`) that runs the blocks' kernels in order, so composing blocks costs no Python
per step. A block written in Python alone (``compiled()`` returns ``None``) is assembled through
its methods instead, with the same result (``test_compiled_and_python_assembly_agree``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.validation import check_keys
from tenseg_sim.errors import ScenarioError, UnknownNameError
from tenseg_sim.redundancy.limits import (
    JointWorkingLimit,
    Limit,
    ObstacleDistance,
    SelfDistance,
    StepBound,
    limit_class,
)
from tenseg_sim.redundancy.limits.authority import AUTHORITY, authority_kernel, stop_rows
from tenseg_sim.redundancy.limits.joint_working import WORKING, working_kernel
from tenseg_sim.redundancy.limits.obstacle_clearance import LINKS, clearance_rows
from tenseg_sim.redundancy.limits.obstacle_distance import DISKS, disk_rows
from tenseg_sim.redundancy.limits.self_distance import SELF, self_rows
from tenseg_sim.redundancy.limits.step_bound import BOX, box_kernel
from tenseg_sim.redundancy.qp import INF, QP
from tenseg_sim.redundancy.state import StepState
from tenseg_sim.redundancy.tasks import EndEffector, MinimumMotion, Task, task_class
from tenseg_sim.redundancy.tasks.base import IDENTITY, STATE_TARGET, identity_kernel, missing_target
from tenseg_sim.redundancy.tasks.end_effector import END_EFFECTOR
from tenseg_sim.redundancy.tasks.singularity import SINGULARITY, escape_kernel

#: The paper's step: minimum motion (eq. 9), the end effector (eq. 10), the box, the disk rows (eqs. 12-14).
DEFAULT_TASKS: tuple[Task, ...] = (MinimumMotion(), EndEffector())
PAPER_LIMITS: tuple[Limit, ...] = (JointWorkingLimit(), StepBound(), ObstacleDistance())
#: The default step adds the self-distance rows the paper leaves out (the body is one object).
DEFAULT_LIMITS: tuple[Limit, ...] = (*PAPER_LIMITS, SelfDistance())


@dataclass(frozen=True)
class Step:
    """The tasks and limits of a controller's step.

    Attributes:
        tasks: Cost and equality tasks.
        limits: Box and row limits (box limits apply first, whatever the order).
    """

    tasks: tuple[Task, ...] = DEFAULT_TASKS
    limits: tuple[Limit, ...] = DEFAULT_LIMITS

    def __post_init__(self) -> None:
        for kind, items in (("tasks", self.tasks), ("limits", self.limits)):
            names = [item.name for item in items]
            if len(set(names)) != len(names):
                raise ScenarioError(kind, f"each may appear once, got {names}")

    def build(self, state: StepState, activation: bool = True) -> QP:
        """The QP of one step at ``state``.

        Args:
            state: Configuration, kinematics, scene and targets.
            activation: Let row limits leave out rows that cannot become active (default);
                ``False`` keeps every row.

        Raises:
            SolverError: A joint-space task has no joint target in ``state``.
        """
        plan = self._plan(state.n, state.centers.shape[0], state.robot.a, state.robot.b)
        if plan is None:
            return self.build_in_python(state, activation)
        codes, starts, params, offsets, k_eq, needs_target = plan
        if needs_target is not None and state.q_target is None:
            raise missing_target(needs_target)
        n, total = state.n, int(offsets[-1])
        H, c, w = np.zeros((n, n)), np.zeros(n), np.empty(k_eq)
        rows, lower, upper = np.empty((k_eq + total, n)), np.empty(n + k_eq + total), np.empty(n + k_eq + total)
        slots, groups = np.empty(total, np.int64), np.empty(total, np.int64)
        target = state.q_target if state.q_target is not None else state.q[:0]
        r = state.robot
        k = _assemble(codes, starts, params, offsets, state.q, target, state.dp, state.joints, state.ee,
                      state.joint_jacobians, state.ee_jacobian, r.a, r.b, r.working_limit, r.body_radius, state.centers,
                      state.radii, activation, H, c, w, rows, lower, upper, slots, groups)
        end = k_eq + k
        return QP.stacked(H, c, rows[:end], lower[:n + end], upper[:n + end], w, slots[:k], groups[:k], self._names,
                          offsets[self._limit_index])

    @functools.cached_property
    def _names(self) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
        return (tuple(t.name for t in self.tasks if not t.equality), tuple(t.name for t in self.tasks if t.equality),
                tuple(lim.name for lim in self.limits))

    @functools.cached_property
    def _limit_index(self) -> NDArray:
        """Positions of the limits' offsets (and the total) among the blocks' offsets."""
        return np.concatenate((len(self.tasks) + np.arange(len(self.limits)), [len(self.tasks) + len(self.limits)]))

    @functools.cached_property
    def _plans(self) -> dict:
        return {}

    def _plan(self, n: int, m: int, a: float, b: float):
        """Codes, parameters and row offsets of the compiled assembly for this shape, or ``None``."""
        key = n, m, a, b
        if key not in self._plans:
            self._plans[key] = self._make_plan(n, m, a, b)
        return self._plans[key]

    def _make_plan(self, n: int, m: int, a: float, b: float):
        blocks = [t.compiled(n) for t in self.tasks] + [lim.compiled(n, a, b) for lim in self.limits]
        if any(block is None for block in blocks):
            return None
        codes = np.array([code for code, _ in blocks], dtype=np.int64)
        params = [np.asarray(p, dtype=float) for _, p in blocks]
        starts = np.concatenate(([0], np.cumsum([p.size for p in params]))).astype(np.int64)
        sizes = [0] * len(self.tasks) + [limit.size(n, m) for limit in self.limits]
        offsets = np.concatenate(([0], np.cumsum(sizes))).astype(np.int64)
        k_eq = 2 * int(np.sum(codes == END_EFFECTOR))
        needs_target = next((t for t, (code, p) in zip(self.tasks, blocks, strict=False)
                             if code == IDENTITY and p[1] == STATE_TARGET), None)
        return codes, starts, np.concatenate(params), offsets, k_eq, needs_target

    def build_in_python(self, state: StepState, activation: bool = True) -> QP:
        """:meth:`build` through the blocks' Python methods (any block, compiled or not)."""
        n = state.n
        lb, ub = np.full(n, -INF), np.full(n, INF)
        for limit in self.limits:
            limit.bounds(state, lb, ub)
        sizes = [limit.size(n, state.centers.shape[0]) for limit in self.limits]
        offsets = np.concatenate(([0], np.cumsum(sizes))).astype(np.int64)
        total = int(offsets[-1])
        G, h = np.empty((total, n)), np.empty(total)
        slots, groups = np.empty(total, np.int64), np.empty(total, np.int64)
        k = 0
        for limit, offset, size in zip(self.limits, offsets, sizes, strict=False):
            if size:
                count = limit.rows(state, lb, ub, G[k:], h[k:], slots[k:], groups[k:], activation)
                slots[k:k + count] += offset
                k += count
        H, c = np.zeros((n, n)), np.zeros(n)
        rows, rhs, weights = [], [], []
        for task in self.tasks:
            if task.equality:
                J, e, w = task.equation(state)
                rows.append(J)
                rhs.append(e)
                weights.append(w)
            else:
                task.add(state, H, c)
        A = np.vstack(rows) if rows else np.empty((0, n))
        b = np.concatenate(rhs) if rhs else np.empty(0)
        w = np.concatenate(weights) if weights else np.empty(0)
        return QP.stacked(H, c, np.vstack((A, G[:k])), np.concatenate((lb, b, h[:k])),
                          np.concatenate((ub, b, np.full(k, INF))), w, slots[:k], groups[:k], self._names, offsets)

    def damped(self, factor: float) -> Step:
        """The step with every velocity damper (a limit's ``gain`` below 1) scaled by ``factor``; hard ones stay."""
        return replace(self, limits=tuple(replace(lim, gain=factor * lim.gain) if getattr(lim, "gain", 1.0) < 1.0
                                          else lim for lim in self.limits))

    def limit(self, name: str) -> Limit | None:
        """The limit called ``name``, or ``None``."""
        return self._by_name.get(name)

    @functools.cached_property
    def _by_name(self) -> dict[str, Limit]:
        return {limit.name: limit for limit in self.limits}

    @functools.cached_property
    def margin(self) -> float:
        """The obstacle margin the step keeps [m] (of the disk rows, else of the exact rows; 0 without either)."""
        limit = self.limit("obstacle_distance") or self.limit("obstacle_clearance")
        return limit.margin if limit is not None else 0.0

    @functools.cached_property
    def point_step(self) -> float:
        """The largest displacement of a body point per step [m] (``inf`` without a step bound)."""
        limit = self.limit("step_bound")
        return limit.point_step if limit is not None else np.inf

    @classmethod
    def from_tables(cls, tasks: Any = None, limits: Any = None) -> Step:
        """The step of a preset's ``[tasks]`` and ``[limits]`` tables.

        Each key of a table names a registered task (limit); its sub-table sets the parameters
        (``[tasks.posture] weight = 1e-3``), ``false`` removes a default one (``[limits]
        obstacle_distance = false``). Missing tables keep the defaults (the paper's step and the
        self-distance rows).

        Raises:
            ScenarioError: An unknown name or key, or a bad value.
        """
        return cls(_items(tasks, DEFAULT_TASKS, task_class, "tasks"),
                   _items(limits, DEFAULT_LIMITS, limit_class, "limits"))

    @classmethod
    def from_dict(cls, data: dict[str, dict[str, Any]]) -> Step:
        """The step of :meth:`to_dict`'s form: exactly the tasks and limits listed, no defaults."""
        return cls(_items(data.get("tasks", {}), (), task_class, "tasks"),
                   _items(data.get("limits", {}), (), limit_class, "limits"))

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """``{"tasks": {name: params}, "limits": {name: params}}`` (recorded in ``metrics.json``)."""
        return {"tasks": {t.name: t.to_dict() for t in self.tasks},
                "limits": {lim.name: lim.to_dict() for lim in self.limits}}


@numba.njit(cache=True, nogil=True)
def box_bounds(codes, starts, params, q, q_max, lb, ub):
    """The box blocks' kernels in order (working limit, plain boxes, authority) into ``lb``, ``ub``, reset first."""
    lb[:] = -INF
    ub[:] = INF
    for i in range(codes.size):
        p = params[starts[i]:starts[i + 1]]
        if codes[i] == WORKING:
            working_kernel(q, q_max, p[0], lb, ub)
        elif codes[i] == BOX:
            box_kernel(p, lb, ub)
        elif codes[i] == AUTHORITY:
            authority_kernel(p, q, lb, ub)


@numba.njit(cache=True, nogil=True)
def _assemble(codes, starts, params, offsets, q, q_target, dp, joints, ee, jac, ee_jac, half_width, height, q_max,
              body_radius, centers, radii, activation, H, c, w, rows, lower, upper, slots, groups):
    """Every block's kernel in order: boxes, then rows (returning their count), then tasks."""
    n, k_eq = q.size, w.size
    lb, ub = lower[:n], upper[:n]
    box_bounds(codes, starts, params, q, q_max, lb, ub)
    A, b, G, h = rows[:k_eq], lower[n:n + k_eq], rows[k_eq:], lower[n + k_eq:]
    k = 0
    for i in range(codes.size):
        p = params[starts[i]:starts[i + 1]]
        count = 0
        if codes[i] == DISKS:
            count = disk_rows(p, joints, ee, jac, ee_jac, centers, radii, body_radius, lb, ub, activation, G[k:],
                              h[k:], slots[k:], groups[k:])
        elif codes[i] == SELF:
            count = self_rows(p, q, joints, half_width, height, lb, ub, activation, G[k:], h[k:], slots[k:],
                              groups[k:])
        elif codes[i] == LINKS:
            count = clearance_rows(p, q, joints, half_width, height, centers, radii, lb, ub, activation, G[k:], h[k:],
                                   slots[k:], groups[k:])
        elif codes[i] == AUTHORITY:
            count = stop_rows(p, q, joints, ee, half_width, height, lb, ub, activation, G[k:], h[k:], slots[k:],
                              groups[k:])
        slots[k:k + count] += offsets[i]
        k += count
    e = 0
    for i in range(codes.size):
        p = params[starts[i]:starts[i + 1]]
        if codes[i] == IDENTITY:
            identity_kernel(p, q, q_target, H, c)
        elif codes[i] == SINGULARITY:
            escape_kernel(p, ee_jac, dp, c)
        elif codes[i] == END_EFFECTOR:
            A[e:e + 2] = ee_jac
            b[e:e + 2] = dp
            w[e:e + 2] = p[0]
            e += 2
    upper[n:n + k_eq] = b
    upper[n + k_eq:n + k_eq + k] = INF
    return k


def _items(table: Any, defaults: tuple, lookup: Callable[[str], type], kind: str) -> tuple:
    """The defaults with the table's changes: parameters set, items added, ``false`` ones removed."""
    if table is None:
        return defaults
    if not isinstance(table, dict):
        raise ScenarioError(kind, f"must be a table, got {table!r}")
    chosen = {item.name: item for item in defaults}
    for name, params in table.items():
        try:
            item_cls = lookup(name)
        except UnknownNameError as exc:
            raise ScenarioError(f"{kind}.{name}", str(exc)) from None
        if params is False:
            chosen.pop(name, None)
            continue
        if not isinstance(params, dict):
            raise ScenarioError(f"{kind}.{name}", f"must be a table of parameters or false, got {params!r}")
        check_keys(params, {f.name for f in fields(item_cls)}, set(), f"{kind}.{name}")
        chosen[name] = item_cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in params.items()})
    return tuple(chosen.values())
