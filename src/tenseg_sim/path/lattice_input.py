"""Input of the 3D lattice planner (:mod:`tenseg_sim.path.lattice`): points and obstacle arrays, validated.

Each check raises a :class:`~tenseg_sim.errors.PlanningError` naming the input and what it must be.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tenseg_sim.errors import PlanningError


def vector(name: str, value: ArrayLike) -> NDArray:
    """``value`` as 3 finite coordinates [m]."""
    p = np.asarray(value, dtype=float)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise PlanningError(f"{name}: must be 3 finite coordinates [m], got {np.asarray(value).tolist()!r}")
    return p


def positive(name: str, value: float) -> float:
    """``value`` as a finite number > 0 [m]."""
    if isinstance(value, bool) or not (isinstance(value, numbers.Real) and math.isfinite(value) and value > 0):
        raise PlanningError(f"{name}: must be a finite number > 0 [m], got {value!r}")
    return float(value)


def obstacle_arrays(starts, ends, radii, base_center, base_radius):
    """Obstacles and base as axis starts, ends (m, 3), radii (m,) and labels; validated."""
    a, b = (np.asarray(x, dtype=float) for x in (starts, ends))
    r = np.asarray(radii, dtype=float)
    if a.size == b.size == r.size == 0:  # no obstacles, however spelled ([], (0, 3))
        a, b, r = np.empty((0, 3)), np.empty((0, 3)), np.empty(0)
    if a.ndim != 2 or a.shape[1:] != (3,) or b.shape != a.shape or r.shape != a.shape[:1]:
        raise PlanningError(f"obstacles: starts and ends must be (m, 3) and radii (m,), got {a.shape}, {b.shape}, "
                            f"{r.shape}")
    bad = ~(np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1) & np.isfinite(r) & (r >= 0))
    if bad.any():
        k = int(np.argmax(bad))
        raise PlanningError(f"obstacles[{k}]: start, end must be finite and radius finite >= 0 [m], got "
                            f"{a[k].tolist()}, {b[k].tolist()}, {r[k]!r}")
    labels = [f"obstacles[{k}]" for k in range(len(r))]
    if base_radius:
        c = vector("base_center", base_center)
        a, b = np.vstack((a, c)), np.vstack((b, c))
        r = np.append(r, positive("base_radius", base_radius))
        labels.append("base")
    return a, b, r, labels


def distances(point: NDArray, a: NDArray, b: NDArray) -> NDArray:
    """Distances from a point to every capsule axis, shape (m,) [m]."""
    e = b - a
    ee = np.einsum("ij,ij->i", e, e)
    t = np.clip(np.einsum("ij,ij->i", point - a, e) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
    return np.linalg.norm(point - (a + t[:, None] * e), axis=1)
