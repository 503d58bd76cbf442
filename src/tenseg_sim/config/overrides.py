"""Dotted overrides of a scenario and a controller preset (``--set key=value``, sweep ``[vary]`` keys).

Every key is validated as the TOML files are:

- ``robot.<field>`` (``segments`` keeps the start shape, see :meth:`Scenario.with_robot`),
  ``start.q``, ``goal.position``, ``obstacles`` (an array of ``{center, radius}`` tables),
  ``name``, ``render.<field>`` and ``faults.<field>`` (``faults.tendon_failure`` takes an inline
  table, ``faults.tendon_failure.<field>`` one of its fields) change the scenario;
- ``solver``, ``loop.*``, ``tracking.*``, ``tasks.<name>.*`` and ``limits.<name>.*`` change
  the controller (:meth:`tenseg_sim.control.controller.Controller.override`);
- ``planner.<field>`` changes both the scenario's ``[planner]`` table and the preset's, so it
  wins over either.

``segments`` is accepted as a short form of ``robot.segments``.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable
from dataclasses import fields
from typing import Any

from tenseg_sim.errors import ScenarioError

#: Keys of the scenario file that an override may set, as table -> fields (``None``: any field of the table).
SCENARIO_KEYS = {"start": {"q"}, "goal": {"position"}, "render": None, "planner": None, "faults": None}
#: Top-level scenario keys an override may set.
SCENARIO_TOP = ("name", "obstacles")
#: Prefixes of controller fields.
CONTROLLER_PREFIXES = ("loop.", "tracking.", "strategy.", "motion.", "tasks.", "limits.")
ALLOWED = ("robot.*, start.q, goal.position, obstacles, name, render.*, faults.*, planner.*, solver, loop.*, "
           "tracking.*, strategy.*, motion.*, tasks.<name>.*, limits.<name>.*")


def parse_value(text: str) -> Any:
    """A command-line value as a TOML value (``0.02``, ``[0.4, 0.1]``, ``true``), else the bare string."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def parse_assignment(text: str) -> tuple[str, Any]:
    """Split ``key=value`` and parse the value (:func:`parse_value`).

    Raises:
        ScenarioError: No ``=`` or an empty key.
    """
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ScenarioError("--set", f"expected KEY=VALUE, got {text!r}")
    return key.strip(), parse_value(value.strip())


def is_controller_key(key: str) -> bool:
    """Whether ``key`` sets a controller field (``planner.*`` sets both)."""
    return key == "solver" or key.startswith(CONTROLLER_PREFIXES) or key.startswith("planner.")


def is_scenario_key(key: str) -> bool:
    """Whether ``key`` sets a scenario field (``planner.*`` sets both)."""
    head, _, rest = key.partition(".")
    return (key in SCENARIO_TOP or key == "segments" or (head == "robot" and bool(rest))
            or (head in SCENARIO_KEYS and bool(rest)))


def check_key(key: str) -> None:
    """Refuse a key that is neither a scenario nor a controller field.

    Raises:
        ScenarioError: Unknown key (lists the allowed ones).
    """
    if not (is_scenario_key(key) or is_controller_key(key)):
        raise ScenarioError(key, f"unknown field; allowed: {ALLOWED}")
    head, _, rest = key.partition(".")
    allowed = _robot_fields() if head == "robot" else SCENARIO_KEYS.get(head)
    if allowed is not None and rest not in allowed:
        raise ScenarioError(key, f"unknown key in {head}; allowed: {', '.join(sorted(allowed))}")


def _robot_fields() -> set[str]:
    from tenseg_sim.config.scenario import Robot

    return {f.name for f in fields(Robot)}


def blamed(exc: ScenarioError, keys: Iterable[str], source: str | None = None) -> ScenarioError:
    """``exc`` with the source a user can act on.

    Args:
        exc: An error of a merged table.
        keys: The override keys that went into it.
        source: The file of the table, if ``exc`` does not name one.

    Returns:
        The same error from ``--set`` where an override set the field it names (or an element of
        it), else from ``source`` (else its own).
    """
    keys = set(keys)
    given = exc.key in keys or any(exc.key.startswith(f"{k}[") for k in keys)
    return ScenarioError(exc.key, exc.detail, "--set" if given else source or exc.source)


def override_scenario(scenario, key: str, value: Any):
    """A copy of ``scenario`` with one field changed (:func:`overridden_scenario`)."""
    return overridden_scenario(scenario, [(key, value)])


def overridden_scenario(scenario, pairs: Iterable[tuple[str, Any]]):
    """A copy of ``scenario`` with dotted fields changed: merged into its tables, validated once.

    Args:
        scenario: A :class:`tenseg_sim.config.scenario.Scenario`.
        pairs: ``(key, value)`` pairs, e.g. ``("robot.stiffness", 2500.0)``, applied in order.

    Raises:
        ScenarioError: Unknown key or invalid value (its source is the ``--set`` that gave it).
    """
    from tenseg_sim.config.scenario import Robot, Scenario, resampled_start

    data, given = tomllib.loads(scenario.to_toml()), set()
    try:
        for key, value in pairs:
            check_key(key)
            if key in ("segments", "robot.segments"):
                key = "robot.segments"
                given.add(key)
                robot = Robot(**{**data["robot"], "segments": value})
                if robot.segments != data["robot"]["segments"]:  # the start keeps its shape (Scenario.with_robot)
                    data["start"]["q"] = list(resampled_start(data["start"]["q"], robot.segments,
                                                              robot.working_limit))
            *tables, last = key.split(".")
            table = data
            for name in tables:  # faults.tendon_failure.time: a field of a nested table
                table = table.setdefault(name, {})
                if not isinstance(table, dict):
                    raise ScenarioError(key, f"{name} is not a table")
            table[last] = value
            given.add(key)
        return Scenario.from_dict(data)
    except ScenarioError as exc:
        raise blamed(exc, given) from None


def apply(scenario, controller, overrides: Iterable[tuple[str, Any]]):
    """Apply ``overrides`` to a scenario and a controller preset: each merged once, then validated once.

    Args:
        scenario: A :class:`tenseg_sim.config.scenario.Scenario`.
        controller: A :class:`tenseg_sim.control.controller.Controller`, or ``None`` where there is
            none (``tenseg-sim plan``): controller keys are then refused.
        overrides: ``(key, value)`` pairs; a later one wins over an earlier one of the same key.

    Returns:
        ``(scenario, controller)``, changed.

    Raises:
        ScenarioError: An unknown key or an invalid value.
    """
    pairs = list(overrides)
    for key, _ in pairs:
        check_key(key)
        if controller is None and is_controller_key(key) and not is_scenario_key(key):
            raise ScenarioError(key, "is a controller field, and this command has no controller; set robot.*, "
                                     "start.q, goal.position, obstacles, name, render.* or planner.*")
    scenario_pairs = [(k, v) for k, v in pairs if is_scenario_key(k)]
    if scenario_pairs:
        scenario = overridden_scenario(scenario, scenario_pairs)
    controller_pairs = [(k, v) for k, v in pairs if is_controller_key(k)]
    if controller is not None and controller_pairs:
        try:
            controller = controller.overridden(controller_pairs)
        except ScenarioError as exc:
            raise blamed(exc, (k for k, _ in controller_pairs)) from None
    return scenario, controller
