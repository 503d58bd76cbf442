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
import numpy as np

from tenseg_sim.robot import body

#: Group of the collision geoms (Menagerie convention).
COLLISION_GROUP = 3
#: Pairs of links whose analytic distance exceeds the analytic minimum by more than this are not
#: measured by MuJoCo (they cannot hold the minimum: both distances agree to 1e-6 m, tested) [m].
SELF_PRUNE = 0.002
#: How far the smallest self distance may fall between two calls of :meth:`ContactMonitor.self_clearance`
#: before it computes every pair exactly (a control period moves no body point more than a few
#: millimetres) [m].
SELF_SLACK = 0.01


def _link_index(name: str) -> int:
    return int(name.rsplit("_", 1)[1])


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
        self._self_cap = 0.0  # exact self distances below this cap [m] (:meth:`self_clearance`)
        width = max((len(g) for g in self._link_geoms), default=0)  # each link's geoms, padded with -1
        self._geoms_of = np.array([g + [-1] * (width - len(g)) for g in self._link_geoms], dtype=int).reshape(
            links, width)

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

    def clearance(self, data: mujoco.MjData) -> float:
        """Minimum signed distance between robot geoms and obstacles [m] (``inf`` without obstacles).

        Pairs are visited in order of a bounding-sphere lower bound and the search stops once that
        bound exceeds the best distance found, so the result equals the minimum of
        ``mj_geomDistance`` over all pairs.
        """
        if not self.has_obstacles:
            return float("inf")
        m = self.model
        r, o = self._robot, self._obstacles
        centre = np.linalg.norm(data.geom_xpos[r][:, None, :2] - data.geom_xpos[o][None, :, :2], axis=-1)
        lower = centre - m.geom_rbound[r][:, None] - m.geom_size[o, 0][None, :]
        best = float("inf")
        for flat in np.argsort(lower, axis=None):
            i, j = divmod(int(flat), o.size)
            if lower[i, j] > best:
                break
            best = min(best, mujoco.mj_geomDistance(m, data, int(r[i]), int(o[j]), 10.0, None))
        return best

    def self_clearance(self, data: mujoco.MjData, a: float, b: float) -> float:
        """Smallest distance between non-adjacent links [m] (``inf`` with fewer than three links).

        MuJoCo's ``mj_geomDistance`` over the geoms of the link pairs whose analytic distance
        (:func:`tenseg_sim.robot.body.self_gaps`) is within :data:`SELF_PRUNE` of the analytic minimum.
        The analytic distances are computed exactly only for pairs whose bounding circles are closer
        than the last call's minimum plus :data:`SELF_PRUNE` and :data:`SELF_SLACK` (the others get
        a lower bound above it); where the minimum found is not below that cap by :data:`SELF_PRUNE`,
        every pair is computed exactly: the pairs selected, and so the result, are those of the
        exact distances of every pair.

        Args:
            data: The simulation state (``qpos`` is read).
            a: Triangle half base width [m].
            b: Triangle height [m].
        """
        q = np.ascontiguousarray(data.qpos, dtype=float)
        gaps = body.self_gaps(q, a, b, self._self_cap)
        if not gaps.min(initial=np.inf) + SELF_PRUNE < self._self_cap:  # a pair the cap left out may count
            gaps = body.self_gaps(q, a, b)
        if not np.isfinite(gaps).any():
            return float("inf")
        self._self_cap = float(gaps.min()) + SELF_PRUNE + SELF_SLACK
        k, ll = np.nonzero(np.triu(gaps <= gaps.min() + SELF_PRUNE))
        width = self._geoms_of.shape[1]
        first = np.repeat(self._geoms_of[k], width, axis=1).reshape(-1)  # each geom of link k, against
        second = np.tile(self._geoms_of[ll], (1, width)).reshape(-1)  # each geom of link l
        real = (first >= 0) & (second >= 0)  # the table's padding is -1
        return self._least(data, first[real], second[real])

    def _least(self, data: mujoco.MjData, first: np.ndarray, second: np.ndarray) -> float:
        """The least ``mj_geomDistance`` over the geom pairs ``(first[i], second[i])`` [m].

        Pairs are visited in order of a lower bound, their bounding spheres' distance, and the search
        stops once that bound exceeds the best distance found, so the result equals the minimum over
        every pair.
        """
        m = self.model
        xpos = data.geom_xpos
        lower = np.linalg.norm(xpos[first] - xpos[second], axis=1) - m.geom_rbound[first] - m.geom_rbound[second]
        best = float("inf")
        for i in np.argsort(lower):
            if lower[i] > best:
                break
            best = min(best, mujoco.mj_geomDistance(m, data, int(first[i]), int(second[i]), 10.0, None))
        return best
