"""Controller presets: named TOML files that fix the planner, the step's tasks, limits and solver, and the loop.

Main type: :class:`Controller` (tables of :mod:`tenseg_sim.config.settings` and a
:class:`~tenseg_sim.redundancy.Step`). Without ``[tasks]`` and ``[limits]`` tables the step is the
paper's. ``--controller NAME|FILE`` takes a shipped name or a path; shipped presets are looked up in
``$TENSEG_SIM_CONTROLLERS`` if set, else in the repository's ``controllers/`` folder (a source
checkout), else in the copy inside the package (``tenseg_sim/control/presets/``, made by ``make
presets``). The format and the shipped presets: the documentation's *Controllers* page
(``docs/controllers.md``).
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from tenseg_sim.config.scenario import Robot
from tenseg_sim.config.settings import (
    LoopSettings,
    MotionPlannerSettings,
    PlannerSettings,
    PlannerTable,
    StrategySettings,
    TrackingSettings,
    table_from_dict,
)
from tenseg_sim.config.validation import check_keys
from tenseg_sim.errors import ScenarioError, UnknownNameError
from tenseg_sim.redundancy import SOLVERS, Step

#: Tables of plain settings, by key.
TABLES = {"planner": PlannerSettings, "loop": LoopSettings, "tracking": TrackingSettings,
          "strategy": StrategySettings, "motion": MotionPlannerSettings}


#: The presets inside the package: a copy of the repository's ``controllers/`` (``make presets``).
PACKAGED_PRESETS = Path(__file__).resolve().parent / "presets"


def controller_dir() -> Path:
    """Folder of the shipped presets: ``$TENSEG_SIM_CONTROLLERS``, the repository's ``controllers/``, or the copy."""
    env = os.environ.get("TENSEG_SIM_CONTROLLERS")
    if env:
        return Path(env)
    repository = Path(__file__).resolve().parents[3] / "controllers"
    return repository if repository.is_dir() else PACKAGED_PRESETS


def available() -> list[str]:
    """Names of the shipped presets."""
    return sorted(p.stem for p in controller_dir().glob("*.toml"))


