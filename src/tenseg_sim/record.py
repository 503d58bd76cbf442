"""Writing a run's outputs: metrics.json, trajectory.csv, scene.xml."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from tenseg_sim.simulation import RunResult


def trajectory_header(n: int) -> list[str]:
    """Columns of ``trajectory.csv``."""
    return (["t"] + [f"q_{k}" for k in range(1, n + 1)] + ["ee_x", "ee_y"]
            + [f"u_{k}_{side}" for k in range(1, n + 1) for side in ("left", "right")])


def write_trajectory(result: RunResult, out: Path) -> None:
    """One row per control step: time [s], measured q [rad], measured ee [m], commands u [m]."""
    tr = result.trajectory.arrays()
    table = np.column_stack((tr["t"], tr["q"], tr["ee"], tr["u"]))
    header = ",".join(trajectory_header(result.scenario.robot.segments))
    np.savetxt(out, table, delimiter=",", header=header, comments="", fmt="%.10g")


def write_run(result: RunResult, folder: str | Path) -> dict[str, Path]:
    """Write ``metrics.json``, ``trajectory.csv`` and ``scene.xml`` (the exact model simulated).

    Returns:
        The paths written, by name.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {name: folder / name for name in ("metrics.json", "trajectory.csv", "scene.xml")}
    paths["metrics.json"].write_text(json.dumps(result.metrics, indent=1) + "\n")
    write_trajectory(result, paths["trajectory.csv"])
    paths["scene.xml"].write_text(result.spec.to_xml())
    return paths
