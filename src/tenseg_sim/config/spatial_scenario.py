"""Spatial scenario files: ``[robot] kind = "spatial"`` TOML into a frozen, validated :class:`SpatialScenario`.

Main types: :class:`SpatialRobot`, :class:`Sphere`, :class:`Capsule`, :class:`SpatialScenario`;
:func:`is_spatial` tells spatial TOML from planar. The planar format (:mod:`tenseg_sim.config.scenario`)
in 3D: a 3D goal, ``[[obstacles]]`` spheres (``center``, ``radius``) or capsules (``from``, ``to``,
``radius``), ``robot.gravity`` (default false), an optional ``[render]``. Every check raises one
:class:`~tenseg_sim.errors.ScenarioError` naming the key and the allowed values; construction checks
exact geometry (:mod:`tenseg_sim.robot.spatial_body`) and the start's statics, the search for a clear
pose on the goal is :meth:`SpatialScenario.check_reachable`.

Documentation: *The spatial manipulator* (``docs/spatial.md``, *Scenario files*).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, fields

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from tenseg_sim.config.scenario import (
    DEFAULT_DAMPING,
    DEFAULT_PRELOAD,
    DEFAULT_STIFFNESS,
    GOAL_CLEARANCE,
    GOAL_REACH_TOL,
    Robot,
)
from tenseg_sim.config.scenario_file import ScenarioFile, common_keys
from tenseg_sim.config.settings import RenderSettings
from tenseg_sim.config.toml_values import toml_value
from tenseg_sim.config.validation import check_keys, table_number, table_vector
from tenseg_sim.errors import ScenarioError, StaticsError
from tenseg_sim.robot import spatial_body, spatial_kinematics, spatial_statics
from tenseg_sim.robot.segment import THICKNESS

#: Starting configurations of :meth:`SpatialScenario.check_reachable` besides the start pose and the
#: straight chain: random ones within half the working limit (seeded, so the check is deterministic).
RANDOM_STARTS = 6
#: Clearance the penalised search of :meth:`SpatialScenario.check_reachable` aims for [m].
SEARCH_CLEARANCE = 0.01


@dataclass(frozen=True)
class SpatialRobot:
    """The spatial manipulator: n dual-triangle modules with alternating yaw and pitch hinges.

    Attributes:
        segments: Number of modules ``n`` (>= 1).
        a: Triangle half base width [m].
        b: Triangle height [m]; joint centres are ``2b`` apart.
        stiffness: Spring stiffness ``k`` [N/m].
        preload: Spring tension at ``q = 0`` [N].
        damping: Viscous damping of every hinge [N m s/rad].
        gravity: Gravity ``-9.81 z`` acts on the links and the statics carry it.
        kind: ``"spatial"`` (the TOML key that selects this robot).
    """

    segments: int
    a: float
    b: float
    stiffness: float = DEFAULT_STIFFNESS
    preload: float = DEFAULT_PRELOAD
    damping: float = DEFAULT_DAMPING
    gravity: bool = False
    kind: str = "spatial"

    def __post_init__(self) -> None:
        if self.kind != "spatial":
            raise ScenarioError("robot.kind", f'must be "spatial" for a spatial robot, got {self.kind!r}')
        if not isinstance(self.gravity, bool):
            raise ScenarioError("robot.gravity", f"must be true or false, got {self.gravity!r}")
        _ = self.planar  # the planar robot's checks of the shared fields

    @functools.cached_property
    def planar(self) -> Robot:
        """The planar robot of the same modules (every module is a planar segment)."""
        return Robot(self.segments, self.a, self.b, self.stiffness, self.preload, self.damping)

    @property
    def reach(self) -> float:
        """Length of the straight chain from base to end effector, ``2bn`` [m]."""
        return self.planar.reach

    @property
    def working_limit(self) -> float:
        """Joint range used by statics and control, ``|q| <=`` this [rad]."""
        return self.planar.working_limit


@dataclass(frozen=True)
class Sphere:
    """A ball.

    Attributes:
        center: Centre ``(x, y, z)`` [m].
        radius: Radius [m] (> 0).
    """

    center: tuple[float, float, float]
    radius: float

    def __post_init__(self) -> None:
        table_vector({"center": list(self.center)}, "center", "obstacles.", 3)
        table_number({"radius": self.radius}, "radius", "obstacles.")

    def ends(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The centre twice [m]: a sphere is a capsule of zero length."""
        return self.center, self.center


