"""Common interface of the constraints (limits) of the step QP.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

import abc
from dataclasses import asdict, dataclass, replace
from typing import Any, ClassVar

from numpy.typing import NDArray

from tenseg_sim.config.scenario import Robot
from tenseg_sim.config.settings import LoopSettings, TrackingSettings
from tenseg_sim.config.validation import check_number
from tenseg_sim.errors import ScenarioError
from tenseg_sim.redundancy.state import StepState


class Limit(abc.ABC):  # noqa: B024 - every method has a default: a limit overrides what it needs
    """A set of constraints on ``dq``: box bounds (:meth:`bounds`) and/or rows ``G dq >= h`` (:meth:`rows`).

    Box limits tighten ``lb, ub`` in place; every box limit is applied before any row limit, so
    that rows can use the final box (for instance to leave out rows that cannot become
    active). A row limit writes at most :meth:`size` rows, each with a stable key in
    ``[0, size)`` (its slot in the QP is the limit's offset plus the key) and the joint it
    belongs to. A limit whose rows linearise a nonlinear distance gives its exact values by
    key (:meth:`gaps`), which the reference uses to check every step. Subclasses are frozen
    dataclasses of their parameters with a registry ``name``; the built-in ones also name the
    compiled kernel that assembles them (:meth:`compiled`), so that the whole QP of a step is
    written in one compiled call.
    """

    name: ClassVar[str] = ""
    #: What its rows keep the body from, for a stopped run's diagnosis: ``"obstacles"``, ``"links"``,
    #: ``"springs"`` (a snap-through) or ``""``.
    guards: ClassVar[str] = ""

    def slowed(self, factor: float) -> Limit:
        """This limit for a reference ``factor`` (<= 1) times as fast: its per-step speeds scaled (default: none)."""
        return self

    def resolved(self, robot: Robot, tracking: TrackingSettings, loop: LoopSettings) -> Limit:
        """This limit for a run's robot and the preset's ``[tracking]`` and ``[loop]`` (default: itself).

        A limit computed from what the run declares (the springs, the tension range, the period:
        :class:`~tenseg_sim.redundancy.limits.AuthorityLimit`) takes it here
        (:meth:`tenseg_sim.control.controller.Controller.resolved`).
        """
        return self

    def describe(self, key: int, n: int, m: int) -> tuple[str, str]:
        """What row ``key`` keeps apart, for ``n`` joints and ``m`` obstacles: ``(what, which part)``."""
        return f"row {key}", ""

    def bounds(self, state: StepState, lb: NDArray, ub: NDArray) -> None:  # noqa: B027 - box limits override
        """Tighten the box ``lb <= dq <= ub`` in place [rad]."""

    def size(self, n: int, m: int) -> int:
        """Largest number of rows for ``n`` joints and ``m`` obstacles (the slots this limit owns)."""
        return 0

    def rows(self, state: StepState, lb: NDArray, ub: NDArray, G: NDArray, h: NDArray, keys: NDArray,
             groups: NDArray, activation: bool) -> int:
        """Write rows ``G dq >= h`` with their keys and joints into the given buffers; return how many."""
        return 0

    def gaps(self, state: StepState) -> NDArray | None:
        """Exact values of the linearised constraints by key, ``>= 0`` meaning satisfied [m]; ``None`` if linear."""
        return None

    def compiled(self, n: int, a: float, b: float) -> tuple[int, NDArray] | None:
        """``(code, parameters)`` of this limit in the compiled assembly (:mod:`tenseg_sim.redundancy.assembly`).

        ``None`` (the default) assembles it through :meth:`bounds` and :meth:`rows` instead, which
        is how a limit written in Python alone takes part.
        """
        return None

    def to_dict(self) -> dict[str, Any]:
        """The limit's parameters (recorded with every run)."""
        return asdict(self)  # type: ignore[call-overload]


def check_gain(value: float, name: str) -> float:
    """A damper gain in (0, 1] (the fraction of its gap a row or bound lets one step close)."""
    if not 0.0 < check_number(value, name) <= 1.0:
        raise ScenarioError(name, f"must be in (0, 1] (a fraction of the gap per step), got {value!r}")
    return float(value)


@dataclass(frozen=True)
class DistanceLimit(Limit):
    """Rows that keep a distance at or above a margin: the common parameters of the distance limits.

    Attributes:
        margin: The distance kept (its meaning is the subclass's) [m].
        recovery: Largest push-out asked of a row violated at the current pose, per step [m];
            0 asks only for no further approach.
        gain: Fraction of its gap a clear row lets one step close, in (0, 1]; 1 is the paper's row
            (the whole gap), less a velocity damper (:mod:`~tenseg_sim.redundancy.limits.obstacle_distance`).
    """

    margin: float = 0.01
    recovery: float = 0.0002
    gain: float = 1.0

    def __post_init__(self) -> None:
        for key in ("margin", "recovery"):
            check_number(getattr(self, key), f"limits.{self.name}.{key}", strict=False, minimum=0.0)
        check_gain(self.gain, f"limits.{self.name}.gain")

    def slowed(self, factor: float) -> DistanceLimit:
        """The push-out ``recovery`` (a speed: metres per step) scaled by ``factor``."""
        return replace(self, recovery=self.recovery * factor)
