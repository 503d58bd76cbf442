"""The run summary of a spatial run: three orthogonal views of the scene, the clearances and the goal distance.

``plot.png`` of a spatial run has the planar summary's fixed size (:data:`~tenseg_sim.outputs.plots.RUN_FIGSIZE`)
and right-hand panels (:func:`~tenseg_sim.outputs.plots.clearance_panel`,
:func:`~tenseg_sim.outputs.plots.goal_panel`); the scene is drawn three times, seen from above
(``x``-``y``), from the front (``x``-``z``) and from the side (``y``-``z``): the obstacles'
outlines, the body at several instants, the planned path (black, dashed) over the executed
end-effector path (red), and the goal.

Documentation: *The spatial manipulator* (``docs/spatial.md``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

from tenseg_sim.outputs.plots import DPI, RUN_FIGSIZE, clearance_panel, goal_panel, legend_below, plt, save
from tenseg_sim.outputs.summary import status_title
from tenseg_sim.robot import spatial_body

#: The three views: name, the two coordinates drawn (indices of x, y, z).
VIEWS = (("from above", (0, 1)), ("from the front", (0, 2)), ("from the side", (1, 2)))
#: Angles of a whole circle [rad].
_FULL = np.linspace(0.0, 2.0 * np.pi, 73)


def _outline(start: np.ndarray, end: np.ndarray, radius: float, axes: tuple[int, int]) -> np.ndarray:
    """Outline of a capsule (a sphere where ``start == end``) projected on ``axes``: its convex hull [m]."""
    circle = radius * np.stack((np.cos(_FULL), np.sin(_FULL)), axis=1)
    points = np.vstack((start[list(axes)] + circle, end[list(axes)] + circle))
    return points[ConvexHull(points).vertices]


def _scene(ax: plt.Axes, scenario, pair: tuple[int, int], title: str | None = None) -> None:
    """The obstacles' outlines and the goal in the view ``pair``, equal axes labelled in metres."""
    for k, (start, end, radius) in enumerate(zip(*scenario.arrays(), strict=True)):
        ax.fill(*_outline(start, end, radius, pair).T, color="0.6", alpha=0.6, lw=0,
                label="obstacle" if k == 0 else None)
    ax.plot(*np.asarray(scenario.goal)[list(pair)], "*", ms=12, color="tab:red", mec="k", label="goal", zorder=6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"{'xyz'[pair[0]]} [m]")
    ax.set_ylabel(f"{'xyz'[pair[1]]} [m]")
    if title:
        ax.set_title(title, fontsize=10)


def _body(ax: plt.Axes, scenario, q: np.ndarray, pair: tuple[int, int], color, alpha: float, label=None) -> None:
    """The triangles of the body at ``q`` projected on ``pair``."""
    r = scenario.robot
    for k, tri in enumerate(spatial_body.triangles(np.asarray(q, dtype=float), r.a, r.b)):
        ax.fill(*tri[:, list(pair)].T, color=color, alpha=alpha, lw=0.4, ec=color, label=label if k == 0 else None)


def snapshot_indices(tr: dict, snapshots: int) -> np.ndarray:
    """Records at ``snapshots`` instants evenly spaced along the end effector's travel (at least one)."""
    travel = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(tr["ee"], axis=0), axis=1))))
    marks = np.linspace(0.0, travel[-1], snapshots)
    return np.unique(np.minimum(np.searchsorted(travel, marks), len(travel) - 1))


def draw_view(ax: plt.Axes, result, axes: tuple[int, int], snapshots: int) -> None:
    """One projection of the scene, the body at ``snapshots`` instants and the paths (see the module docstring)."""
    sc, tr = result.scenario, result.trajectory.arrays()
    _scene(ax, sc, axes)
    index = snapshot_indices(tr, snapshots)
    colors = plt.get_cmap("viridis")(np.linspace(0.0, 1.0, len(index)))
    for i, color in zip(index, colors, strict=True):
        _body(ax, sc, tr["q"][i], axes, color, 0.55)
    ax.plot(*tr["ee"][:, list(axes)].T, "-", lw=2.4, alpha=0.75, color="tab:red", label="executed end-effector path")
    ax.plot(*result.planned[:, list(axes)].T, ls=(0, (4, 2)), lw=1.1, color="k", label="planned end-effector path")
    ax.plot(0.0, 0.0, "ks", ms=5, label="base")


