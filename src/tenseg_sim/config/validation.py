"""Checks shared by every file format (scenarios, their optional tables, controller presets).

Each raises :class:`ScenarioError` naming the offending key and the allowed values.

Documentation: *Scenarios* (``docs/scenarios.md``).
"""

from __future__ import annotations

import math
from typing import Any

from tenseg_sim.errors import ScenarioError


def check_number(value: Any, name: str, *, minimum: float | None = None, strict: bool = True,
                 integer: bool = False) -> float:
    """A finite number (or integer), optionally above ``minimum``.

    Args:
        value: What the file holds.
        name: Dotted key for the message, e.g. ``robot.a``.
        minimum: Lower bound, or ``None``.
        strict: ``value > minimum`` (default) rather than ``>=``.
        integer: Require an integer.

    Returns:
        The value (``float`` unless ``integer``).
    """
    kind = "an integer" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
        raise ScenarioError(name, f"must be {kind}, got {type(value).__name__} {value!r}")
    if not math.isfinite(value):
        raise ScenarioError(name, f"must be finite, got {value!r}")
    if minimum is not None and (value < minimum or (strict and value == minimum)):
        raise ScenarioError(name, f"must be {'>' if strict else '>='} {minimum:g}, got {value!r}")
    return value if integer else float(value)


def check_keys(table: Any, allowed: set[str], required: set[str], name: str) -> dict:
    """A table with only ``allowed`` keys and every ``required`` one.

    Args:
        table: What the file holds.
        allowed: Permitted keys.
        required: Keys that must be present.
        name: Dotted name of the table (``""`` for the top level).

    Returns:
        The table.
    """
    where = name or "top level"
    prefix = f"{name}." if name else ""
    if not isinstance(table, dict):
        raise ScenarioError(name or "file", f"must be a table, got {table!r}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ScenarioError(f"{prefix}{unknown[0]}", f"unknown key in {where}; allowed: {', '.join(sorted(allowed))}")
    missing = sorted(required - set(table))
    if missing:
        raise ScenarioError(f"{prefix}{missing[0]}", f"missing required key in {where}")
    return table


def table_number(table: dict, key: str, prefix: str, *, positive: bool = True) -> float:
    """``table[key]`` as a finite number, > 0 unless ``positive`` is false; named ``prefix + key``."""
    return check_number(table[key], f"{prefix}{key}", minimum=0.0 if positive else None)


def table_vector(table: dict, key: str, prefix: str, length: int) -> tuple[float, ...]:
    """``table[key]`` as a list of ``length`` finite numbers; named ``prefix + key`` (items ``[i]``)."""
    value = table[key]
    name = f"{prefix}{key}"
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise ScenarioError(name, f"must be a list of {length} numbers, got {value!r}")
    return tuple(check_number(v, f"{name}[{i}]") for i, v in enumerate(value))
