"""The QP of one control step (paper eqs. 9-14, corrected) and its KKT check.

For joint angles ``q``, a desired end-effector displacement ``dp`` and
circular obstacles ``(c_j, r_j)``::

    minimise    |dq|^2                                    (9)
    subject to  J_e dq = dp                               (10)
                e_ij^T J_i dq >= d0_j - d_ij(q)           (12-14)
                lb <= dq <= ub                            (limits)

for every joint centre ``i`` and the end effector, every obstacle ``j``, with
``d_ij = |p_i - c_j|``, ``e_ij = (p_i - c_j) / d_ij`` and
``d0_j = r_j + sqrt(a^2 + b^2) + margin``. The disks of radius
``sqrt(a^2+b^2)`` about the joint centres cover the whole body (each triangle
and spring, :mod:`tenseg_sim.geometry`), so a clear disk means a clear body.

**Correction of eq. (14).** The paper writes ``e^T J_i dq - d0_j >= 0``,
which omits the current distance: linearising ``d_ij(q + dq) >= d0_j`` gives
``d_ij + e^T J_i dq >= d0_j``.

**Rows violated at the current pose.** The disks are conservative, so a pose
whose body clears an obstacle can have ``d_ij < d0_j`` (start poses do). Such
a row asks for at most ``recovery`` metres of push-out per step,
``e^T J_i dq >= min(d0_j - d_ij, recovery)``. When such push-outs conflict
(no admissible step), the solvers retry with ``recovery = 0``, which only
forbids further approach; then ``dq = 0`` satisfies every row, so a step
always exists.

**Exactness.** The rows are linear in ``dq``; :func:`point_gaps` gives the
exact ``d_ij - d0_j`` at any pose, so that a caller can check the pose a step
leads to (:mod:`tenseg_sim.reference` does, and corrects the step).

**Limits.** The step bound of joint ``s`` is ``dq_max_s = min(dq_max, point_step / R_s)``,
with ``R_s = 2b (n - s) + b + a`` the longest distance from joint ``s`` to a body point it
moves: no single joint's step moves any body point by more than ``point_step``, so heavy
proximal joints (long lever arms) move slowly and the light distal ones carry fast motions.
``lb = max(-dq_max_s, -q_max - q)``, ``ub = min(dq_max_s, q_max - q)``,
each clipped so that 0 stays inside (a joint pushed past the working limit by
the physics may only come back).

**Row activation.** Since ``|e^T J_i dq| <= sum_s |e^T J_i|_s dq_max_s`` inside the
box, a row with ``d_ij - d0_j`` above that bound cannot be active for any
admissible ``dq`` and is left out; this never changes the solution. Rows of
the fixed joint 1 (zero Jacobian) are left out too: ``dq`` cannot change them.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim import kinematics
from tenseg_sim.settings import StepSettings


class StepProblem(NamedTuple):
    """One redundancy-resolution QP: ``min |dq|^2, J_e dq = dp, G dq >= h, lb <= dq <= ub``.

    Attributes:
        q: Current joint angles, shape (n,) [rad].
        dp: Desired end-effector displacement, shape (2,) [m].
        ee_jacobian: ``J_e``, shape (2, n) [m/rad].
        G: Safety rows ``e_ij^T J_i``, shape (k, n) [m/rad].
        h: Right-hand sides, shape (k,) [m].
        keys: Row identities ``i * m + j`` (point i = 0..n, n the end
            effector; obstacle j), shape (k,); used to warm-start.
        distance: ``d_ij - d0_j`` of each row at ``q``, shape (k,) [m].
        lb: Lower bounds of ``dq``, shape (n,) [rad].
        ub: Upper bounds of ``dq``, shape (n,) [rad].
        ee: End-effector position at ``q``, shape (2,) [m].
        relax_weight: ``W`` of the relaxed problem [1/m^2].
        obstacles: Number of obstacles ``m`` (rows possible: ``n * m``).
    """

    q: NDArray
    dp: NDArray
    ee_jacobian: NDArray
    G: NDArray
    h: NDArray
    keys: NDArray
    distance: NDArray
    lb: NDArray
    ub: NDArray
    ee: NDArray
    relax_weight: float
    obstacles: int

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q.size

    def without_recovery(self) -> StepProblem:
        """The same step asking rows violated at ``q`` for no push-out (``h <= 0``): ``dq = 0`` is feasible."""
        return self._replace(h=np.minimum(self.h, 0.0))


@numba.njit(cache=True, nogil=True)
def _rows(q, b, centers, d0, bound, q_max, recovery, activation):
    n, m = q.size, centers.shape[0]
    joints, ee, jac, ee_jac = kinematics.kernel(q, b)
    G = np.empty(((n + 1) * m, n))
    h = np.empty((n + 1) * m)
    keys = np.empty((n + 1) * m, dtype=np.int64)
    dist = np.empty((n + 1) * m)
    k = 0
    for i in range(1, n + 1):  # joint 1 (i = 0) cannot move
        px, py = (ee[0], ee[1]) if i == n else (joints[i, 0], joints[i, 1])
        for j in range(m):
            ex, ey = px - centers[j, 0], py - centers[j, 1]
            d = np.sqrt(ex * ex + ey * ey)
            ex, ey = ex / d, ey / d
            reach = 0.0  # largest change of the row's linear term inside the step box
            if i == n:
                for s in range(n):
                    G[k, s] = ex * ee_jac[0, s] + ey * ee_jac[1, s]
                    reach += abs(G[k, s]) * bound[s]
            else:  # joint i moves with q_0 .. q_{i-1} only
                for s in range(i):
                    G[k, s] = ex * jac[i, 0, s] + ey * jac[i, 1, s]
                    reach += abs(G[k, s]) * bound[s]
                G[k, i:] = 0.0
            gap = d - d0[j]
            if activation and gap > reach or reach == 0.0:
                continue  # cannot become active within the step box
            h[k] = min(-gap, recovery)
            keys[k] = i * m + j
            dist[k] = gap
            k += 1
    lb = np.empty(n)
    ub = np.empty(n)
    for s in range(n):
        lb[s] = min(max(-bound[s], -q_max - q[s]), 0.0)
        ub[s] = max(min(bound[s], q_max - q[s]), 0.0)
    return ee, ee_jac, G[:k], h[:k], keys[:k], dist[:k], lb, ub


def step_bounds(n: int, a: float, b: float, settings: StepSettings) -> NDArray:
    """Per-joint step bounds ``min(dq_max, point_step / R_s)`` [rad] (see the module docstring)."""
    lever = 2.0 * b * (n - 1 - np.arange(n)) + b + a
    return np.minimum(settings.dq_max, settings.point_step / lever)


def build(
    q: NDArray,
    dp: NDArray,
    a: float,
    b: float,
    body_radius: float,
    centers: NDArray,
    radii: NDArray,
    q_max: float,
    settings: StepSettings,
    activation: bool = True,
) -> StepProblem:
    """Assemble the step QP at ``q`` (FK, Jacobians, rows, limits in one compiled call).

    Args:
        q: Current joint angles, shape (n,) [rad].
        dp: Desired end-effector displacement, shape (2,) [m].
        a: Triangle half base width [m].
        b: Triangle height [m].
        body_radius: ``sqrt(a^2 + b^2)`` [m].
        centers: Obstacle centres, shape (m, 2) [m].
        radii: Obstacle radii, shape (m,) [m].
        q_max: Joint working limit [rad].
        settings: Margin, step bounds, recovery, relaxation weight.
        activation: Leave out rows that cannot become active (see module
            docstring); ``False`` keeps every row (for tests).

    Returns:
        The :class:`StepProblem`.
    """
    q = np.ascontiguousarray(q, dtype=float)
    centers = np.ascontiguousarray(centers, dtype=float).reshape(-1, 2)
    d0 = np.asarray(radii, dtype=float) + (body_radius + settings.margin)
    bound = step_bounds(q.size, a, b, settings)
    ee, ee_jac, G, h, keys, dist, lb, ub = _rows(q, b, centers, d0, bound, q_max, settings.recovery, activation)
    return StepProblem(q, np.asarray(dp, dtype=float), ee_jac, G, h, keys, dist, lb, ub, ee, settings.relax_weight,
                       centers.shape[0])


@numba.njit(cache=True, nogil=True)
def _gaps(q, b, centers, d0):
    joints, ee, _, _ = kinematics.kernel(q, b)
    n, m = q.size, centers.shape[0]
    out = np.empty((n, m))
    for i in range(1, n + 1):
        px, py = (ee[0], ee[1]) if i == n else (joints[i, 0], joints[i, 1])
        for j in range(m):
            out[i - 1, j] = np.hypot(px - centers[j, 0], py - centers[j, 1]) - d0[j]
    return out


def point_gaps(q: NDArray, b: float, centers: NDArray, d0: NDArray) -> NDArray:
    """Exact ``d_ij - d0_j`` of every row at ``q``, whether or not the row is active.

    Args:
        q: Joint angles, shape (n,) [rad].
        b: Triangle height [m].
        centers: Obstacle centres, shape (m, 2) [m].
        d0: Safety distances ``r_j + sqrt(a^2+b^2) + margin``, shape (m,) [m].

    Returns:
        Shape (n, m): row ``i - 1`` for point ``i`` (joints 2..n, then the end
        effector), so that row key ``i * m + j`` is flat index ``key - m`` [m].
    """
    return _gaps(np.ascontiguousarray(q, dtype=float), float(b), np.ascontiguousarray(centers, dtype=float).reshape(-1, 2),
                 np.ascontiguousarray(d0, dtype=float))


def kkt_residuals(problem: StepProblem, dq: NDArray) -> dict[str, float]:
    """KKT residuals of ``dq`` for the exact (equality) problem.

    Multipliers come from non-negative least squares on the stationarity
    condition ``2 dq = J_e^T lam + A_act^T nu`` over the active rows
    (``nu >= 0``), so a zero ``stationarity`` certifies optimality.

    Returns:
        ``primal_eq`` (|J_e dq - dp|), ``primal_ineq`` (largest row or bound
        violation), ``stationarity`` (norm of the residual), all [m] or [rad].
    """
    from scipy.optimize import nnls

    p = problem
    tol = 1e-9
    rows = [p.G[p.G @ dq - p.h <= tol]] if p.G.size else []
    eye = np.eye(p.n)
    rows += [eye[dq - p.lb <= tol], -eye[p.ub - dq <= tol]]
    act = np.vstack(rows) if rows else np.empty((0, p.n))
    # lam is free: split it as lam+ - lam- to use NNLS
    basis = np.vstack((p.ee_jacobian, -p.ee_jacobian, act)).T
    _, resid = nnls(basis, 2 * dq)
    viol = [np.max(p.h - p.G @ dq, initial=0.0), np.max(p.lb - dq, initial=0.0), np.max(dq - p.ub, initial=0.0)]
    return {"primal_eq": float(np.linalg.norm(p.ee_jacobian @ dq - p.dp)), "primal_ineq": float(max(viol)),
            "stationarity": float(resid)}
