"""The ``[faults]`` table of a scenario: how the simulated robot differs from the one the controller models.

Main types: :class:`FaultSettings` (``stiffness_scale``, ``stiffness_spread``, ``rest_length_error``,
``sensor_noise``, ``sensor_bias``, ``delay``, ``tendon_failure``, ``seed``), :class:`TendonFailure`
and the per-spring draws :class:`SpringFaults`. The controller keeps its nominal model and is told
only what a datasheet would say (:mod:`tenseg_sim.control.adaptation`); what each fault does to the
simulated robot is :mod:`tenseg_sim.sim.faults`. The table and the fault benchmark: the
documentation's *Faults* page (``docs/faults.md``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.validation import check_keys, check_number
from tenseg_sim.errors import ScenarioError, StaticsError
from tenseg_sim.robot import statics

#: Spring sides, in actuator order within a segment.
SIDES = ("left", "right")
#: What a failed tendon does: ``broken`` (no stiffness, no tension), ``stuck`` (its rest length
#: keeps the value it had when it failed).
MODES = ("broken", "stuck")
#: Largest sensor noise (standard deviation) and bias accepted [rad].
MAX_ANGLE_ERROR = 0.1
#: Largest delay accepted [s].
MAX_DELAY = 1.0


@dataclass(frozen=True)
class TendonFailure:
    """One spring fails at a given time.

    Attributes:
        segment: Segment of the spring, 1 .. n.
        side: ``left`` or ``right``.
        time: When it fails [s].
        mode: ``broken`` (zero stiffness and tension from then on) or ``stuck`` (its rest length
            stays at the value in force at ``time``, whatever is commanded).
    """

    segment: int
    side: str
    time: float
    mode: str = "broken"

    def __post_init__(self) -> None:
        check_number(self.segment, "faults.tendon_failure.segment", integer=True, minimum=1, strict=False)
        if self.side not in SIDES:
            raise ScenarioError("faults.tendon_failure.side", f"unknown {self.side!r}; allowed: {', '.join(SIDES)}")
        check_number(self.time, "faults.tendon_failure.time", minimum=0.0, strict=False)
        if self.mode not in MODES:
            raise ScenarioError("faults.tendon_failure.mode", f"unknown {self.mode!r}; allowed: {', '.join(MODES)}")

    @property
    def actuator(self) -> int:
        """Index of the failed spring's actuator (``u_1_left, u_1_right, ...``)."""
        return 2 * (self.segment - 1) + SIDES.index(self.side)

    @classmethod
    def from_dict(cls, table: Any) -> TendonFailure:
        """Validate a ``tendon_failure`` table (``segment``, ``side``, ``time``, optional ``mode``)."""
        check_keys(table, {f.name for f in fields(cls)}, {"segment", "side", "time"}, "faults.tendon_failure")
        return cls(**table)


@dataclass(frozen=True)
class SpringFaults:
    """The drawn per-spring values, in actuator order ``u_1_left, u_1_right, ...``.

    Attributes:
        stiffness: Factor of each spring's stiffness over the nominal one, shape (2n,).
        rest_length: Offset of each spring's rest length from its command, shape (2n,) [m].
    """

    stiffness: NDArray
    rest_length: NDArray


