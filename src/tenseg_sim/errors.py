"""Exception hierarchy of tenseg-sim.

Every error a user can cause derives from :class:`TensegSimError`, so a script
(or the CLI) can catch one type and print one line.
"""

from __future__ import annotations


class TensegSimError(Exception):
    """Base class of every error raised by tenseg-sim on purpose."""


class ScenarioError(TensegSimError, ValueError):
    """A scenario (TOML file or keyword arguments) is invalid.

    Attributes:
        key: Dotted name of the offending field, e.g. ``robot.a``.
        detail: What is wrong with it and what is allowed.
        source: File the value came from (or ``--set`` for an override), if any.
    """

    def __init__(self, key: str, message: str, source: str | None = None) -> None:
        self.key = key
        self.detail = message
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{key}: {message}")


class StaticsError(TensegSimError, ValueError):
    """A joint target or rest-length command has no stable equilibrium."""


class PlanningError(TensegSimError):
    """The end-effector path planner cannot return a valid path."""


class SolverError(TensegSimError):
    """A redundancy-resolution step cannot be solved.

    Attributes:
        problem: The QP that failed, kept for debugging (may be ``None``).
    """

    def __init__(self, message: str, problem: object | None = None) -> None:
        self.problem = problem
        super().__init__(message)


class UnknownNameError(TensegSimError, KeyError):
    """A name (controller, solver, method, scenario) is not one of the choices."""

    def __init__(self, kind: str, name: str, choices: list[str]) -> None:
        self.kind = kind
        self.name = name
        self.choices = sorted(choices)
        super().__init__(f"unknown {kind} {name!r}; available: {', '.join(self.choices)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class RenderError(TensegSimError):
    """No offscreen OpenGL backend is usable."""


class OutputError(TensegSimError):
    """An output of a run (a file of its folder) could not be written; the others were."""