def run_figure(result, snapshots: int = 5) -> plt.Figure:
    """The spatial run summary (see the module docstring); close it with ``matplotlib.pyplot.close``.

    Args:
        result: A :class:`~tenseg_sim.sim.spatial_simulation.SpatialRunResult`.
        snapshots: Number of body poses drawn in each view.
    """
    sc, m = result.scenario, result.metrics
    fig, axes = plt.subplot_mosaic([["xy", "xz", "clearance"], ["xy", "yz", "goal"]], figsize=RUN_FIGSIZE, dpi=DPI,
                                   layout="constrained", width_ratios=[1.2, 1, 1])
    for key, (title, pair) in zip(("xy", "xz", "yz"), VIEWS, strict=True):
        draw_view(axes[key], result, pair, snapshots)
        axes[key].set_title(title, fontsize=10)
    axes["goal"].sharex(axes["clearance"])
    clearance_panel(axes["clearance"], result)
    goal_panel(axes["goal"], result)
    legend_below(axes["xy"])
    fig.suptitle(status_title(f"{sc.name} / {m['controller']} (spatial)", m), fontsize=11)
    return fig


def plot_run(result, out: str | Path, snapshots: int = 5) -> None:
    """Write the spatial run summary (:func:`run_figure`) to ``out`` (PNG)."""
    save(run_figure(result, snapshots), out)


def plot_comparison(results, labels, out: str | Path) -> None:
    """Spatial runs of one scenario in the three views: each run's executed end-effector path and final body.

    Args:
        results: :class:`~tenseg_sim.sim.spatial_simulation.SpatialRunResult` objects of one scenario.
        labels: A name per run.
        out: PNG file to write.
    """
    sc = results[0].scenario
    fig, axes = plt.subplots(1, 3, figsize=RUN_FIGSIZE, dpi=DPI, layout="constrained")
    colors = plt.get_cmap("tab10")(np.arange(len(results)) % 10)
    for ax, (title, pair) in zip(axes, VIEWS, strict=True):
        _scene(ax, sc, pair, title)
        for result, label, color in zip(results, labels, colors, strict=True):
            tr = result.trajectory.arrays()
            _body(ax, sc, tr["q"][-1], pair, color, 0.35)
            ax.plot(*tr["ee"][:, list(pair)].T, "-", lw=2.0, color=color,
                    label=f"{label}: {'success' if result.metrics['success'] else 'stopped'}")
    legend_below(axes[0])
    fig.suptitle(f"{sc.name} (spatial): executed end-effector paths and final bodies", fontsize=11)
    save(fig, out)


def plot_path(scenario, path, out: str | Path) -> None:
    """The planned end-effector path in the three views, over the obstacles and the start pose (PNG).

    Args:
        scenario: A :class:`~tenseg_sim.config.spatial_scenario.SpatialScenario`.
        path: Its :class:`~tenseg_sim.path.lattice.LatticePath`.
        out: PNG file to write.
    """
    fig, axes = plt.subplots(1, 3, figsize=RUN_FIGSIZE, dpi=DPI, layout="constrained")
    for ax, (title, pair) in zip(axes, VIEWS, strict=True):
        _scene(ax, scenario, pair, title)
        _body(ax, scenario, scenario.start, pair, "tab:blue", 0.5, "start pose")
        ax.plot(*path.points[:, list(pair)].T, ls=(0, (4, 2)), lw=1.4, color="k", label="planned end-effector path")
    legend_below(axes[0])
    fig.suptitle(f"{scenario.name} (spatial): {path.method} path of {path.length:.3f} m", fontsize=11)
    save(fig, out)
