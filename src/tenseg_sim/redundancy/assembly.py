"""Assembly of the step QP from tasks and limits: the configuration of a controller's step.

:class:`Step` holds the tasks and limits (Python objects, configuration only) and
:meth:`Step.build` turns a :class:`~tenseg_sim.redundancy.StepState` into a
:class:`~tenseg_sim.redundancy.QP`: the box limits tighten ``lb, ub``, then every row limit
writes its rows into one preallocated block (compiled kernels), then the cost tasks add their
blocks to ``H, c`` and the equality tasks stack their rows. The paper's step is the default:
minimum joint motion (eq. 9), the end-effector equality (eq. 10), the working limit, the step
bound and the disk rows (eqs. 12-14).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from tenseg_sim.errors import ScenarioError, UnknownNameError
from tenseg_sim.redundancy.limits import JointWorkingLimit, Limit, ObstacleDistance, StepBound, limit_class
from tenseg_sim.redundancy.qp import QP
from tenseg_sim.redundancy.state import StepState
from tenseg_sim.redundancy.tasks import EndEffector, MinimumMotion, Task, task_class
from tenseg_sim.validation import check_keys

#: The paper's step.
DEFAULT_TASKS: tuple[Task, ...] = (MinimumMotion(), EndEffector())
DEFAULT_LIMITS: tuple[Limit, ...] = (JointWorkingLimit(), StepBound(), ObstacleDistance())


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
        """
        n = state.n
        lb, ub = np.full(n, -np.inf), np.full(n, np.inf)
        for limit in self.limits:
            limit.bounds(state, lb, ub)
        sizes = [limit.size(state) for limit in self.limits]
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
        rows, rhs, weights, costs, equalities = [], [], [], [], []
        for task in self.tasks:
            if task.equality:
                J, e, w = task.equation(state)
                rows.append(J)
                rhs.append(e)
                weights.append(w)
                equalities.append(task.name)
            else:
                task.add(state, H, c)
                costs.append(task.name)
        A = np.vstack(rows) if rows else np.empty((0, n))
        b = np.concatenate(rhs) if rhs else np.empty(0)
        w = np.concatenate(weights) if weights else np.empty(0)
        return QP(H, c, A, b, w, G[:k], h[:k], slots[:k], groups[:k], lb, ub, tuple(costs), tuple(equalities),
                  tuple(limit.name for limit in self.limits), offsets)

    def limit(self, name: str) -> Limit | None:
        """The limit called ``name``, or ``None``."""
        return next((limit for limit in self.limits if limit.name == name), None)

    @property
    def margin(self) -> float:
        """The obstacle margin the step keeps [m] (0 without an obstacle limit)."""
        limit = self.limit("obstacle_distance")
        return limit.margin if limit is not None else 0.0

    @property
    def point_step(self) -> float:
        """The largest displacement of a body point per step [m] (``inf`` without a step bound)."""
        limit = self.limit("step_bound")
        return limit.point_step if limit is not None else np.inf

    @classmethod
    def from_tables(cls, tasks: Any = None, limits: Any = None) -> Step:
        """The step of a preset's ``[tasks]`` and ``[limits]`` tables.

        Each key of a table names a registered task (limit); its sub-table sets the parameters
        (``[tasks.posture] weight = 1e-3``), ``false`` removes a default one (``[limits]
        obstacle_distance = false``). Missing tables keep the defaults (the paper's step).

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