@dataclass(frozen=True)
class Controller:
    """A controller preset.

    Attributes:
        name: Preset name (recorded with every run).
        solver: Redundancy solver name.
        planner: Planner settings (a scenario's ``[planner]`` table overrides
            the fields it sets).
        step: Tasks and limits of the step QP.
        loop: Control-loop settings.
        tracking: Joint-level tracker settings.
        strategy: Which strategy drives the reference (``local``: the paper's method; ``global``).
        motion: The joint-space planner of the global strategy.
        description: One line for humans.
        source: File it was read from.
    """

    name: str
    solver: str = "daqp"
    planner: PlannerSettings = PlannerSettings()
    step: Step = Step()
    loop: LoopSettings = LoopSettings()
    tracking: TrackingSettings = TrackingSettings()
    strategy: StrategySettings = StrategySettings()
    motion: MotionPlannerSettings = MotionPlannerSettings()
    description: str = ""
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ScenarioError("solver", f"unknown {self.solver!r}; allowed: {', '.join(sorted(SOLVERS))}",
                                self.source)

    @classmethod
    def load(cls, name_or_path: str | Path) -> Controller:
        """Read a preset by shipped name or path.

        Raises:
            UnknownNameError: Not a file and not a shipped name (lists them).
            ScenarioError: Malformed or invalid preset.
        """
        path = Path(name_or_path)
        if not path.is_file():
            shipped = controller_dir() / f"{name_or_path}.toml"
            if not shipped.is_file():
                raise UnknownNameError("controller", str(name_or_path), available())
            path = shipped
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError("toml", f"malformed TOML: {exc}", str(path)) from None
        try:
            return cls.from_dict(data, str(path))
        except ScenarioError as exc:
            raise ScenarioError(exc.key, exc.detail, str(path)) from None

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str | None = None) -> Controller:
        """Build a preset from parsed TOML (unknown keys are errors)."""
        check_keys(data, {f.name for f in fields(cls)} - {"source", "step"} | {"tasks", "limits"}, set(), "")
        values = {k: (table_from_dict(TABLES[k], v, k) if k in TABLES else v) for k, v in data.items()
                  if k not in ("tasks", "limits")}
        values["step"] = Step.from_tables(data.get("tasks"), data.get("limits"))
        values.setdefault("name", Path(source).stem if source else "controller")
        return cls(**values, source=source)

    def override(self, key: str, value: Any) -> Controller:
        """A copy with one dotted field changed (:meth:`overridden`)."""
        return self.overridden([(key, value)])

    def overridden(self, pairs: Iterable[tuple[str, Any]]) -> Controller:
        """A copy with dotted fields changed, merged into the preset's tables first and validated once.

        ``planner.*``, ``loop.*``, ``tracking.*``, ``strategy.*`` and ``motion.*`` set a settings field;
        ``tasks.<name>.<key>`` and ``limits.<name>.<key>`` set a parameter of a task or limit (adding
        it if the step has none); ``solver`` picks the solver. Keys that constrain each other (such as
        ``loop.slow_error < loop.stop_error``) are checked on the merged table only.

        Raises:
            ScenarioError: Unknown table, field, task or limit, or a bad value.
        """
        tables = {k: {f.name: getattr(getattr(self, k), f.name) for f in fields(TABLES[k])} for k in TABLES}
        step, solver = self.step.to_dict(), self.solver
        for key, value in pairs:
            head, _, rest = key.partition(".")
            name, _, param = rest.partition(".")
            if head == "solver" and not rest:
                solver = value
            elif head in TABLES and rest:
                check_keys({rest: value}, set(tables[head]), set(), head)
                tables[head][rest] = value
            elif head in ("tasks", "limits") and name and param:
                step[head] = {**step[head], name: {**step[head].get(name, {}), param: value}}
            else:
                raise ScenarioError(key, "unknown field; set solver, planner.*, loop.*, tracking.*, strategy.*, "
                                         "motion.*, tasks.<name>.* or limits.<name>.*")
        settings = {k: table_from_dict(TABLES[k], v, k) for k, v in tables.items()}
        return replace(self, solver=solver, step=Step.from_dict(step), **settings)

    def with_margin(self, extra: float) -> Controller:
        """A copy keeping ``extra`` [m] more clearance: every limit's margin, the planner's and the motion planner's.

        Used for the clearance that sensor noise, bias and delay cost
        (:func:`tenseg_sim.control.estimation.uncertainty_margin`).
        """
        if extra == 0.0:
            return self
        limits = tuple(replace(lim, margin=lim.margin + extra) if hasattr(lim, "margin") else lim
                       for lim in self.step.limits)
        return replace(self, step=replace(self.step, limits=limits),
                       planner=replace(self.planner, margin=self.planner.margin + extra),
                       motion=replace(self.motion, margin=self.motion.margin + extra))

    def without_limit(self, name: str) -> Controller:
        """A copy whose step has no limit ``name`` (an ablation: ``[limits] name = false`` in a preset)."""
        return replace(self, step=replace(self.step, limits=tuple(lim for lim in self.step.limits if lim.name != name)))

    def resolved(self, robot: Robot) -> Controller:
        """A copy whose limits are computed for ``robot`` and this preset's tracker and loop (``Limit.resolved``)."""
        limits = tuple(lim.resolved(robot, self.tracking, self.loop) for lim in self.step.limits)
        return replace(self, step=replace(self.step, limits=limits))

    def slowed(self, factor: float) -> Controller:
        """A copy whose reference moves ``factor`` (<= 1) times as fast: ``loop.speed``, the step bound, the push-outs.

        The push-outs are the distance limits' ``recovery`` (per step, a speed too). Used with a
        derated tracking bandwidth (:func:`tenseg_sim.control.tracking.derated_bandwidth`), so that the
        tracking lag, which grows as speed over bandwidth, stays what it was; and for long chains
        (:func:`tenseg_sim.control.adaptation.held_back`).
        """
        if factor >= 1.0:
            return self
        limits = tuple(lim.slowed(factor) for lim in self.step.limits)
        return replace(self, step=replace(self.step, limits=limits),
                       loop=replace(self.loop, speed=self.loop.speed * factor))

    def planner_for(self, scenario_planner: PlannerTable) -> PlannerSettings:
        """The preset's planner with the keys a scenario's ``[planner]`` table sets (even to a default value)."""
        return scenario_planner.settings(self.planner)

    def to_dict(self) -> dict[str, Any]:
        """The preset as plain data (recorded in ``metrics.json``)."""
        return {"name": self.name, "solver": self.solver, "description": self.description,
                **{k: asdict(getattr(self, k)) for k in TABLES}, **self.step.to_dict()}

