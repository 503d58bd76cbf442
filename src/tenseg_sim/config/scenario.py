"""Scenario files: TOML into a frozen, validated :class:`Scenario` (the robot, start, goal, obstacles).

Main types: :class:`Robot`, :class:`Obstacle`, :class:`Scenario`; optional tables: ``[planner]``
(:class:`~tenseg_sim.config.settings.PlannerTable`), ``[render]`` and ``[faults]``
(:mod:`tenseg_sim.config.faults`). The file format, frame and units are in the README's *Your first
scenario*. Unknown keys are errors; every check raises :class:`ScenarioError` naming the key and the
allowed values. Construction checks are cheap geometry; the one that searches (a clear configuration
on the goal) is :meth:`Scenario.check_reachable`, called once by :func:`tenseg_sim.sim.resolve.resolve`.

Documentation: *Scenarios* (``docs/scenarios.md``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from tenseg_sim.config.faults import FaultSettings
from tenseg_sim.config.scenario_file import ScenarioFile, common_keys
from tenseg_sim.config.settings import PlannerTable, RenderSettings
from tenseg_sim.config.toml_values import toml_value
from tenseg_sim.config.validation import check_keys, check_number, table_number, table_vector
from tenseg_sim.errors import ScenarioError, StaticsError
from tenseg_sim.robot import body, geometry, inverse_kinematics, kinematics, segment, statics

#: Default spring stiffness [N/m].
DEFAULT_STIFFNESS = 2000.0
#: Default spring tension at rest [N].
DEFAULT_PRELOAD = 20.0
#: Default viscous damping of each hinge [N m s/rad]: a physical property of the joint, the same
#: for every hinge whatever follows it. Real tensegrity hinges are lightly damped: this is 0.6 of
#: critical for the heaviest hinge of a 3-segment chain, 0.08 at n = 10 and 0.007 at n = 50.
DEFAULT_DAMPING = 0.05
#: Fraction of the reach beyond which the end-effector planner's grid has no nodes (the chain
#: straightens there); the goal and the start end effector extend it (:mod:`tenseg_sim.path.grid`).
REACH_MARGIN = 0.02
#: A goal farther than this from every pose within the working limit is out of reach [m].
GOAL_REACH_TOL = 1e-4
#: Clearance from obstacles and between links that some configuration on the goal must have [m].
GOAL_CLEARANCE = 1e-4


@dataclass(frozen=True)
class Robot:
    """The manipulator: n identical dual-triangle segments.

    Attributes:
        segments: Number of segments ``n`` (>= 1).
        a: Triangle half base width [m].
        b: Triangle height [m]; joint centres are ``2b`` apart.
        stiffness: Spring stiffness ``k`` [N/m].
        preload: Spring tension at ``q = 0`` [N].
        damping: Viscous damping of every hinge [N m s/rad] (used unless ``damping_ratio`` is set).
        damping_ratio: If > 0, every hinge gets this fraction of the critical damping of the
            heaviest hinge in the straight pose instead (``2 sqrt(K_0 I_max)``, for sweeps from
            lightly damped to overdamped); 0 uses ``damping``.
    """

    segments: int
    a: float
    b: float
    stiffness: float = DEFAULT_STIFFNESS
    preload: float = DEFAULT_PRELOAD
    damping: float = DEFAULT_DAMPING
    damping_ratio: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.segments, bool) or not isinstance(self.segments, int) or self.segments < 1:
            raise ScenarioError("robot.segments", f"must be an integer >= 1, got {self.segments!r}")
        for key in ("a", "b", "stiffness", "preload", "damping"):
            table_number({key: getattr(self, key)}, key, "robot.")
        check_number(self.damping_ratio, "robot.damping_ratio", strict=False, minimum=0.0)
        try:
            statics.inverse([0.0, self.working_limit, -self.working_limit], self.a, self.b,
                            self.stiffness, self.preload)
        except StaticsError as exc:
            raise ScenarioError("robot.stiffness", f"{exc}; raise stiffness or lower preload") from None

    @functools.cached_property
    def reach(self) -> float:
        """Length of the straight chain from base to end effector [m]."""
        return kinematics.reach(self.segments, self.b)

    @functools.cached_property
    def working_limit(self) -> float:
        """Joint range used by statics and control, ``|q| <=`` this [rad]."""
        return segment.working_limit(self.a, self.b)

    @functools.cached_property
    def body_radius(self) -> float:
        """Radius of the disk about each joint centre covering the body [m]."""
        return geometry.body_radius(self.a, self.b)


@dataclass(frozen=True)
class Obstacle:
    """A cylinder with axis z.

    Attributes:
        center: Axis position ``(x, y)`` [m].
        radius: Radius [m] (> 0).
    """

    center: tuple[float, float]
    radius: float

    def __post_init__(self) -> None:
        table_vector({"center": list(self.center)}, "center", "obstacles.", 2)
        table_number({"radius": self.radius}, "radius", "obstacles.")


@dataclass(frozen=True)
class Scenario(ScenarioFile):
    """A validated task: robot, start pose, goal and obstacles.

    Attributes:
        name: Short identifier.
        robot: The manipulator.
        goal: Desired end-effector position ``(x, y)`` [m].
        start: Initial joint angles, length n [rad] (default: all zero).
        obstacles: Cylinders, possibly none.
        planner: The ``[planner]`` keys the scenario sets (the rest are the preset's).
        render: The ``[render]`` table.
        faults: The ``[faults]`` table: how the simulated robot differs from the controller's model
            (:mod:`tenseg_sim.config.faults`; none by default).
        source: File the scenario was read from, if any.
    """

    name: str
    robot: Robot
    goal: tuple[float, float]
    start: tuple[float, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    planner: PlannerTable = PlannerTable()
    render: RenderSettings = RenderSettings()
    faults: FaultSettings = FaultSettings()
    source: str | None = field(default=None, compare=False)

    # -- construction -----------------------------------------------------
    @classmethod
    def for_robot(cls, robot: Robot, name: str | None = None) -> Scenario:
        """A scenario for ``robot`` alone: straight start, no obstacles, a reachable goal.

        The goal is the end effector of a uniform curl turning by a total of
        at most 90 deg, at most half the working limit per joint (used to write
        bare models, e.g. ``tenseg-sim model --segments N``).
        """
        curl = np.full(robot.segments, min(0.5 * robot.working_limit, 0.5 * np.pi / robot.segments))
        goal = kinematics.forward(curl, robot.b)[1]
        return cls(name or f"tenseg_{robot.segments}", robot, (float(goal[0]), float(goal[1])))

    @classmethod
    def _from_dict(cls, data: dict, source: str | None) -> Scenario:
        check_keys(data, {"name", "robot", "start", "goal", "obstacles", *TABLES},
                    {"robot", "goal"}, "")
        allowed = {"kind", *(f.name for f in fields(Robot))}
        rt = dict(check_keys(data["robot"], allowed, {"segments", "a", "b"}, "robot"))
        if rt.pop("kind", "planar") != "planar":
            raise ScenarioError("robot.kind", f'must be "planar" or "spatial", got {data["robot"]["kind"]!r}')
        robot = Robot(**rt)
        name, start, goal, obstacles_raw = common_keys(data, source, robot.segments, 2)
        obstacles = []
        for i, ot in enumerate(obstacles_raw):
            key = f"obstacles[{i}]"
            check_keys(ot, {"center", "radius"}, {"center", "radius"}, key)
            obstacles.append(Obstacle(table_vector(ot, "center", f"{key}.", 2), table_number(ot, "radius", f"{key}.")))
        tables = {key: TABLES[key].from_dict(data[key]) for key in TABLES if key in data}
        return cls(name, robot, goal, start, tuple(obstacles), source=source, **tables)

    # -- validation -------------------------------------------------------
    def _validate(self) -> None:
        r = self.robot
        q, goal = self._start_and_goal()
        self._validate_self(q)
        self._validate_obstacles(goal, q)
        self.faults.check(r)

    def check_reachable(self) -> Scenario:
        """Refuse a goal that no clear configuration within the working limit reaches.

        The one check of a scenario that searches (inverse kinematics), so it is not part of
        construction: :func:`tenseg_sim.sim.resolve.resolve` calls it once. The closest reachable
        pose settles most goals at once; otherwise the clearance-penalised inverse kinematics of
        :mod:`tenseg_sim.robot.inverse_kinematics` looks for one clear configuration.

        Returns:
            The scenario itself.

        Raises:
            ScenarioError: The goal is out of reach within the working limit, or every
                configuration found on it touches an obstacle (``goal.position``).
        """
        r = self.robot
        goal, q = np.asarray(self.goal, dtype=float), np.asarray(self.start, dtype=float)
        lim = r.working_limit
        gap, q_reach = kinematics.closest_reachable(goal, r.segments, r.b, lim)
        if gap > GOAL_REACH_TOL:
            raise ScenarioError("goal.position",
                                f"{list(self.goal)} is out of reach: no pose with every joint in [-{lim:.4f}, "
                                f"{lim:.4f}] rad (the working limit) puts the end effector there; the closest "
                                f"reachable point is {gap:.4f} m away")
        if min(body.configuration_clearance(q_reach, r.a, r.b, self.centers, self.radii)) > 0:
            return self
        found, tried = inverse_kinematics.clear_configurations(goal, r.segments, r.a, r.b, lim, self.centers,
                                                               self.radii, GOAL_CLEARANCE, 1, [q_reach, q])
        if found:
            return self
        raise ScenarioError("goal.position",
                            f"{list(self.goal)} cannot be reached clear: every configuration found within the "
                            f"working limit that reaches it ({len(tried)} tried) touches "
                            f"{inverse_kinematics.blocker(tried)}; move the goal or the obstacle")

    def _validate_self(self, q: np.ndarray) -> None:
        r = self.robot
        gaps = body.self_gaps(q, r.a, r.b)
        if np.isfinite(gaps).any() and gaps.min() <= 0:
            k, ll = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
            raise ScenarioError("start.q", f"start pose overlaps itself: link_{min(k, ll)} and link_{max(k, ll)} "
                                           "touch (non-adjacent links must be apart)")

    def _validate_obstacles(self, goal: np.ndarray, q: np.ndarray) -> None:
        r = self.robot
        base_joint = np.array([r.b, 0.0])
        for i, ob in enumerate(self.obstacles):
            c = np.asarray(ob.center)
            need = ob.radius + r.body_radius
            if np.linalg.norm(c - base_joint) <= need:
                raise ScenarioError(f"obstacles[{i}]",
                                    f"is over the base: its centre must be > radius + sqrt(a^2+b^2) = {need:.4f} m "
                                    f"from joint 1 at ({r.b:g}, 0), which cannot move")
            if np.linalg.norm(goal - c) <= ob.radius:
                raise ScenarioError("goal.position",
                                    f"{list(self.goal)} is inside obstacles[{i}]: it must be > radius = "
                                    f"{ob.radius:.4f} m from {list(ob.center)}")
        if self.obstacles:
            clear = geometry.body_clearance(q, r.a, r.b, self.centers, self.radii)
            j = int(np.argmin(clear))
            if clear[j] <= 0:
                raise ScenarioError("start.q",
                                    f"start pose touches obstacles[{j}] (clearance {clear[j]:.4g} m, must be > 0)")

    # -- views ------------------------------------------------------------
    @functools.cached_property
    def centers(self) -> np.ndarray:
        """Obstacle centres, shape (m, 2) [m] (computed once: do not modify)."""
        return np.array([o.center for o in self.obstacles], dtype=float).reshape(-1, 2)

    @functools.cached_property
    def radii(self) -> np.ndarray:
        """Obstacle radii, shape (m,) [m] (computed once: do not modify)."""
        return np.array([o.radius for o in self.obstacles], dtype=float)

    def with_robot(self, **changes: Any) -> Scenario:
        """Copy with robot fields changed.

        When the number of segments changes, the start pose keeps its shape:
        the absolute link angle ``theta(s)`` along the normalised arc length
        ``s`` is resampled at the new joints (a uniform curl stays a curl of
        the same total angle), clipped to the working limit.

        Raises:
            ScenarioError: The changed scenario is invalid (e.g. the goal is
                out of the new reach, or the new body touches an obstacle).
        """
        robot = replace(self.robot, **changes)
        start = self.start
        if robot.segments != self.robot.segments:
            start = resampled_start(self.start, robot.segments, robot.working_limit)
        return replace(self, robot=robot, start=start)

    def to_toml(self) -> str:
        """Serialise to the TOML file format (optional tables included)."""
        r = self.robot
        lines = [f"name = {toml_value(self.name)}", "", "[robot]", f"segments = {r.segments}",
                 f"a = {r.a!r}", f"b = {r.b!r}", f"stiffness = {r.stiffness!r}", f"preload = {r.preload!r}",
                 f"damping = {r.damping!r}", f"damping_ratio = {r.damping_ratio!r}", "", "[start]",
                 f"q = {toml_value(list(self.start))}", "", "[goal]",
                 f"position = {toml_value(list(self.goal))}"]
        for ob in self.obstacles:
            lines += ["", "[[obstacles]]", f"center = {toml_value(list(ob.center))}", f"radius = {ob.radius!r}"]
        if self.planner.values:
            lines += ["", "[planner]"] + [f"{k} = {toml_value(v)}" for k, v in self.planner.values]
        for key in ("render", "faults"):
            table = getattr(self, key)
            changed = {f.name: getattr(table, f.name) for f in fields(table)
                       if getattr(table, f.name) != f.default}
            if changed:
                lines += ["", f"[{key}]"] + [f"{k} = {toml_value(v)}" for k, v in changed.items()]
        return "\n".join(lines) + "\n"


def resampled_start(start: Any, segments: int, limit: float) -> tuple[float, ...]:
    """A start pose resampled to ``segments`` joints, keeping its shape (:meth:`Scenario.with_robot`).

    Args:
        start: Joint angles of the old chain [rad].
        segments: The new number of joints.
        limit: The new chain's working limit [rad]; the resampled angles are clipped to it.
    """
    theta = np.concatenate(([0.0], np.cumsum(np.asarray(start, dtype=float))))
    s_old = np.linspace(0.0, 1.0, len(theta))
    resampled = np.interp(np.linspace(0.0, 1.0, segments + 1), s_old, theta)
    return tuple(np.clip(np.diff(resampled), -limit, limit).tolist())


#: Optional tables: key in the file -> settings class (also the Scenario field).
TABLES: dict[str, Any] = {"planner": PlannerTable, "render": RenderSettings, "faults": FaultSettings}
