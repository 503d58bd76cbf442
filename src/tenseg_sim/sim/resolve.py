"""The one configuration step: a scenario, a preset and dotted overrides into validated values.

:func:`resolve` is what the CLI, sweeps, comparisons and the pytest plugin call before a run: it
reads the files, merges the overrides into their tables, validates each once, merges the two
``[planner]`` tables into the preset's (the scenario's explicitly set keys win), checks the names
that only the upper stages know (the strategy, the joint-space planners), and makes the one
searching check of a scenario, :meth:`~tenseg_sim.config.scenario.Scenario.check_reachable`, once.

Documentation: *The closed loop* (``docs/closed-loop.md``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from tenseg_sim.config import overrides as dotted
from tenseg_sim.config.loading import AnyScenario, load_scenario
from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.spatial_scenario import SpatialScenario
from tenseg_sim.control.controller import Controller
from tenseg_sim.errors import ScenarioError
from tenseg_sim.motion.strategy import strategy_class


def resolve(scenario: AnyScenario | str | Path, preset: Controller | str | Path | None = "global",
            overrides: Iterable[tuple[str, Any]] | Mapping[str, Any] = ()) -> tuple[AnyScenario, Controller | None]:
    """Resolve a run's configuration once.

    Args:
        scenario: A :class:`Scenario` or :class:`SpatialScenario`, a scenario file or a shipped scenario's name
            (either kind, :func:`~tenseg_sim.config.loading.load_scenario`).
        preset: A :class:`Controller`, a preset file or a shipped preset's name; ``None`` for
            commands without a controller (``tenseg-sim plan``: controller keys are refused).
        overrides: Dotted ``key = value`` pairs (``--set``, a sweep row), applied in order.

    Returns:
        ``(scenario, controller)``: validated, the controller's planner merged with the
        scenario's ``[planner]`` keys.

    Raises:
        ScenarioError: A malformed file, an unknown key, a bad value, an unknown strategy, or a
            goal that no clear configuration reaches.
        UnknownNameError: No such shipped scenario or preset.
    """
    sc = scenario if isinstance(scenario, (Scenario, SpatialScenario)) else load_scenario(scenario)
    ctl = preset if isinstance(preset, Controller) or preset is None else Controller.load(preset)
    pairs = list(overrides.items()) if isinstance(overrides, Mapping) else list(overrides)
    source = sc.source
    sc, ctl = dotted.apply(sc, ctl, pairs)
    if ctl is not None:
        try:
            if strategy_class(ctl.strategy.name).plans_motion:
                from tenseg_sim.motion.motion_planning import planner_named  # OMPL only where it is used

                for name in ctl.motion.planners:
                    planner_named(name)
        except ScenarioError as exc:
            raise dotted.blamed(exc, (key for key, _ in pairs), ctl.source) from None
        if isinstance(sc, Scenario):  # a spatial scenario has no [planner] table: the preset's margin plans
            ctl = replace(ctl, planner=ctl.planner_for(sc.planner))
    try:
        sc.check_reachable()
    except ScenarioError as exc:
        raise ScenarioError(exc.key, exc.detail, source) from None
    return sc, ctl
