"""TOML text of plain values: what :meth:`tenseg_sim.config.scenario.Scenario.to_toml` writes.

Documentation: *Scenarios* (``docs/scenarios.md``).
"""

from __future__ import annotations

from dataclasses import asdict, is_dataclass
from typing import Any


def toml_value(value: Any) -> str:
    """``value`` as TOML text: a string quoted, a bool, a list, a dataclass as an inline table, a float by its repr."""
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if is_dataclass(value):
        return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in asdict(value).items()) + "}"
    return repr(float(value)) if isinstance(value, float) else repr(value)
