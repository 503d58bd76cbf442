"""Several controllers on one scenario: a table, their paths overlaid, a side-by-side video.

:func:`compare` runs each controller on the same scenario and writes into ``out``:

- ``compare.csv``: one row per controller (:data:`COLUMNS`, units in the header);
- ``compare.png``: every executed end-effector path overlaid, and each run's clearance;
- ``compare.mp4`` (``video=True``): the runs side by side, each with its overlay;
- ``<controller>/``: each run's ``metrics.json``, ``trajectory.csv``, ``scene.xml``,
  ``scenario.toml`` (:func:`tenseg_sim.outputs.record.write_run`) and ``plot.png``
  (:func:`tenseg_sim.outputs.plots.plot_run`), as ``tenseg-sim run`` writes them.

The outputs of an earlier comparison in ``out`` are removed first; nothing else is.

Documentation: *Sweeps and studies* (``docs/sweeps.md``).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tenseg_sim.errors import TensegSimError

#: Columns of the table: (metrics key, unit, heading in the printed table, scale for printing).
COLUMNS = (("controller", "", "controller", None), ("success", "", "success", None),
           ("contacts", "", "contacts", None), ("min_clearance", "m", "clearance [mm]", 1e3),
           ("final_error", "m", "final error [mm]", 1e3), ("sim_time", "s", "time [s]", 1.0),
           ("joint_motion", "rad^2", "joint motion [rad^2]", 1.0), ("path_length", "m", "path [m]", 1.0),
           ("wall_time", "s", "wall [s]", 1.0), ("control_step_us", "us", "step [us]", 1.0),
           ("reason", "", "reason", None))
#: Files of a comparison (besides the per-controller run folders).
COMPARE_FILES = ("compare.csv", "compare.png", "compare.mp4")


def check_folder(out: str | Path, force: bool = False) -> None:
    """Refuse an output that is a file, or a non-empty folder holding no earlier comparison.

    Raises:
        TensegSimError: Saying which, and what to pass instead.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise TensegSimError(f"--out {out} is a file; give a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / "compare.csv").exists() and not force:
        raise TensegSimError(f"{out} is not empty and holds no previous comparison; pass --force or pick another --out")


def clear(out: Path) -> None:
    """Remove an earlier comparison's files and run folders (only tenseg-sim's outputs)."""
    from tenseg_sim.outputs.record import clear_run

    for name in COMPARE_FILES:
        if (out / name).is_file():
            (out / name).unlink()
    for run in (p for p in out.iterdir() if p.is_dir() and (p / "metrics.json").is_file()):
        clear_run(run)
        if not any(run.iterdir()):
            run.rmdir()


def labels(controllers: Sequence) -> list[str]:
    """A unique folder-safe name per controller (its preset name, numbered where two share one)."""
    names = [str(c.name).replace("/", "_") for c in controllers]
    return [f"{n}-{names[:k].count(n) + 1}" if names.count(n) > 1 else n for k, n in enumerate(names)]


def row(label: str, metrics: dict[str, Any]) -> dict[str, Any]:
    """The table row of one run."""
    return {"controller": label, **{key: metrics.get(key) for key, *_ in COLUMNS[1:]}}


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """``compare.csv``: one row per controller, ``name [unit]`` headings, SI values."""
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([f"{key} [{unit}]" if unit else key for key, unit, *_ in COLUMNS])
        writer.writerows([["" if r[key] is None else r[key] for key, *_ in COLUMNS] for r in rows])


def format_table(rows: list[dict[str, Any]]) -> str:
    """The rows as an aligned text table (clearance and final error in mm)."""
    def cell(value, scale):
        if value is None:
            return "n/a"
        if scale is None or isinstance(value, bool):
            return str(value)
        return f"{value * scale:.4g}"

    table = [[heading for _, _, heading, _ in COLUMNS]]
    table += [[cell(r[key], scale) for key, _, _, scale in COLUMNS] for r in rows]
    widths = [max(len(line[k]) for line in table) for k in range(len(COLUMNS) - 1)]
    return "\n".join("  ".join([c.ljust(w) for c, w in zip(line, widths, strict=False)] + [line[-1]])
                     for line in table)


def compare(scenario, controllers: Sequence, out: str | Path, video: bool = False, width: int = 480,
            height: int = 360, fps: int = 30, progress: bool = False, view: str | None = None) -> list[dict[str, Any]]:
    """Run each controller on ``scenario`` and write the comparison (see the module docstring).

    Args:
        scenario: A :class:`~tenseg_sim.config.scenario.Scenario`, or a shipped name or path.
        controllers: :class:`~tenseg_sim.control.controller.Controller` objects, or preset names or paths.
        out: Output folder.
        video: Also write ``compare.mp4``.
        width: Width of each video panel [px] (even).
        height: Video height [px] (even).
        fps: Video frame rate [1/s].
        progress: Show the video's progress bar.
        view: The video's camera (:data:`tenseg_sim.outputs.camera.VIEWS`, for spatial runs
            :data:`tenseg_sim.outputs.spatial_video.VIEWS`); default ``top``, for spatial runs ``oblique``.

    Returns:
        One row per controller (:data:`COLUMNS`, SI units), in the order given.

    Raises:
        TensegSimError: An invalid scenario or controller, an unknown ``view``, or no rendering
            backend (``video``).
    """
    from tenseg_sim.config.spatial_scenario import SpatialScenario
    from tenseg_sim.outputs import plots, record, render, spatial_plots, spatial_video
    from tenseg_sim.sim import simulation
    from tenseg_sim.sim.resolve import resolve

    resolved = [resolve(scenario, c) for c in controllers]
    spatial = bool(resolved) and isinstance(resolved[0][0], SpatialScenario)
    figures, video_module = (spatial_plots, spatial_video) if spatial else (plots, render)
    view = view or ("oblique" if spatial else "top")
    ctls = [ctl for _, ctl in resolved]
    if not ctls:
        raise TensegSimError("compare: give at least one controller")
    if video:
        render.check_backend()
        video_module.check_view(view)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    clear(out)
    names = labels(ctls)
    results = [simulation.run(sc, ctl) for sc, ctl in resolved]
    for name, result in zip(names, results, strict=True):
        record.write_run(result, out / name, {"plot.png": lambda path, result=result: figures.plot_run(result, path)})
    rows = [row(name, r.metrics) for name, r in zip(names, results, strict=True)]
    write_csv(rows, out / "compare.csv")
    figures.plot_comparison(results, names, out / "compare.png")
    if video:
        video_module.render_runs(results, out / "compare.mp4", names, width, height, fps, progress, view)
    return rows
