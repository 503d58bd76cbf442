"""Optional tables of a scenario file, as typed, validated settings.

Each table is a frozen dataclass whose fields are the allowed keys; unknown
keys and bad values raise :class:`ScenarioError` naming ``table.key``.

Documentation: *Controllers* (``docs/controllers.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

from tenseg_sim.config.validation import check_keys, check_number
from tenseg_sim.errors import ScenarioError

PLANNER_METHODS = ("exact", "coarse-to-fine", "naive", "visibility")
#: What the goal test allows for rounding [m]: far above the rounding of a distance through the forward
#: kinematics (about ``2n`` terms of at most ``2bn`` in double precision: 1e-14 m for 50 segments of 0.1 m)
#: and far below anything physical (MuJoCo's contact margin, a sensor's noise).
GOAL_ROUNDING = 1e-9


def within(distance: float, tolerance: float) -> bool:
    """Whether a distance lies within a tolerance: the closed ball, ``distance <= tolerance + GOAL_ROUNDING``.

    A goal exactly at ``goal_tolerance`` counts as reached whatever the last bit of its computed
    distance (0.0050000000000000044 m against 0.005 m).

    Args:
        distance: The distance [m].
        tolerance: The tolerance [m].
    """
    return distance <= tolerance + GOAL_ROUNDING


def table_from_dict(cls: type, table: Any, name: str) -> Any:
    """Build the settings dataclass ``cls`` from a TOML table (its fields are the allowed keys)."""
    check_keys(table, {f.name for f in fields(cls)}, set(), name)
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in table.items()})


@dataclass(frozen=True)
class PlannerSettings:
    """The ``[planner]`` table: end-effector path planning (paper Section 3).

    Attributes:
        grid: ``(rows, cols)`` of the fine grid; columns run from start to goal.
        method: ``exact``, ``coarse-to-fine`` or ``naive`` (the paper's monotone
            grid DP), or ``visibility`` (exact shortest path in any direction).
        margin: Clearance added to the paper's inflation ``sqrt(a^2+b^2)`` [m].
        width: Half-width of the grid across the start-goal line [m]; ``0``
            means the robot's reach ``2bn``.
        coarse: ``(rows, cols)`` of the coarse grid of coarse-to-fine; ``(0, 0)``
            means a tenth of the fine grid (at least 9 x 5).
        band: Rows searched on each side of the coarse path, in coarse row
            spacings (1: the coarse path's areas and their neighbours).
        fallback: Where a grid method finds no monotone path, plan with
            ``visibility`` instead (``false``: raise, as the paper's planner).
    """

    grid: tuple[int, int] = (201, 201)
    method: str = "exact"
    margin: float = 0.01
    width: float = 0.0
    coarse: tuple[int, int] = (0, 0)
    band: float = 1.0
    fallback: bool = True

    def __post_init__(self) -> None:
        for key, minimum in (("grid", (3, 2)), ("coarse", (0, 0))):
            value = getattr(self, key)
            if not isinstance(value, tuple) or len(value) != 2:
                raise ScenarioError(f"planner.{key}", f"must be [rows, cols], got {value!r}")
            for v, lo, what in zip(value, minimum, ("rows", "cols"), strict=True):
                check_number(v, f"planner.{key}", integer=True, minimum=lo, strict=False)
                if key == "grid" and v < lo:
                    raise ScenarioError("planner.grid", f"{what} must be >= {lo}, got {v}")
        if self.coarse != (0, 0) and (self.coarse[0] < 3 or self.coarse[1] < 2):
            raise ScenarioError("planner.coarse", f"must be [0, 0] or at least [3, 2], got {list(self.coarse)}")
        if self.method not in PLANNER_METHODS:
            raise ScenarioError("planner.method", f"unknown {self.method!r}; allowed: {', '.join(PLANNER_METHODS)}")
        check_number(self.margin, "planner.margin", strict=False, minimum=0.0)
        check_number(self.width, "planner.width", strict=False, minimum=0.0)
        check_number(self.band, "planner.band", minimum=0.0)
        if not isinstance(self.fallback, bool):
            raise ScenarioError("planner.fallback", f"must be true or false, got {self.fallback!r}")

    @classmethod
    def from_dict(cls, table: Any) -> PlannerSettings:
        """Validate a ``[planner]`` table."""
        return table_from_dict(cls, table, "planner")


@dataclass(frozen=True)
class PlannerTable:
    """The ``[planner]`` keys a scenario sets explicitly; a key it leaves unset stays the preset's.

    A scenario's table is not a full :class:`PlannerSettings`: ``fallback = true`` in a scenario
    must win over a preset's ``fallback = false`` although ``true`` is the default, so the table
    keeps which keys were set, not only their values.

    Attributes:
        values: ``(key, value)`` pairs, sorted by key; validated as :class:`PlannerSettings` fields.
    """

    values: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        self.settings()  # validates the keys and values

    @classmethod
    def from_dict(cls, table: Any) -> PlannerTable:
        """Validate a ``[planner]`` table of a scenario (only the keys it sets)."""
        check_keys(table, {f.name for f in fields(PlannerSettings)}, set(), "planner")
        return cls(tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in table.items())))

    def settings(self, base: PlannerSettings | None = None) -> PlannerSettings:
        """``base`` (default: the defaults) with the keys this table sets."""
        return replace(base or PlannerSettings(), **dict(self.values))

    def set(self, key: str, value: Any) -> PlannerTable:
        """A copy with ``key`` set to ``value`` (validated)."""
        return PlannerTable.from_dict({**dict(self.values), key: value})


@dataclass(frozen=True)
class LoopSettings:
    """The closed control loop (the ``[loop]`` table of a controller preset).

    Attributes:
        rate: Control rate [Hz]; the physics runs ``1 / (rate * timestep)``
            steps per control step.
        ee_step: Arc-length spacing of the resampled path the loop follows [m].
        speed: Top speed of the reference end effector along the path [m/s].
        accel: Its acceleration and braking [m/s^2].
        lookahead: The reference end effector is steered towards the path
            point this far ahead of it [m].
        goal_tolerance: Success radius about the goal [m].
        settle_speed: Success also needs every joint slower than this [rad/s].
        stall_time: Stop when neither the reference has advanced along the
            path nor the body's distance to the goal has shrunk for this long [s].
        time_factor: The time budget is ``time_factor`` times the expected
            motion time (planned length over ``speed``) plus ``time_margin``.
        time_margin: Added to the time budget [s].
        timeout: Hard cap on the simulated time, 0 for none [s].
        hold_time: After a stop, hold the reference for this long, still
            checking contacts [s].
        slow_error: Share of its clearance (at most the obstacle margin) that a
            link's tracking error (the largest distance of a point of the
            link from where the reference puts it) may take before the
            reference slows down.
        stop_error: Share at which the reference stops advancing.
        fault_error: Share that stops the run (a fault); below 1, so that
            the body never reaches an obstacle.
    """

    rate: float = 100.0
    ee_step: float = 0.002
    speed: float = 0.1
    accel: float = 0.2
    lookahead: float = 0.01
    goal_tolerance: float = 0.005
    settle_speed: float = 0.05
    stall_time: float = 2.0
    time_factor: float = 3.0
    time_margin: float = 5.0
    timeout: float = 0.0
    hold_time: float = 0.5
    slow_error: float = 0.25
    stop_error: float = 0.5
    fault_error: float = 0.9

    def __post_init__(self) -> None:
        for key in ("rate", "ee_step", "speed", "accel", "lookahead", "goal_tolerance", "settle_speed", "stall_time",
                    "time_factor"):
            check_number(getattr(self, key), f"loop.{key}", minimum=0.0)
        for key in ("time_margin", "timeout", "hold_time"):
            check_number(getattr(self, key), f"loop.{key}", strict=False, minimum=0.0)
        for key in ("slow_error", "stop_error", "fault_error"):
            check_number(getattr(self, key), f"loop.{key}", minimum=0.0)
        if not self.slow_error < self.stop_error < self.fault_error < 1.0:
            raise ScenarioError("loop.slow_error", "must satisfy slow_error < stop_error < fault_error < 1, got "
                                f"{self.slow_error:g}, {self.stop_error:g}, {self.fault_error:g}")

    def within_goal(self, distance: float) -> bool:
        """Whether an end effector ``distance`` [m] from the goal is within ``goal_tolerance`` (:func:`within`)."""
        return within(distance, self.goal_tolerance)


@dataclass(frozen=True)
class TrackingSettings:
    """The joint-level tracker (the ``[tracking]`` table of a controller preset).

    Attributes:
        bandwidth: Closed-loop bandwidth ``w`` of the computed-torque tracker [rad/s].
        min_tension: Smallest spring tension commanded, as a fraction of the preload.
        max_tension: Largest spring tension commanded, as a fraction of the preload.
        integral_time: Integral time ``T_i`` of the tracker's integral action [s], used when the
            scenario has faults; 0 for none (:mod:`tenseg_sim.control.tracking`).
        velocity_cutoff: Cutoff [Hz] of the low-pass whose noise and lag the margins, the settle tests
            and the derated bandwidth budget for the state estimate when the scenario has faults
            (:mod:`tenseg_sim.control.estimation`; the Kalman filter leaves less; without faults the
            loop reads the exact state).
        stiffness_uncertainty: Declared bound ``s`` of each spring's stiffness error, a fraction of the
            nominal (within ``[1 - s, 1 + s]``): the process noise of the Kalman filter used when the
            scenario has faults (:mod:`tenseg_sim.control.kalman`), in [0, 1).
        authority: Share of each hinge's restoring torque that a change of the reference's
            increment may demand (:mod:`tenseg_sim.control.governor`), in [0, 1]; 0 turns the governor off.
    """

    bandwidth: float = 12.0
    min_tension: float = 0.1
    max_tension: float = 3.0
    integral_time: float = 0.5
    velocity_cutoff: float = 5.0
    stiffness_uncertainty: float = 0.4
    authority: float = 0.5

    def __post_init__(self) -> None:
        check_number(self.bandwidth, "tracking.bandwidth", minimum=0.0)
        check_number(self.min_tension, "tracking.min_tension", minimum=0.0)
        check_number(self.max_tension, "tracking.max_tension", minimum=1.0)
        check_number(self.integral_time, "tracking.integral_time", minimum=0.0, strict=False)
        check_number(self.velocity_cutoff, "tracking.velocity_cutoff", minimum=0.0)
        if not 0.0 <= check_number(self.stiffness_uncertainty, "tracking.stiffness_uncertainty") < 1.0:
            raise ScenarioError("tracking.stiffness_uncertainty", f"must be in [0, 1) (a fraction of the stiffness), "
                                                                  f"got {self.stiffness_uncertainty!r}")
        if not 0.0 <= check_number(self.authority, "tracking.authority") <= 1.0:
            raise ScenarioError("tracking.authority", f"must be in [0, 1] (a share of the restoring torque), got "
                                                      f"{self.authority!r}")
        if self.min_tension >= 1.0:
            raise ScenarioError("tracking.min_tension", f"must be < 1 (a fraction of the preload), got "
                                                        f"{self.min_tension!r}")


@dataclass(frozen=True)
class StrategySettings:
    """The ``[strategy]`` table of a preset (see :mod:`tenseg_sim.motion.strategy`).

    Attributes:
        name: A registered strategy: ``local`` (the paper's method) or ``global``.
        replans: Joint-space plans allowed after the first one (``global``).
    """

    name: str = "local"
    replans: int = 3

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ScenarioError("strategy.name", f"must be a string, got {self.name!r}")
        check_number(self.replans, "strategy.replans", integer=True, minimum=0, strict=False)


@dataclass(frozen=True)
class MotionPlannerSettings:
    """The joint-space planner of the global strategy (the ``[motion]`` table of a preset).

    Every budget counts work, so that a plan's outcome is a function of the scenario, the preset and
    ``seed`` (:mod:`tenseg_sim.motion.budget`); wall time enters only as ``wall_cap``.

    Attributes:
        planners: The joint-space planners tried in turn, by registered name
            (:data:`tenseg_sim.motion.motion_planning.PLANNERS`: ``tip-following``, the OMPL planners
            ``rrtconnect``, ``bkpiece``, ``kpiece``, ``bitstar``, and ``gate-passing``, planar only);
            the names are checked by :func:`tenseg_sim.sim.resolve.resolve`, which knows the registry.
            By default tip-following (no sampling: the distal body slides along the tip's own path),
            and OMPL's RRT-Connect where it fails; the ``global`` preset tries gate passing last.
        motions: Work budget of the first OMPL search: motions checked [-].
        attempts: Searches towards the first ``goals`` goal configurations, each from fresh
            trees with ``growth`` times the previous one's budget (sampling planners' work has
            heavy tails: a restart from fresh trees can succeed where the first search got
            stuck); when all fail, one more restart, ``growth`` times larger again, also heads
            for ``goals`` further configurations (:mod:`tenseg_sim.motion.motion_planning`).
        growth: Budget factor from one search to the next.
        simplify: Work budget of OMPL's shortcutting: motions checked [-].
        margin: Clearance the plan keeps from obstacles and between non-adjacent links at its
            checked states [m] (at least half of it in between).
        goals: Goal configurations the first searches head for, and how many more the last one adds.
        tip_steps: Work budget of tip-following: advances of the tip (one least-squares solve each,
            halved advances included) [-].
        wall_cap: Outer wall-time cap of one plan, all its planners together [s]: a guard against a
            stuck machine, far above what the budgets take; when it ends a search the error says so.
        seed: Seed of the plan's random draws (OMPL's sampler and shortcutting, the goal
            configurations' random starts), combined with the scenario, the preset and the plan's
            index (:func:`tenseg_sim.motion.budget.plan_seed`); an integer >= 0.
    """

    planners: tuple[str, ...] = ("tip-following", "rrtconnect")
    motions: int = 2000
    attempts: int = 3
    growth: float = 3.0
    simplify: int = 500
    margin: float = 0.015
    goals: int = 4
    tip_steps: int = 500
    wall_cap: float = 600.0
    seed: int = 0

    def __post_init__(self) -> None:
        planners = self.planners
        if not isinstance(planners, tuple) or not planners or not all(isinstance(p, str) for p in planners):
            raise ScenarioError("motion.planners", f"must be a non-empty list of planner names, got {planners!r}")
        for key in ("margin", "wall_cap"):
            check_number(getattr(self, key), f"motion.{key}", minimum=0.0)
        for key in ("motions", "goals", "tip_steps"):
            check_number(getattr(self, key), f"motion.{key}", integer=True, minimum=0)
        for key in ("simplify", "seed"):
            check_number(getattr(self, key), f"motion.{key}", integer=True, minimum=0, strict=False)
        check_number(self.attempts, "motion.attempts", integer=True, minimum=1, strict=False)
        check_number(self.growth, "motion.growth", minimum=1.0, strict=False)


@dataclass(frozen=True)
class RenderSettings:
    """Video settings (the ``[render]`` table of a scenario, or CLI flags).

    Attributes:
        width: Frame width [px], even, at most 1920.
        height: Frame height [px], even, at most 1080.
        fps: Frames per second of the video [1/s].
    """

    width: int = 640
    height: int = 480
    fps: int = 30

    def __post_init__(self) -> None:
        for key in ("width", "height"):
            check_number(getattr(self, key), f"render.{key}", integer=True, minimum=0.0)
            if getattr(self, key) % 2:
                raise ScenarioError(f"render.{key}", f"must be even (H.264), got {getattr(self, key)}")
        check_number(self.fps, "render.fps", integer=True, minimum=0.0)
        if self.width > 1920 or self.height > 1080:
            raise ScenarioError("render", f"frame must be at most 1920x1080 (the offscreen buffer), got "
                                          f"{self.width}x{self.height}")

    @classmethod
    def from_dict(cls, table: Any) -> RenderSettings:
        """Validate a ``[render]`` table."""
        return table_from_dict(cls, table, "render")