@dataclass(frozen=True)
class Capsule:
    """A cylinder with hemispherical caps: the points within ``radius`` of the segment ``start``-``end``.

    Attributes:
        start: One end of the axis (TOML key ``from``) [m].
        end: The other end (TOML key ``to``) [m], not ``start``.
        radius: Radius [m] (> 0).
    """

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    radius: float

    def __post_init__(self) -> None:
        table_vector({"from": list(self.start)}, "from", "obstacles.", 3)
        table_vector({"to": list(self.end)}, "to", "obstacles.", 3)
        table_number({"radius": self.radius}, "radius", "obstacles.")
        if tuple(self.start) == tuple(self.end):
            raise ScenarioError("obstacles.to", f"must differ from `from` (a ball is a sphere: center, radius), "
                                                f"got {list(self.end)}")

    def ends(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The axis' end points ``(start, end)`` [m]."""
        return self.start, self.end


def is_spatial(data: dict) -> bool:
    """Whether parsed scenario TOML describes a spatial robot (``[robot] kind = "spatial"``)."""
    robot = data.get("robot") if isinstance(data, dict) else None
    return isinstance(robot, dict) and robot.get("kind") == "spatial"


def _obstacle(table: dict, key: str) -> Sphere | Capsule:
    if not isinstance(table, dict) or "center" in table or "to" not in table and "from" not in table:
        check_keys(table, {"center", "radius"}, {"center", "radius"}, key)
        return Sphere(table_vector(table, "center", f"{key}.", 3), table_number(table, "radius", f"{key}."))
    check_keys(table, {"from", "to", "radius"}, {"from", "to", "radius"}, key)
    try:
        return Capsule(table_vector(table, "from", f"{key}.", 3), table_vector(table, "to", f"{key}.", 3),
                       table_number(table, "radius", f"{key}."))
    except ScenarioError as exc:
        raise ScenarioError(exc.key.replace("obstacles.", f"{key}.", 1), exc.detail) from None


def _segment_distance(point: NDArray, start: NDArray, end: NDArray) -> float:
    """Distance from ``point`` to the segment ``start``-``end`` [m]."""
    axis = end - start
    t = float(np.clip((point - start) @ axis / (axis @ axis), 0.0, 1.0)) if axis.any() else 0.0
    return float(np.linalg.norm(point - start - t * axis))


@dataclass(frozen=True)
class SpatialScenario(ScenarioFile):
    """A validated spatial task: robot, start pose, goal and obstacles.

    Attributes:
        name: Short identifier.
        robot: The manipulator.
        goal: Desired end-effector position ``(x, y, z)`` [m].
        start: Initial joint angles, length n [rad] (default: all zero, the chain along ``+x``).
        obstacles: Spheres and capsules, possibly none (``obstacle_j`` in the model, in this order).
        render: The ``[render]`` table.
        source: File the scenario was read from, if any.
    """

    name: str
    robot: SpatialRobot
    goal: tuple[float, float, float]
    start: tuple[float, ...] = ()
    obstacles: tuple[Sphere | Capsule, ...] = ()
    render: RenderSettings = RenderSettings()
    source: str | None = field(default=None, compare=False)

    # -- construction -----------------------------------------------------
    @classmethod
    def _from_dict(cls, data: dict, source: str | None) -> SpatialScenario:
        check_keys(data, {"name", "robot", "start", "goal", "obstacles", "render"}, {"robot", "goal"}, "")
        rt = check_keys(data["robot"], {f.name for f in fields(SpatialRobot)}, {"segments", "a", "b"}, "robot")
        robot = SpatialRobot(**rt)
        name, start, goal, raw = common_keys(data, source, robot.segments, 3)
        obstacles = tuple(_obstacle(table, f"obstacles[{i}]") for i, table in enumerate(raw))
        render = RenderSettings.from_dict(data["render"]) if "render" in data else RenderSettings()
        return cls(name, robot, goal, start, obstacles, render, source=source)

    def to_toml(self) -> str:
        """Serialise to the TOML file format (exactly: :meth:`from_dict` of it equals the scenario)."""
        r = self.robot
        lines = [f"name = {toml_value(self.name)}", "", "[robot]", 'kind = "spatial"', f"segments = {r.segments}",
                 f"a = {r.a!r}", f"b = {r.b!r}", f"stiffness = {r.stiffness!r}", f"preload = {r.preload!r}",
                 f"damping = {r.damping!r}", f"gravity = {toml_value(r.gravity)}", "", "[start]",
                 f"q = {toml_value(list(self.start))}", "", "[goal]", f"position = {toml_value(list(self.goal))}"]
        for ob in self.obstacles:
            lines += ["", "[[obstacles]]"]
            if isinstance(ob, Capsule):
                lines += [f"from = {toml_value(list(ob.start))}", f"to = {toml_value(list(ob.end))}"]
            else:
                lines.append(f"center = {toml_value(list(ob.center))}")
            lines.append(f"radius = {ob.radius!r}")
        changed = {f.name: getattr(self.render, f.name) for f in fields(self.render)
                   if getattr(self.render, f.name) != f.default}
        if changed:
            lines += ["", "[render]"] + [f"{k} = {toml_value(v)}" for k, v in changed.items()]
        return "\n".join(lines) + "\n"

    # -- views ------------------------------------------------------------
    def arrays(self) -> tuple[NDArray, NDArray, NDArray]:
        """The obstacles as capsules, ``(starts (m, 3), ends (m, 3), radii (m,))`` [m] (cached: do not modify)."""
        return self._arrays

    @functools.cached_property
    def _arrays(self) -> tuple[NDArray, NDArray, NDArray]:
        ends = np.array([ob.ends() for ob in self.obstacles], dtype=float).reshape(-1, 2, 3)
        return (np.ascontiguousarray(ends[:, 0]), np.ascontiguousarray(ends[:, 1]),
                np.array([ob.radius for ob in self.obstacles], dtype=float))

    def clearance(self, q: NDArray) -> tuple[NDArray, float]:
        """Exact clearances of the pose ``q``: to each obstacle (over all links) and between non-adjacent links [m].

        Returns:
            ``(obstacle (m,), self)``; ``self`` is ``inf`` for a chain of fewer than three links.
        """
        r = self.robot
        q = np.ascontiguousarray(q, dtype=float)
        tris = spatial_body.triangles(q, float(r.a), float(r.b))
        return (spatial_body.obstacle_distances(tris, *self._arrays)[0].min(axis=0),
                spatial_body.self_clearance(q, r.a, r.b))

    # -- validation -------------------------------------------------------
    def _validate(self) -> None:
        r = self.robot
        q, goal = self._start_and_goal()
        self._validate_obstacles(goal)
        obstacle, itself = self.clearance(q)
        if itself <= 0:
            raise ScenarioError("start.q", f"start pose overlaps itself (clearance {itself:.4g} m between "
                                           "non-adjacent links, must be > 0)")
        if obstacle.size and obstacle.min() <= 0:
            j = int(np.argmin(obstacle))
            raise ScenarioError("start.q", f"start pose touches obstacles[{j}] (clearance {obstacle[j]:.4g} m, "
                                           "must be > 0)")
        try:
            spatial_statics.commands(q, r)
        except StaticsError as exc:
            raise ScenarioError("start.q", f"the springs cannot hold the start pose against gravity: {exc}") from None

    def _validate_obstacles(self, goal: NDArray) -> None:
        r = self.robot
        joint = np.array([r.b, 0.0, 0.0])
        h = 0.5 * THICKNESS
        for i, ob in enumerate(self.obstacles):
            start, end = (np.asarray(p, dtype=float) for p in ob.ends())
            need = ob.radius + r.planar.body_radius + h
            if _segment_distance(joint, start, end) <= need:
                raise ScenarioError(f"obstacles[{i}]",
                                    f"is over the base: its axis must be > radius + sqrt(a^2+b^2) + THICKNESS/2 = "
                                    f"{need:.4f} m from joint 1 at ({r.b:g}, 0, 0), which cannot move")
            if _segment_distance(goal, start, end) <= ob.radius + h:
                raise ScenarioError("goal.position",
                                    f"{list(self.goal)} is inside obstacles[{i}] inflated by the triangles' half "
                                    f"thickness: it must be > radius + {h:g} = {ob.radius + h:.4f} m from its axis")

    # -- the search -------------------------------------------------------
    def check_reachable(self) -> SpatialScenario:
        """Refuse a goal that no clear configuration within the working limit reaches.

        Bounded least squares (:func:`scipy.optimize.least_squares`) of the end effector onto the goal
        from the start pose, the straight chain and :data:`RANDOM_STARTS` seeded random poses; where
        each pose found touches something, again with the clearance deficits below
        :data:`SEARCH_CLEARANCE` as residuals. A pose counts when its exact clearances exceed
        ``GOAL_CLEARANCE`` and, with gravity, the springs hold it. Returns the scenario itself.

        Raises:
            ScenarioError: The goal is out of reach within the working limit, or every configuration
                found on it touches an obstacle or itself or cannot be held (``goal.position``).
        """
        r = self.robot
        goal, lim = np.asarray(self.goal, dtype=float), r.working_limit
        rng = np.random.default_rng(0)
        starts = [np.asarray(self.start, dtype=float), np.zeros(r.segments),
                  *rng.uniform(-0.5 * lim, 0.5 * lim, (RANDOM_STARTS, r.segments))]
        found = [self._solve(goal, q0, penalised=False) for q0 in starts]
        gap = min(g for _, g in found)
        if gap > GOAL_REACH_TOL:
            raise ScenarioError("goal.position",
                                f"{list(self.goal)} is out of reach: no pose found with every joint in [-{lim:.4f}, "
                                f"{lim:.4f}] rad (the working limit) puts the end effector there; the closest is "
                                f"{gap:.4f} m away")
        on_goal = [q for q, g in found if g <= GOAL_REACH_TOL]
        blockers = [self._blocker(q) for q in on_goal]
        if None in blockers:
            return self
        for q0 in on_goal:
            q, g = self._solve(goal, q0, penalised=True)
            if g <= GOAL_REACH_TOL and self._blocker(q) is None:
                return self
        raise ScenarioError("goal.position",
                            f"{list(self.goal)} cannot be reached clear: every configuration found within the "
                            f"working limit that reaches it ({len(on_goal)} tried) {blockers[0]}; move the goal or "
                            "the obstacle")

    def _solve(self, goal: NDArray, q0: NDArray, penalised: bool) -> tuple[NDArray, float]:
        """A pose within the working limit near ``q0`` with the end effector on ``goal``, and its distance [m]."""
        r = self.robot
        lim = r.working_limit

        def ee(q: NDArray) -> NDArray:
            return spatial_kinematics.forward(q, r.b)[1] - goal

        def residual(q: NDArray) -> NDArray:
            obstacle, itself = self.clearance(q)
            return np.concatenate((ee(q), np.maximum(SEARCH_CLEARANCE - np.append(obstacle, itself), 0.0)))

        def jacobian(q: NDArray) -> NDArray:
            return spatial_kinematics.kernel(np.ascontiguousarray(q), float(r.b))[4]

        x0 = np.clip(q0, -lim * (1 - 1e-9), lim * (1 - 1e-9))
        fit = (least_squares(residual, x0, bounds=(-lim, lim)) if penalised
               else least_squares(ee, x0, jac=jacobian, bounds=(-lim, lim), xtol=1e-12, ftol=1e-12))
        return fit.x, float(np.linalg.norm(ee(fit.x)))

    def _blocker(self, q: NDArray) -> str | None:
        """What keeps the pose ``q`` from counting (see :meth:`check_reachable`), or ``None``."""
        obstacle, itself = self.clearance(q)
        if obstacle.size and obstacle.min() <= GOAL_CLEARANCE:
            return f"touches obstacles[{int(np.argmin(obstacle))}]"
        if itself <= GOAL_CLEARANCE:
            return "touches itself"
        try:
            spatial_statics.commands(q, self.robot)
        except StaticsError as exc:
            return f"cannot be held against gravity ({exc})"
        return None
