"""Dotted overrides of a scenario and a controller preset (``--set key=value``, sweep ``[vary]`` keys).

Every key is validated as the TOML files are:

- ``robot.<field>`` (``segments`` keeps the start shape, see :meth:`Scenario.with_robot`),
  ``start.q``, ``goal.position``, ``obstacles`` (an array of ``{center, radius}`` tables),
  ``name``, ``render.<field>`` and ``faults.<field>`` (``faults.tendon_failure`` takes an inline
  table, ``faults.tendon_failure.<field>`` one of its fields) change the scenario;
- ``solver``, ``loop.*``, ``tracking.*``, ``tasks.<name>.*`` and ``limits.<name>.*`` change
  the controller (:meth:`tenseg_sim.control.controller.Controller.override`); ``tasks.<name>`` and
  ``limits.<name>`` take an inline table of parameters, the only way to switch on an item the
  preset switches off (:func:`overridden_controller`);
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


def check_key(key: str, robot_class: type | None = None) -> None:
    """Refuse a key that is neither a scenario nor a controller field.

    Args:
        key: The dotted key.
        robot_class: The scenario's robot type, whose fields ``robot.*`` may set (default the planar ``Robot``).

    Raises:
        ScenarioError: Unknown key (lists the allowed ones).
    """
    if not (is_scenario_key(key) or is_controller_key(key)):
        raise ScenarioError(key, f"unknown field; allowed: {ALLOWED}")
    head, _, rest = key.partition(".")
    allowed = _robot_fields(robot_class) if head == "robot" else SCENARIO_KEYS.get(head)
    if allowed is not None and rest not in allowed:
        raise ScenarioError(key, f"unknown key in {head}; allowed: {', '.join(sorted(allowed))}")


def _robot_fields(robot_class: type | None = None) -> set[str]:
    from tenseg_sim.config.scenario import Robot

    return {f.name for f in fields(robot_class or Robot)}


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
        scenario: A :class:`tenseg_sim.config.scenario.Scenario` or
            :class:`~tenseg_sim.config.spatial_scenario.SpatialScenario`.
        pairs: ``(key, value)`` pairs, e.g. ``("robot.stiffness", 2500.0)``, applied in order.

    Raises:
        ScenarioError: Unknown key or invalid value (its source is the ``--set`` that gave it).
    """
    data, given = tomllib.loads(scenario.to_toml()), set()
    robot_class = type(scenario.robot)
    try:
        for key, value in pairs:
            check_key(key, robot_class)
            if key in ("segments", "robot.segments"):
                key = "robot.segments"
                given.add(key)
                _resize(data, robot_class, value)
            *tables, last = key.split(".")
            table = data
            for name in tables:  # faults.tendon_failure.time: a field of a nested table
                table = table.setdefault(name, {})
                if not isinstance(table, dict):
                    raise ScenarioError(key, f"{name} is not a table")
            table[last] = value
            given.add(key)
        return type(scenario).from_dict(data)
    except ScenarioError as exc:
        raise blamed(exc, given) from None


def _resize(data: dict, robot_class: type, segments: Any) -> None:
    """``data`` (a scenario's tables) with ``segments`` segments, the start keeping its shape.

    A planar start is resampled along the chain (:meth:`Scenario.with_robot`); a spatial start
    alternates two axes, so its yaw angles (odd hinges) and its pitch angles (even hinges) are
    resampled, each as a chain of its own.
    """
    from tenseg_sim.config.scenario import Robot, resampled_start

    robot = robot_class(**{**data["robot"], "segments": segments})
    old, n, limit = data["start"]["q"], robot.segments, robot.working_limit
    if n == len(old):
        return
    if robot_class is Robot:
        data["start"]["q"] = list(resampled_start(old, n, limit))
        return
    q = [0.0] * n
    for first in (0, 1):
        axis = old[first::2]
        q[first::2] = resampled_start(axis, len(q[first::2]), limit) if axis else [0.0] * len(q[first::2])
    data["start"]["q"] = q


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
        check_key(key, type(scenario.robot))
        if controller is None and is_controller_key(key) and not is_scenario_key(key):
            raise ScenarioError(key, "is a controller field, and this command has no controller; set robot.*, "
                                     "start.q, goal.position, obstacles, name, render.* or planner.*")
    scenario_pairs = [(k, v) for k, v in pairs if is_scenario_key(k)]
    if scenario_pairs:
        scenario = overridden_scenario(scenario, scenario_pairs)
    controller_pairs = [(k, v) for k, v in pairs if is_controller_key(k)]
    if controller is not None and controller_pairs:
        controller = overridden_controller(controller, controller_pairs)
    return scenario, controller


