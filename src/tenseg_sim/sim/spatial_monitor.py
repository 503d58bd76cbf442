"""Contact monitor of the spatial robot: MuJoCo's contacts and clearances, with 3D bounds.

It counts contacts as the planar :class:`~tenseg_sim.sim.monitor.ContactMonitor` does (the geoms of
the ``link_k`` and ``obstacle_j`` bodies); only the two clearances change, because obstacles are
spheres and capsules in any pose and the links are triangles in two planes: the pairs MuJoCo
measures are chosen by 3D bounding spheres, and among the links by the exact distances of
:mod:`tenseg_sim.robot.spatial_body`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from tenseg_sim.robot import spatial_body
from tenseg_sim.sim.monitor import SELF_PRUNE, ContactMonitor


class SpatialContactMonitor(ContactMonitor):
    """The contact counter and MuJoCo's clearances of a spatial scene."""

    def clearance(self, data: mujoco.MjData, a: float, b: float) -> float:
        """Minimum signed distance between robot geoms and obstacles [m] (``inf`` without obstacles).

        Pairs are visited in order of their bounding spheres' distance, a lower bound, until it
        exceeds the best ``mj_geomDistance`` found: the result is the minimum over every pair
        (``a``, ``b``, the triangles' size [m], are not needed).
        """
        if not self.has_obstacles:
            return float("inf")
        r, o = self._robot, self._obstacles
        first, second = np.repeat(r, o.size), np.tile(o, r.size)
        return self._least(data, first, second)

    def self_clearance(self, data: mujoco.MjData, a: float, b: float) -> float:
        """Smallest MuJoCo distance between non-adjacent links [m] (``inf`` with fewer than three links).

        MuJoCo measures the geoms of the link pairs whose exact distance
        (:func:`tenseg_sim.robot.spatial_body.self_distances`) is within :data:`SELF_PRUNE` of the least.
        """
        q = np.ascontiguousarray(data.qpos, dtype=float)
        n = q.size
        tris = spatial_body.triangles(q, a, b)
        links = spatial_body.triangle_links(n)
        pairs, gaps = spatial_body.self_distances(tris, links)[:2]
        if gaps.size == 0:
            return float("inf")
        close = pairs[gaps <= gaps.min() + SELF_PRUNE]
        link_pairs = np.unique(np.sort(links[close], axis=1), axis=0)
        width = self._geoms_of.shape[1]
        first = np.repeat(self._geoms_of[link_pairs[:, 0]], width, axis=1).reshape(-1)
        second = np.tile(self._geoms_of[link_pairs[:, 1]], (1, width)).reshape(-1)
        real = (first >= 0) & (second >= 0)
        return self._least(data, first[real], second[real])
