"""Reading any scenario file: planar or spatial, by its ``[robot] kind``.

Documentation: *Scenarios* (``docs/scenarios.md``) and *The spatial manipulator* (``docs/spatial.md``).
"""

from __future__ import annotations

from pathlib import Path

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.scenario_file import read, shipped
from tenseg_sim.config.spatial_scenario import SpatialScenario, is_spatial
from tenseg_sim.errors import UnknownNameError

#: A scenario of either kind.
AnyScenario = Scenario | SpatialScenario
#: The robot kinds (``[robot] kind``).
KINDS = ("planar", "spatial")


def load_scenario(path: str | Path) -> AnyScenario:
    """Read a scenario file, or a shipped scenario by name; a :class:`SpatialScenario` where its robot is spatial.

    Raises:
        ScenarioError: The file is missing, a folder, malformed or invalid.
    """
    data, source = read(path)
    return (SpatialScenario if is_spatial(data) else Scenario).from_dict(data, source=source)


def shipped_of(kind: str) -> list[str]:
    """Names of the shipped scenarios of one kind, ``"planar"`` or ``"spatial"``.

    Raises:
        UnknownNameError: Another kind.
    """
    if kind not in KINDS:
        raise UnknownNameError("robot kind", kind, list(KINDS))
    return [name for name in shipped() if is_spatial(read(name)[0]) == (kind == "spatial")]
