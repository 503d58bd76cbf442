"""What the planar and the spatial scenario files share: finding and parsing the file, the keys both have.

:class:`ScenarioFile` is the base of :class:`~tenseg_sim.config.scenario.Scenario` and
:class:`~tenseg_sim.config.spatial_scenario.SpatialScenario`: construction fills the straight start
and validates, :meth:`ScenarioFile.load` reads a file or a shipped name, :meth:`ScenarioFile.from_dict`
names the file in every error. :func:`common_keys` reads the keys both formats have (``name``,
``start.q``, ``goal.position``, the ``[[obstacles]]`` array).

Documentation: *Scenarios* (``docs/scenarios.md``).
"""

from __future__ import annotations

import abc
import tomllib
from pathlib import Path
from typing import Any, Self

import numpy as np

from tenseg_sim.config.validation import check_keys, table_vector
from tenseg_sim.errors import ScenarioError

#: The shipped scenarios (``<name>.toml``), planar and spatial.
SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


def shipped() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def read(path: str | Path) -> tuple[dict, str]:
    """The parsed TOML of a scenario file, or of a shipped scenario by name, and the file's path.

    Raises:
        ScenarioError: The file is missing, a folder or malformed.
    """
    p = Path(path)
    if not p.exists() and (SCENARIO_DIR / f"{path}.toml").exists():
        p = SCENARIO_DIR / f"{path}.toml"
    try:
        return tomllib.loads(p.read_text()), str(p)
    except FileNotFoundError:
        raise ScenarioError("file", f"no such file {str(p)!r}; shipped: {', '.join(shipped())}") from None
    except IsADirectoryError:
        raise ScenarioError("file", f"{str(p)!r} is a folder; give a scenario file (TOML) or a shipped name: "
                                    f"{', '.join(shipped())}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError("toml", f"malformed TOML: {exc}", str(p)) from None


def common_keys(data: dict, source: str | None, segments: int, dims: int
                ) -> tuple[str, tuple[float, ...], tuple[float, ...], list]:
    """The keys both formats share, checked: ``name``, ``start.q``, ``goal.position``, ``[[obstacles]]``.

    Args:
        data: The parsed file (its top-level keys already checked).
        source: The file's path, whose stem is the default name.
        segments: Number of joints, the length of ``start.q``.
        dims: Length of ``goal.position`` (2 planar, 3 spatial).

    Returns:
        ``(name, start, goal, obstacle_tables)``; ``start`` is ``()`` where the file has none.
    """
    name = data.get("name", Path(source).stem if source else "scenario")
    if not isinstance(name, str) or not name:
        raise ScenarioError("name", f"must be a non-empty string, got {name!r}")
    st = check_keys(data.get("start", {}), {"q"}, set(), "start")
    start = table_vector(st, "q", "start.", segments) if "q" in st else ()
    gt = check_keys(data["goal"], {"position"}, {"position"}, "goal")
    goal = table_vector(gt, "position", "goal.", dims)
    obstacles = data.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise ScenarioError("obstacles", "must be an array of tables ([[obstacles]])")
    return name, start, goal, obstacles


class ScenarioFile(abc.ABC):
    """Base of both scenario kinds, frozen dataclasses with ``robot`` and ``start`` fields.

    A subclass defines ``_from_dict(data, source)`` (build from parsed TOML) and ``_validate()``
    (the cheap checks made at construction).
    """

    robot: Any
    start: tuple[float, ...]
    goal: tuple[float, ...]

    def __post_init__(self) -> None:
        if not self.start:
            object.__setattr__(self, "start", (0.0,) * self.robot.segments)
        self._validate()

    @abc.abstractmethod
    def _validate(self) -> None:
        """Raise a :class:`ScenarioError` where the scenario is invalid (cheap checks only)."""

    def _start_and_goal(self) -> tuple[np.ndarray, np.ndarray]:
        """The start pose [rad] and the goal [m] as arrays, checked: length, working limit, reach, base.

        Raises:
            ScenarioError: ``start.q`` or ``goal.position`` out of its range, naming the range.
        """
        r = self.robot
        if len(self.start) != r.segments:
            raise ScenarioError("start.q", f"must have length robot.segments = {r.segments}, got {len(self.start)}")
        q = np.asarray(self.start, dtype=float)
        lim = r.working_limit
        if not np.all(np.isfinite(q)) or np.any(np.abs(q) > lim):
            raise ScenarioError("start.q",
                                f"every angle must lie in [-{lim:.4f}, {lim:.4f}] rad, got {list(self.start)}")
        goal = np.asarray(self.goal, dtype=float)
        if not np.isfinite(goal).all() or np.linalg.norm(goal) > r.reach:
            raise ScenarioError("goal.position",
                                f"{list(self.goal)} is beyond the reach: |goal| must be <= 2*b*n = {r.reach:.4f} m")
        if np.linalg.norm(goal) <= r.b:
            raise ScenarioError("goal.position",
                                f"{list(self.goal)} is on the fixed base: |goal| must be > b = {r.b:.4f} m")
        return q, goal

    @classmethod
    @abc.abstractmethod
    def _from_dict(cls, data: dict, source: str | None) -> Self:
        """Build the scenario from parsed TOML (no file named in the errors)."""

    @classmethod
    def load(cls, path: str | Path) -> Self:
        """Read a scenario file (TOML), or a shipped scenario by name: :func:`read`, then :meth:`from_dict`.

        Raises:
            ScenarioError: The file is missing, a folder, malformed or invalid.
        """
        return cls.from_dict(*read(path))

    @classmethod
    def from_dict(cls, data: dict, source: str | None = None) -> Self:
        """Build a scenario from parsed TOML.

        Raises:
            ScenarioError: Unknown, missing or invalid fields (naming the file, if ``source``).
        """
        try:
            return cls._from_dict(data, source)
        except ScenarioError as exc:
            if exc.source is None and source is not None:
                raise ScenarioError(exc.key, exc.detail, source) from None
            raise
