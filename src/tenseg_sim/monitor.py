"""Contact monitor: robot-obstacle contacts and clearance, as MuJoCo computes them.

Only robot-obstacle pairs can collide in the generated models
(:mod:`tenseg_sim.model`), so every contact MuJoCo detects (geom margin 0:
touching or penetrating) is a robot-obstacle contact.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np


@dataclass
class ContactMonitor:
    """Counts contacts at every physics step and measures clearance on demand.

    Attributes:
        model: The compiled scene.
        contacts: Contacts summed over the physics steps seen so far.
        first_contact: ``(time [s], robot geom, obstacle geom)`` of the first
            contact, or ``None``.
    """

    model: mujoco.MjModel
    contacts: int = 0
    first_contact: tuple[float, str, str] | None = None
    _robot: np.ndarray = field(init=False, repr=False)
    _obstacles: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = self.model
        geoms = np.arange(m.ngeom)
        self._robot = geoms[(m.geom_contype == 1) & (m.geom_conaffinity == 0)]
        self._obstacles = geoms[(m.geom_contype == 0) & (m.geom_conaffinity == 1)]

    @property
    def has_obstacles(self) -> bool:
        """Whether the scene has any obstacle."""
        return self._obstacles.size > 0

    def count(self, data: mujoco.MjData) -> None:
        """Add the contacts of the last physics step (call after every ``mj_step``)."""
        if data.ncon:
            self.contacts += data.ncon
            if self.first_contact is None:
                c = data.contact[0]
                names = sorted((self.model.geom(c.geom1).name, self.model.geom(c.geom2).name),
                               key=lambda s: s.startswith("obstacle"))
                self.first_contact = (float(data.time), names[0], names[1])

    def clearance(self, data: mujoco.MjData) -> float:
        """Minimum signed distance between robot geoms and obstacles [m] (``inf`` without obstacles).

        Pairs are visited in order of a bounding-sphere lower bound and the
        search stops once that bound exceeds the best distance found, so
        the result equals the minimum of ``mj_geomDistance`` over all pairs.
        """
        if not self.has_obstacles:
            return float("inf")
        m = self.model
        r, o = self._robot, self._obstacles
        centre = np.linalg.norm(data.geom_xpos[r][:, None, :2] - data.geom_xpos[o][None, :, :2], axis=-1)
        lower = centre - m.geom_rbound[r][:, None] - m.geom_size[o, 0][None, :]
        order = np.argsort(lower, axis=None)
        best = float("inf")
        for flat in order:
            i, j = divmod(int(flat), o.size)
            if lower[i, j] > best:
                break
            dist = mujoco.mj_geomDistance(m, data, int(r[i]), int(o[j]), 10.0, None)
            best = min(best, dist)
        return best
