"""Reading any scenario file: planar or spatial, by its ``[robot] kind``.

Documentation: *Scenarios* (``docs/scenarios.md``) and *The spatial manipulator* (``docs/spatial.md``).
"""

from __future__ import annotations

from pathlib import Path

from tenseg_sim.config.scenario import Scenario, read
from tenseg_sim.config.spatial_scenario import SpatialScenario, is_spatial

#: A scenario of either kind.
AnyScenario = Scenario | SpatialScenario


def load_scenario(path: str | Path) -> AnyScenario:
    """Read a scenario file, or a shipped scenario by name; a :class:`SpatialScenario` where its robot is spatial.

    Raises:
        ScenarioError: The file is missing, a folder, malformed or invalid.
    """
    data, source = read(path)
    return (SpatialScenario if is_spatial(data) else Scenario).from_dict(data, source=source)