def overridden_controller(controller, pairs: Iterable[tuple[str, Any]]):
    """A copy of a preset with dotted fields changed (:meth:`~tenseg_sim.control.controller.Controller.overridden`).

    ``tasks.<name>.<key>`` and ``limits.<name>.<key>`` set one parameter of a task or limit, but not
    of one the preset switches off (a default item it lacks, e.g. ``obstacle_distance = false`` in
    ``global``'s ``[limits]``): added back with its other parameters at their defaults, it would
    change the method unseen. ``tasks.<name> = {table}`` and ``limits.<name> = {table}`` set the
    parameters the table gives, switching the item on where the preset switches it off (the others
    take their defaults there, else keep the preset's values).

    Args:
        controller: A :class:`tenseg_sim.control.controller.Controller`.
        pairs: ``(key, value)`` pairs, applied in order.

    Raises:
        ScenarioError: An unknown key, a bad value, or a field of an item the preset switches off
            (naming the preset and how to switch it on); its source is ``--set``.
    """
    pairs = list(pairs)
    tables = {key for key, _ in pairs if _is_item(key)}
    for key, value in pairs:
        item = key.rpartition(".")[0]
        if _is_item(item) and item not in tables and _switched_off(controller, item, key, value):
            raise ScenarioError(key, f"the preset {controller.name!r} switches {item} off ({item} = false), and "
                                     f"this field alone would add it back with its other parameters at their "
                                     f"defaults; to switch it on, give it as a table: --set "
                                     f"'{item}={{{key.rpartition('.')[2]} = {value!r}}}' (add the parameters "
                                     "you mean to set)", "--set")
    try:
        return controller.overridden([item for key, value in pairs for item in _expanded(key, value)])
    except ScenarioError as exc:
        raise blamed(exc, (k for k, _ in pairs)) from None


def _is_item(key: str) -> bool:
    """Whether ``key`` names a task or a limit of the step: ``tasks.<name>`` or ``limits.<name>``."""
    kind, _, name = key.partition(".")
    return kind in ("tasks", "limits") and bool(name) and "." not in name


def _switched_off(controller, item: str, key: str, value: Any) -> bool:
    """Whether ``item`` (``limits.<name>``) is a default task or limit that ``controller``'s step lacks.

    Raises:
        ScenarioError: ``key`` is not a parameter of the item, or ``value`` not a valid one (checked first).
    """
    kind, _, name = item.partition(".")
    step = type(controller.step)
    try:
        step.from_tables(**{kind: {name: {key.rpartition(".")[2]: value}}})
    except ScenarioError as exc:
        raise blamed(exc, [key]) from None
    default = {i.name for i in getattr(step.from_tables(), kind)}
    return name in default and name not in {i.name for i in getattr(controller.step, kind)}


def _expanded(key: str, value: Any) -> list[tuple[str, Any]]:
    """``tasks.<name> = {table}`` (or ``limits.``) as one pair per parameter; any other pair as it is.

    Raises:
        ScenarioError: ``tasks.<name>`` or ``limits.<name>`` set to anything but a non-empty table.
    """
    if not _is_item(key):
        return [(key, value)]
    if not isinstance(value, dict) or not value:
        raise ScenarioError(key, f"must be an inline table of its parameters, e.g. {key}={{margin = 0.02}}, "
                                 f"got {value!r}", "--set")
    return [(f"{key}.{param}", v) for param, v in value.items()]
