"""The compiled assembly of the spatial step QP: every block of a spatial step in one call.

As the planar assembly (:mod:`tenseg_sim.redundancy.assembly`), each task and limit is a code and
its parameters (:func:`plan`, once per problem shape), and :func:`assemble` runs the blocks'
kernels in order -- the boxes, then the rows (:mod:`~tenseg_sim.redundancy.spatial_rows`), then
the cost tasks and the end-effector rows -- writing the stacked form of the
:class:`~tenseg_sim.redundancy.QP` directly, so that a step costs no Python per block.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.redundancy.assembly import box_bounds
from tenseg_sim.redundancy.limits import (
    AuthorityLimit,
    JointWorkingLimit,
    Limit,
    ObstacleClearance,
    ObstacleDistance,
    StepBound,
)
from tenseg_sim.redundancy.limits.joint_working import WORKING
from tenseg_sim.redundancy.limits.obstacle_distance import DISKS
from tenseg_sim.redundancy.limits.self_distance import SELF
from tenseg_sim.redundancy.limits.step_bound import BOX
from tenseg_sim.redundancy.qp import INF
from tenseg_sim.redundancy.spatial_rows import lever_sums, obstacle_rows, self_rows
from tenseg_sim.redundancy.tasks import Task
from tenseg_sim.redundancy.tasks.base import IDENTITY, STATE_TARGET, identity_kernel
from tenseg_sim.redundancy.tasks.end_effector import END_EFFECTOR

#: Limits whose rows are the triangle-obstacle rows (both: the exact distances replace the planar disks).
OBSTACLE_LIMITS = (ObstacleDistance, ObstacleClearance)


class Plan(NamedTuple):
    """The codes, parameters and slot offsets of one problem shape.

    Attributes:
        codes: Code of each block (tasks, then limits), shape (blocks,).
        starts: Start of each block's parameters in ``params`` and the end, shape (blocks + 1,).
        params: Every block's parameters, concatenated.
        offsets: Slot offset of each block and the total (0-sized for tasks and boxes), shape (blocks + 1,).
        limit_offsets: Slot offset of each limit and the total slot count, shape (limits + 1,).
        k_eq: Number of equality rows.
        most: The most rows the limits can write.
        target: Whether a cost task tracks the state's joint target.
        checked: Kind of each distance limit for the exact check: 0 obstacle rows, 1 self rows.
        caps: Half the margin of each, the gap below which the check looks [m].
        checked_offsets: The slot offset of each.
    """

    codes: NDArray
    starts: NDArray
    params: NDArray
    offsets: NDArray
    limit_offsets: NDArray
    k_eq: int
    most: int
    target: bool
    checked: NDArray
    caps: NDArray
    checked_offsets: NDArray


def _block(item: Task | Limit, n: int, m: int, a: float, b: float) -> tuple[int, NDArray, int, int]:
    """``(code, parameters, slots, most rows)`` of one task or limit."""
    if isinstance(item, Task):
        code, params = item.compiled(n)
        return code, np.asarray(params, dtype=float), 0, 0
    if isinstance(item, JointWorkingLimit):
        return WORKING, np.array([item.gain]), 0, 0
    if isinstance(item, StepBound):
        return BOX, item.bound(n, a, b), 0, 0
    if isinstance(item, AuthorityLimit):  # its box (the planar inertia bounds the spatial one); no stop rows
        return (*item.compiled(n, a, b), 0, 0)
    distance = np.array([item.margin, item.recovery, item.gain])
    if isinstance(item, OBSTACLE_LIMITS):
        return DISKS, distance, 2 * n * m, 2 * n * m
    return SELF, distance, (2 * n) ** 2, n * (2 * n - 1)


def plan(tasks: tuple[Task, ...], limits: tuple[Limit, ...], n: int, m: int, a: float, b: float) -> Plan:
    """The compiled assembly's plan of a step's blocks for ``n`` joints and ``m`` obstacles."""
    blocks = [_block(item, n, m, a, b) for item in (*tasks, *limits)]
    params = [p for _, p, _, _ in blocks]
    starts = np.concatenate(([0], np.cumsum([p.size for p in params]))).astype(np.int64)
    offsets = np.concatenate(([0], np.cumsum([s for _, _, s, _ in blocks]))).astype(np.int64)
    codes = np.array([code for code, _, _, _ in blocks], dtype=np.int64)
    target = any(code == IDENTITY and p[1] == STATE_TARGET for code, p, _, _ in blocks)
    rows = [(int(code == SELF), 0.5 * p[0], offset) for (code, p, _, _), offset in zip(blocks, offsets, strict=False)
            if code in (DISKS, SELF)]
    return Plan(codes, starts, np.concatenate(params), offsets, offsets[len(tasks):].copy(),
                3 * int(np.sum(codes == END_EFFECTOR)), sum(most for _, _, _, most in blocks), target,
                np.array([r[0] for r in rows], dtype=np.int64), np.array([r[1] for r in rows], dtype=float),
                np.array([r[2] for r in rows], dtype=np.int64))


@numba.njit(cache=True, nogil=True)
def assemble(codes, starts, params, offsets, q, q_target, dp, joints, axes, ee_jac, tris, links, centres, spread,
             bounds, obs_starts, obs_ends, radii, height, q_max, activation, H, c, w, rows, lower, upper, slots,
             groups):
    """Every block's kernel in order: boxes, then rows (returning their count), then tasks."""
    n, k_eq = q.size, w.size
    lb, ub = lower[:n], upper[:n]
    box_bounds(codes, starts, params, q, q_max, lb, ub)
    A, b, G, h = rows[:k_eq], lower[n:n + k_eq], rows[k_eq:], lower[n + k_eq:]
    box = np.maximum(-lb, ub)
    sums = lever_sums(box)
    k = 0
    for i in range(codes.size):
        p = params[starts[i]:starts[i + 1]]
        count = 0
        if codes[i] == DISKS:
            count = obstacle_rows(p, tris, joints, axes, links, bounds, obs_starts, obs_ends, radii, sums, height, box,
                                  activation, G[k:], h[k:], slots[k:], groups[k:])
        elif codes[i] == SELF:
            count = self_rows(p, tris, joints, axes, links, centres, spread, sums, height, box, activation, G[k:],
                              h[k:], slots[k:], groups[k:])
        slots[k:k + count] += offsets[i]
        k += count
    e = 0
    for i in range(codes.size):
        p = params[starts[i]:starts[i + 1]]
        if codes[i] == IDENTITY:
            identity_kernel(p, q, q_target, H, c)
        elif codes[i] == END_EFFECTOR:
            A[e:e + 3] = ee_jac
            b[e:e + 3] = dp
            w[e:e + 3] = p[0]
            e += 3
    upper[n:n + k_eq] = b
    upper[n + k_eq:n + k_eq + k] = INF
    return k
