"""Contact monitor: robot-obstacle and robot-robot contacts and clearances, as MuJoCo computes them.

Geoms are told apart by their bodies (:mod:`tenseg_sim.sim.model`): the collision geoms (group 3) of
the ``link_k`` bodies are the robot, the geoms of the ``obstacle_j`` bodies the obstacles. Every
contact MuJoCo detects (geom margin 0: touching or penetrating) is counted at every physics
step, as robot-obstacle or as robot-robot (a self-contact: adjacent links are excluded in the
model, so any robot-robot contact is one between links that must not meet).

Documentation: *The closed loop* (``docs/closed-loop.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.robot import nearest

#: Group of the collision geoms (Menagerie convention).
COLLISION_GROUP = 3
#: Pairs (of links, or a link and an obstacle) whose analytic distance exceeds the analytic minimum by
#: more than this are not measured by MuJoCo (they cannot hold the minimum: both distances agree to
#: 1e-6 m, tested) [m].
SELF_PRUNE = 0.002


def _link_index(name: str) -> int:
    return int(name.rsplit("_", 1)[1])


@numba.njit(cache=True, nogil=True)
def bounded_order(xpos: NDArray, first: NDArray, second: NDArray, reach_first: NDArray, reach_second: NDArray,
                  dims: int) -> tuple[NDArray, NDArray]:
    """Lower bounds of the distances of the geom pairs ``(first[i], second[i])``, and their ascending order.

    Args:
        xpos: Every geom's centre, shape (ngeom, 3) [m].
        first: The first geom of each pair (indices).
        second: The second geom of each pair.
        reach_first: How far each first geom reaches from its centre [m].
        reach_second: How far each second geom reaches likewise [m].
        dims: The centres' distance is taken over the first ``dims`` coordinates (2: in the plane, for
            the upright cylinders; 3: in space).

    Returns:
        ``(order, lower)``: the pairs' indices by increasing bound, and the bounds [m].
    """
    lower = np.empty(first.size)
    for i in range(first.size):
        sq = 0.0
        for c in range(dims):
            d = xpos[first[i], c] - xpos[second[i], c]
            sq += d * d
        lower[i] = np.sqrt(sq) - reach_first[i] - reach_second[i]
    return np.argsort(lower), lower


@numba.njit(cache=True, nogil=True)
def close_pairs(near: NDArray, geoms_of: NDArray, others_of: NDArray) -> tuple[NDArray, NDArray]:
    """The geom pairs of the body pairs ``(k, l)`` marked in ``near``.

    Args:
        near: The pairs to measure, shape (rows, columns) (:mod:`tenseg_sim.robot.nearest`).
        geoms_of: The geoms of each row's body, padded with -1, shape (rows, width).
        others_of: The geoms of each column's body likewise, shape (columns, width').

    Returns:
        ``(first, second)``: each geom of ``k`` against each geom of ``l``, for every marked pair.
    """
    first, second = [], []
    for k in range(near.shape[0]):
        for ll in range(near.shape[1]):
            if near[k, ll]:
                for g in geoms_of[k]:
                    for h in others_of[ll]:
                        if g >= 0 and h >= 0:
                            first.append(g)
                            second.append(h)
    return np.array(first, dtype=np.int64), np.array(second, dtype=np.int64)


@dataclass
class ContactMonitor:
    """Counts contacts at every physics step and measures clearances on demand.

    Attributes:
        model: The compiled scene.
        contacts: Robot-obstacle contacts summed over the physics steps seen so far.
        self_contacts: Robot-robot contacts summed likewise.
        first_contact: ``(time [s], link, obstacle)`` of the first robot-obstacle contact, or ``None``.
        first_self_contact: ``(time [s], link, link)`` of the first robot-robot contact, or ``None``.
    """

    model: mujoco.MjModel
    contacts: int = 0
    self_contacts: int = 0
    first_contact: tuple[float, str, str] | None = None
    first_self_contact: tuple[float, str, str] | None = None
    _robot: np.ndarray = field(init=False, repr=False)
    _obstacles: np.ndarray = field(init=False, repr=False)
    _kind: np.ndarray = field(init=False, repr=False)
    _link_geoms: list = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = self.model
        names = [m.body(int(m.geom_bodyid[g])).name for g in range(m.ngeom)]
        robot = [g for g in range(m.ngeom) if names[g].startswith("link_") and m.geom_group[g] == COLLISION_GROUP]
        obstacles = [g for g in range(m.ngeom) if names[g].startswith("obstacle_")]
        self._robot, self._obstacles = np.array(robot, dtype=int), np.array(obstacles, dtype=int)
        self._kind = np.zeros(m.ngeom, dtype=int)  # 1 robot, 2 obstacle
        self._kind[self._robot], self._kind[self._obstacles] = 1, 2
        self._names = names
        links = max((_link_index(names[g]) for g in robot), default=-1) + 1
        self._link_geoms = [[g for g in robot if _link_index(names[g]) == k] for k in range(links)]
        width = max((len(g) for g in self._link_geoms), default=0)  # each link's geoms, padded with -1
        self._geoms_of = np.array([g + [-1] * (width - len(g)) for g in self._link_geoms], dtype=int).reshape(
            links, width)
        r, o = self._robot, self._obstacles  # every robot-obstacle pair, and how far each geom reaches
        self._obstacle_pairs = (np.repeat(r, o.size), np.tile(o, r.size))
        self._obstacle_reach = (np.repeat(m.geom_rbound[r], o.size), np.tile(m.geom_size[o, 0], r.size))

    @property
    def has_obstacles(self) -> bool:
        """Whether the scene has any obstacle."""
        return self._obstacles.size > 0

    def count(self, data: mujoco.MjData) -> None:
        """Add the contacts of the last physics step (call after every ``mj_step``)."""
        if not data.ncon:
            return
        kinds = self._kind[data.contact.geom]  # (ncon, 2)
        with_obstacle = (kinds == 2).any(axis=1) & (kinds == 1).any(axis=1)
        between_links = (kinds == 1).all(axis=1)
        if with_obstacle.any():
            self.contacts += int(with_obstacle.sum())
            if self.first_contact is None:
                g = data.contact.geom[int(np.argmax(with_obstacle))]
                link, obstacle = sorted(g, key=lambda x: self._kind[x])
                self.first_contact = (float(data.time), self._names[link], self._names[obstacle])
        if between_links.any():
            self.self_contacts += int(between_links.sum())
            if self.first_self_contact is None:
                g = sorted(self._names[x] for x in data.contact.geom[int(np.argmax(between_links))])
                self.first_self_contact = (float(data.time), g[0], g[1])

    def clearance(self, data: mujoco.MjData, a: float, b: float) -> float:
        """Minimum signed distance between robot geoms and obstacles [m] (``inf`` without obstacles).

        MuJoCo's ``mj_geomDistance`` over the geoms of the link-obstacle pairs whose analytic clearance
        is within :data:`SELF_PRUNE` of the analytic minimum (:func:`tenseg_sim.robot.nearest.near_obstacles`).
        Where that minimum is below :data:`SELF_PRUNE` (touching, or nearly), every pair is measured:
        penetration depths are defined differently in the two. Otherwise the pairs selected hold
        MuJoCo's minimum, as both distances agree to 1e-6 m (tested).

        Args:
            data: The simulation state (``qpos`` and the obstacles' ``geom_xpos`` are read).
            a: Triangle half base width [m].
            b: Triangle height [m].
        """
        if not self.has_obstacles:
            return float("inf")
        o = self._obstacles
        q = np.ascontiguousarray(data.qpos, dtype=float)
        centers, radii = np.ascontiguousarray(data.geom_xpos[o, :2]), self.model.geom_size[o, 0]
        least, near, _ = nearest.near_obstacles(q, a, b, centers, radii, SELF_PRUNE)
        if least < SELF_PRUNE:
            first, second = self._obstacle_pairs
            return self._least(data, first, second, *self._obstacle_reach, dims=2)
        first, second = close_pairs(near, self._geoms_of, o.reshape(-1, 1))
        return self._least(data, first, second, self.model.geom_rbound[first], self.model.geom_size[second, 0],
                           dims=2)

    def self_clearance(self, data: mujoco.MjData, a: float, b: float) -> float:
        """Smallest distance between non-adjacent links [m] (``inf`` with fewer than three links).

        MuJoCo's ``mj_geomDistance`` over the geoms of the link pairs whose analytic distance is within
        :data:`SELF_PRUNE` of the analytic minimum (:func:`tenseg_sim.robot.nearest.near_links`: the
        pairs, and so the result, of the exact distances of every pair).

        Args:
            data: The simulation state (``qpos`` is read).
            a: Triangle half base width [m].
            b: Triangle height [m].
        """
        least, near, _ = nearest.near_links(np.ascontiguousarray(data.qpos, dtype=float), a, b, SELF_PRUNE)
        if not np.isfinite(least):
            return float("inf")
        return self._least(data, *close_pairs(near, self._geoms_of, self._geoms_of))

    def _least(self, data: mujoco.MjData, first: NDArray, second: NDArray, reach_first: NDArray | None = None,
               reach_second: NDArray | None = None, dims: int = 3) -> float:
        """The least ``mj_geomDistance`` over the geom pairs ``(first[i], second[i])`` [m].

        Pairs are visited in order of a lower bound (:func:`bounded_order`: the distance of their
        centres less how far the geoms reach, their bounding spheres' radii by default), and the
        search stops once that bound exceeds the best distance found, so the result equals the
        minimum over every pair.
        """
        m = self.model
        if reach_first is None:
            reach_first, reach_second = m.geom_rbound[first], m.geom_rbound[second]
        order, lower = bounded_order(data.geom_xpos, first, second, reach_first, reach_second, dims)
        best, distance = float("inf"), mujoco.mj_geomDistance
        pairs = zip(first[order].tolist(), second[order].tolist(), lower[order].tolist(), strict=True)  # Python scalars
        for g, h, bound in pairs:
            if bound > best:
                break
            d = distance(m, data, g, h, 10.0, None)
            if d < best:  # min(best, d), NaN kept out alike
                best = d
        return best
