"""Constraints of the step QP, one class per module, registered by name.

A new limit is one new class (a frozen dataclass subclassing :class:`Limit`) passed to
:func:`register_limit`; presets then name it in a ``[limits.<name>]`` table.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from tenseg_sim.errors import UnknownNameError
from tenseg_sim.redundancy.limits.authority import AuthorityLimit as AuthorityLimit
from tenseg_sim.redundancy.limits.base import Limit as Limit
from tenseg_sim.redundancy.limits.joint_working import JointWorkingLimit as JointWorkingLimit
from tenseg_sim.redundancy.limits.obstacle_clearance import ObstacleClearance as ObstacleClearance
from tenseg_sim.redundancy.limits.obstacle_distance import ObstacleDistance as ObstacleDistance
from tenseg_sim.redundancy.limits.self_distance import SelfDistance as SelfDistance
from tenseg_sim.redundancy.limits.step_bound import StepBound as StepBound

#: Registered limits by name.
LIMITS: dict[str, type[Limit]] = {}


def register_limit(cls: type[Limit]) -> type[Limit]:
    """Register a limit class under its ``name`` (usable as a decorator)."""
    LIMITS[cls.name] = cls
    return cls


def limit_class(name: str) -> type[Limit]:
    """The registered limit ``name``.

    Raises:
        UnknownNameError: Not registered (lists the choices).
    """
    if name not in LIMITS:
        raise UnknownNameError("limit", name, list(LIMITS))
    return LIMITS[name]


for _cls in (JointWorkingLimit, StepBound, ObstacleDistance, ObstacleClearance, SelfDistance, AuthorityLimit):
    register_limit(_cls)
