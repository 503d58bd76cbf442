"""Optional tables of a scenario file, as typed, validated settings.

Each table is a frozen dataclass whose fields are the allowed keys; unknown
keys and bad values raise :class:`ScenarioError` naming ``table.key``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from tenseg_sim.errors import ScenarioError
from tenseg_sim.validation import check_keys, check_number

PLANNER_METHODS = ("exact", "coarse-to-fine", "naive")
SOLVER_NAMES = ("paper", "osqp", "daqp", "pinv")


def table_from_dict(cls: type, table: Any, name: str) -> Any:
    """Build the settings dataclass ``cls`` from a TOML table (its fields are the allowed keys)."""
    check_keys(table, {f.name for f in fields(cls)}, set(), name)
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in table.items()})


@dataclass(frozen=True)
class PlannerSettings:
    """The ``[planner]`` table: end-effector path planning (paper Section 3).

    Attributes:
        grid: ``(rows, cols)`` of the fine grid; columns run from start to goal.
        method: ``exact``, ``coarse-to-fine`` or ``naive``.
        margin: Clearance added to the paper's inflation ``sqrt(a^2+b^2)`` [m].
        width: Half-width of the grid across the start-goal line [m]; ``0``
            means the robot's reach ``2bn``.
        coarse: ``(rows, cols)`` of the coarse grid of coarse-to-fine; ``(0, 0)``
            means a tenth of the fine grid (at least 9 x 5).
        band: Rows searched on each side of the coarse path, in coarse row
            spacings (1: the coarse path's areas and their neighbours).
    """

    grid: tuple[int, int] = (201, 201)
    method: str = "exact"
    margin: float = 0.01
    width: float = 0.0
    coarse: tuple[int, int] = (0, 0)
    band: float = 1.0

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

    @classmethod
    def from_dict(cls, table: Any) -> PlannerSettings:
        """Validate a ``[planner]`` table."""
        return table_from_dict(cls, table, "planner")


@dataclass(frozen=True)
class StepSettings:
    """Parameters of one redundancy-resolution step (paper Section 4).

    Attributes:
        margin: Clearance added to ``d0_j = r_j + sqrt(a^2+b^2)`` [m].
        dq_max: Per-step bound ``|dq_i| <=`` this [rad].
        recovery: Largest push-out asked of a row already violated at the
            current pose, per step [m]; 0 asks only for no further approach.
        relax_weight: Weight ``W`` of ``W |J_e dq - dp|^2`` in the relaxed
            problem used when the end-effector equality is infeasible [1/m^2].
        horizon: Drift compensation of the rows: the approach the measured
            joint velocity will still make in this time is reserved [s].
    """

    margin: float = 0.01
    dq_max: float = 0.05
    recovery: float = 0.0005
    relax_weight: float = 1e6
    horizon: float = 0.2

    def __post_init__(self) -> None:
        check_number(self.margin, "step.margin", strict=False, minimum=0.0)
        check_number(self.dq_max, "step.dq_max", minimum=0.0)
        check_number(self.recovery, "step.recovery", strict=False, minimum=0.0)
        check_number(self.relax_weight, "step.relax_weight", minimum=0.0)
        check_number(self.horizon, "step.horizon", strict=False, minimum=0.0)


@dataclass(frozen=True)
class LoopSettings:
    """The closed control loop (the ``[loop]`` table of a controller preset).

    Attributes:
        rate: Control rate [Hz]; the physics runs ``1 / (rate * timestep)``
            steps per control step.
        ee_step: Arc-length spacing of the resampled path the loop follows [m].
        lookahead: The path target advances once the end effector is within
            this distance of it, and each step asks for at most this
            end-effector displacement [m]; with the robot's lag it sets the
            speed.
        goal_tolerance: Success radius about the goal [m].
        settle_speed: Success also needs every joint slower than this [rad/s].
        stall_time: Stop when the target has not advanced and the goal
            distance has not shrunk for this long [s].
        timeout: Stop after this much simulated time [s].
        hold_time: After a stop, hold the shape (commands for the measured
            pose) for this long, still checking contacts [s].
    """

    rate: float = 100.0
    ee_step: float = 0.002
    lookahead: float = 0.03
    goal_tolerance: float = 0.005
    settle_speed: float = 0.05
    stall_time: float = 2.0
    timeout: float = 60.0
    hold_time: float = 0.5

    def __post_init__(self) -> None:
        for key in ("rate", "ee_step", "lookahead", "goal_tolerance", "settle_speed", "stall_time", "timeout"):
            check_number(getattr(self, key), f"loop.{key}", minimum=0.0)
        check_number(self.hold_time, "loop.hold_time", strict=False, minimum=0.0)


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