@dataclass(frozen=True)
class FaultSettings:
    """The ``[faults]`` table of a scenario (see the module docstring).

    Attributes:
        stiffness_scale: Factor of every simulated spring's stiffness over the nominal one (> 0).
        stiffness_spread: Each spring's factor is ``stiffness_scale`` times one drawn uniformly in
            ``[1 - s, 1 + s]``, ``0 <= s < 1``.
        rest_length_error: Each spring's rest length is its command plus an offset drawn uniformly
            in ``[-e, e]`` [m], ``e >= 0`` (below the preload's stretch, checked with the robot).
        sensor_noise: Standard deviation of the white Gaussian noise added to every measured joint
            angle at every control step [rad], in ``[0, 0.1]``.
        sensor_bias: Constant offset added to every measured joint angle [rad], ``|bias| <= 0.1``.
        delay: Every command reaches the springs this late [s], in ``[0, 1]``, rounded to whole
            physics steps.
        tendon_failure: A spring that fails during the run, or ``None``.
        seed: Seed of the per-spring draws and of the sensor noise (integer >= 0).
    """

    stiffness_scale: float = 1.0
    stiffness_spread: float = 0.0
    rest_length_error: float = 0.0
    sensor_noise: float = 0.0
    sensor_bias: float = 0.0
    delay: float = 0.0
    tendon_failure: TendonFailure | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        check_number(self.stiffness_scale, "faults.stiffness_scale", minimum=0.0)
        _check_range(self.stiffness_spread, "stiffness_spread", 0.0, 1.0, open_high=True)
        check_number(self.rest_length_error, "faults.rest_length_error", minimum=0.0, strict=False)
        _check_range(self.sensor_noise, "sensor_noise", 0.0, MAX_ANGLE_ERROR, " rad")
        _check_range(self.sensor_bias, "sensor_bias", -MAX_ANGLE_ERROR, MAX_ANGLE_ERROR, " rad")
        _check_range(self.delay, "delay", 0.0, MAX_DELAY, " s")
        if self.tendon_failure is not None and not isinstance(self.tendon_failure, TendonFailure):
            raise ScenarioError("faults.tendon_failure", "must be a table {segment, side, time, mode}, got "
                                                         f"{self.tendon_failure!r}")
        check_number(self.seed, "faults.seed", integer=True, minimum=0, strict=False)

    @classmethod
    def from_dict(cls, table: Any) -> FaultSettings:
        """Validate a ``[faults]`` table."""
        check_keys(table, {f.name for f in fields(cls)}, set(), "faults")
        values = dict(table)
        if "tendon_failure" in values:
            values["tendon_failure"] = TendonFailure.from_dict(values["tendon_failure"])
        return cls(**values)

    @property
    def active(self) -> bool:
        """Whether any fault is set (the seed alone is none)."""
        return any(getattr(self, f.name) != f.default for f in fields(self) if f.name != "seed")

    def check(self, robot) -> None:
        """The checks that need the robot: the failed segment exists, every spring still holds the preload.

        Args:
            robot: The :class:`tenseg_sim.config.scenario.Robot` the faults apply to.

        Raises:
            ScenarioError: The failed segment is beyond ``n``, the softest drawn spring is too soft for
                the preload, or the rest-length error reaches the preload's stretch ``P / k``.
        """
        failure = self.tendon_failure
        if failure is not None and failure.segment > robot.segments:
            raise ScenarioError("faults.tendon_failure.segment",
                                f"must be in [1, {robot.segments}] (robot.segments), got {failure.segment}")
        softest = self.stiffness_scale * (1.0 - self.stiffness_spread) * robot.stiffness
        try:
            statics.inverse([0.0, robot.working_limit, -robot.working_limit], robot.a, robot.b, softest,
                            robot.preload)
        except StaticsError as exc:
            raise ScenarioError("faults.stiffness_scale", f"the softest spring ({softest:g} N/m) cannot hold the "
                                                          f"preload: {exc}") from None
        stretch = robot.preload / (self.stiffness_scale * (1.0 + self.stiffness_spread) * robot.stiffness)
        if self.rest_length_error >= stretch:
            raise ScenarioError("faults.rest_length_error", f"must be below the stiffest spring's stretch at rest, "
                                                            f"preload / stiffness = {stretch:.4g} m, got "
                                                            f"{self.rest_length_error!r}")

    def draw(self, segments: int) -> SpringFaults:
        """The per-spring factors and offsets of this seed.

        The two draw from independent streams, so one magnitude's draws are the same unit draws
        scaled, whatever the other magnitudes are.
        """
        stiff, rest = (np.random.default_rng([self.seed, stream]) for stream in (0, 1))
        factors = self.stiffness_scale * (1.0 + self.stiffness_spread * stiff.uniform(-1.0, 1.0, 2 * segments))
        return SpringFaults(factors, self.rest_length_error * rest.uniform(-1.0, 1.0, 2 * segments))

    def to_dict(self) -> dict[str, Any]:
        """The table as plain data."""
        return asdict(self)


def _check_range(value: Any, key: str, low: float, high: float, unit: str = "", open_high: bool = False) -> None:
    """Refuse a ``faults.<key>`` outside ``[low, high]`` (``[low, high)`` if ``open_high``), naming the range."""
    check_number(value, f"faults.{key}")
    if value < low or value > high or (open_high and value == high):
        raise ScenarioError(f"faults.{key}", f"must be within [{low:g}, {high:g}{')' if open_high else ']'}{unit}, "
                                             f"got {value!r}")

