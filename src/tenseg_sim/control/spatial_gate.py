"""The gate of the spatial loop: how much of the clearance the reference leaves the body's tracking error takes.

The step QP keeps the *reference* body clear; MuJoCo's body lags it. Each control period the gate
measures, for every triangle, how far MuJoCo's triangle is from the reference's (its largest
vertex distance, the tracking error) against the clearance the reference triangle has to the
obstacles and to the triangles of the links at least two apart. The largest ratio, the *share*,
says what the reference may do (the planar loop's rule, ``loop.slow_error`` and
``loop.stop_error``): below ``slow_error`` it advances at full speed, up to ``stop_error`` at half,
beyond it it holds until the body has caught up. Since the body is within its tracking error of a
reference triangle that keeps its clearance, a share below 1 means no contact.

Documentation: *The spatial manipulator* (``docs/spatial.md``, *The closed loop*).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.settings import LoopSettings
from tenseg_sim.robot import spatial_body

#: Clearances are computed exactly below this [m]; a larger one counts as this (a share no smaller than the true one).
NEAR = 0.05


def share(q: NDArray, q_ref: NDArray, a: float, b: float, starts: NDArray, ends: NDArray, radii: NDArray) -> float:
    """The largest tracking error of a triangle over the reference triangle's clearance (see the module docstring).

    Args:
        q: MuJoCo's joint angles [rad].
        q_ref: The reference's [rad].
        a: Half base width [m].
        b: Triangle height [m].
        starts: Capsule axis starts, shape (m, 3) [m].
        ends: Capsule axis ends, shape (m, 3) [m].
        radii: Capsule radii, shape (m,) [m].
    """
    body, ref = spatial_body.triangles(q, a, b), spatial_body.triangles(q_ref, a, b)
    error = np.linalg.norm(body - ref, axis=2).max(axis=1)
    clear = np.full(error.size, NEAR)
    if radii.size:
        clear = np.minimum(clear, spatial_body.obstacle_distances(ref, starts, ends, radii, NEAR)[0].min(axis=1))
    links = spatial_body.triangle_links(q.size)
    pairs, gaps = spatial_body.self_distances(ref, links, NEAR, near_only=True)[:2]
    if gaps.size:
        np.minimum.at(clear, pairs[:, 0], gaps)
        np.minimum.at(clear, pairs[:, 1], gaps)
    return float(np.max(error / np.maximum(clear, 1e-12)))


def pace(value: float, loop: LoopSettings) -> float:
    """The reference's speed factor for a share ``value``: 1, 0.5 (from ``slow_error``) or 0 (from ``stop_error``)."""
    if value >= loop.stop_error:
        return 0.0
    return 0.5 if value >= loop.slow_error else 1.0
