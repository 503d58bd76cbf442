"""Objective terms of the step QP, one class per module, registered by name.

A new task is one new class (a frozen dataclass subclassing :class:`Task`) passed to
:func:`register_task`; presets then name it in a ``[tasks.<name>]`` table.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from tenseg_sim.errors import UnknownNameError
from tenseg_sim.redundancy.tasks.base import Task as Task
from tenseg_sim.redundancy.tasks.end_effector import EndEffector as EndEffector
from tenseg_sim.redundancy.tasks.joint_target import JointTarget as JointTarget
from tenseg_sim.redundancy.tasks.minimum_motion import MinimumMotion as MinimumMotion
from tenseg_sim.redundancy.tasks.posture import Posture as Posture
from tenseg_sim.redundancy.tasks.singularity import SingularityEscape as SingularityEscape

#: Registered tasks by name.
TASKS: dict[str, type[Task]] = {}


def register_task(cls: type[Task]) -> type[Task]:
    """Register a task class under its ``name`` (usable as a decorator)."""
    TASKS[cls.name] = cls
    return cls


def task_class(name: str) -> type[Task]:
    """The registered task ``name``.

    Raises:
        UnknownNameError: Not registered (lists the choices).
    """
    if name not in TASKS:
        raise UnknownNameError("task", name, list(TASKS))
    return TASKS[name]


for _cls in (MinimumMotion, EndEffector, Posture, JointTarget, SingularityEscape):
    register_task(_cls)
