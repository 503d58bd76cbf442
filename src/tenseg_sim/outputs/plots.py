"""Figures: planned paths (like the paper's Fig. 3) and run summaries.

Documentation: *Running* (``docs/running.md``).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from tenseg_sim.config.scenario import Scenario  # noqa: E402
from tenseg_sim.outputs.render import scene_extent  # noqa: E402
from tenseg_sim.path.grid import occupancy, workspace_radius  # noqa: E402
from tenseg_sim.path.planning import PlannedPath  # noqa: E402
from tenseg_sim.robot import geometry  # noqa: E402

#: Grids with at most this many nodes show their blocked nodes.
MAX_NODES_SHOWN = 80 * 80


def draw_scene(ax: plt.Axes, scenario: Scenario, path: PlannedPath | None = None) -> None:
    """Obstacles, their inflation, the workspace edge and the goal on ``ax``."""
    for k, ob in enumerate(scenario.obstacles):
        ax.add_patch(Circle(ob.center, ob.radius, color="0.45", zorder=2, label="obstacle" if k == 0 else None))
    if path is not None:
        for k, (c, r) in enumerate(zip(path.circles.centers, path.circles.radii, strict=True)):
            label = "inflated by sqrt(a²+b²) + margin (planner)" if k == 0 else None
            ax.add_patch(Circle(c, r, fill=False, ls="--", lw=0.8, color="0.3", zorder=2, label=label))
    ax.add_patch(Circle((0, 0), workspace_radius(scenario), fill=False, ls=":", lw=0.8, color="tab:green",
                        label="reach limit of the planner"))
    ax.plot(*scenario.goal, "*", ms=12, color="tab:red", zorder=5, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_body(ax: plt.Axes, scenario: Scenario, q: np.ndarray, color: str = "tab:blue", alpha: float = 0.8) -> None:
    """The robot's triangles at joint angles ``q``."""
    r = scenario.robot
    for tri in geometry.triangles(q, r.a, r.b):
        ax.add_patch(Polygon(tri, closed=True, fc=color, ec="k", lw=0.3, alpha=alpha, zorder=3))


def plot_path(scenario: Scenario, path: PlannedPath, out: str | Path) -> None:
    """Write a figure of the planned path, like the paper's Fig. 3.

    Shows obstacles and their inflation, the grid's extent and blocked nodes on
    small grids (not for a ``visibility`` path, which has no grid), the start
    pose, the coarse path (coarse-to-fine) and the path.
    """
    fig, ax = plt.subplots(figsize=(7, 6), dpi=120)
    draw_scene(ax, scenario, path)
    draw_body(ax, scenario, np.asarray(scenario.start), alpha=0.5)
    g = path.grid
    if path.method == "visibility":
        body = geometry.triangles(scenario.start, scenario.robot.a, scenario.robot.b).reshape(-1, 2)
        pts = np.vstack((path.waypoints, [scenario.goal], body))
        pad = 0.1 * scenario.robot.reach
        frame = np.vstack((pts.min(axis=0) - pad, pts.max(axis=0) + pad))
        title = f"{scenario.name}: visibility graph{' (fallback)' if path.fallback else ''}"
    else:
        frame = g.points(np.array([0, 0, g.rows - 1, g.rows - 1]), np.array([0, g.cols - 1, g.cols - 1, 0]))
        ax.add_patch(Polygon(frame, closed=True, fill=False, lw=0.8, color="tab:purple", label="grid extent"))
        _draw_nodes(ax, scenario, path)
        title = f"{scenario.name}: grid {g.rows}x{g.cols}"
    if path.coarse is not None:
        ax.plot(*path.coarse.waypoints.T, "-", lw=1, color="tab:orange", label="coarse path")
    ax.plot(*path.waypoints.T, "-", lw=2, color="tab:blue", label=f"{path.method} path, {path.length:.4f} m")
    ax.plot(*g.start, "o", color="tab:blue", zorder=5, label="start")
    reach = scenario.robot.reach
    lo = np.clip(np.minimum(frame.min(axis=0), [-0.1 * reach, -0.2 * reach]), -1.05 * reach, None)
    hi = np.clip(np.maximum(frame.max(axis=0), [0.2 * reach, 0.2 * reach]), None, 1.05 * reach)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_title(f"{title}, {path.time_s * 1e3:.1f} ms")
    ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def _draw_nodes(ax: plt.Axes, scenario: Scenario, path: PlannedPath) -> None:
    """Blocked and free nodes of a small grid (at most :data:`MAX_NODES_SHOWN`)."""
    g = path.grid
    if g.rows * g.cols <= MAX_NODES_SHOWN:
        blocked = occupancy(g, path.circles, workspace_radius(scenario))
        pts = g.nodes()
        ax.plot(*pts[blocked].T, ".", ms=2, color="tab:red", alpha=0.5, label="blocked nodes")
        ax.plot(*pts[~blocked].T, ".", ms=1, color="0.6", alpha=0.5)


def legend_below(ax: plt.Axes) -> None:
    """The legend under the axes, where it hides nothing."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, fontsize=7, frameon=False)


def set_extent(ax: plt.Axes, lo: np.ndarray, hi: np.ndarray) -> None:
    """Axis limits from a bounding box [m] (see :func:`tenseg_sim.outputs.render.scene_extent`)."""
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])


def draw_snapshots(ax: plt.Axes, result, snapshots: int) -> None:
    """The body at ``snapshots`` evenly spaced instants, coloured by time, with a colour bar."""
    tr = result.trajectory.arrays()
    cmap, norm = plt.get_cmap("viridis"), Normalize(0.0, float(tr["t"][-1]))
    for i in np.linspace(0, len(tr["t"]) - 1, snapshots).astype(int):
        draw_body(ax, result.scenario, tr["q"][i], color=cmap(norm(tr["t"][i])), alpha=0.55)
    bar = ax.figure.colorbar(ScalarMappable(norm, cmap), ax=ax, fraction=0.04, pad=0.02)
    bar.set_label("time of the body snapshot [s]")


def _clearance_panel(ax: plt.Axes, result) -> None:
    tr, goal = result.trajectory.arrays(), np.asarray(result.scenario.goal)
    if np.isfinite(tr["clearance"]).any():
        ax.plot(tr["t"], tr["clearance"] * 1e3, color="tab:blue", label="min clearance (MuJoCo)")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_ylabel("clearance [mm]")
    else:
        ax.text(0.5, 0.5, "no obstacles", transform=ax.transAxes, ha="center", va="center", color="0.4")
        ax.set_yticks([])
    ax.set_xlabel("time [s]")
    twin = ax.twinx()
    twin.plot(tr["t"], np.linalg.norm(tr["ee"] - goal, axis=1), color="tab:red", lw=1, label="distance to goal")
    twin.set_ylabel("distance to goal [m]", color="tab:red")
    ax.set_title(result.metrics["reason"], fontsize=9)


def save(fig: plt.Figure, out: str | Path) -> None:
    """Write ``fig`` (legends below the axes included) and close it."""
    fig.tight_layout()
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)


def plot_run(result, out: str | Path, snapshots: int = 6) -> None:
    """Write a run summary (:func:`run_figure`) to ``out`` (PNG)."""
    save(run_figure(result, snapshots), out)


def run_figure(result, snapshots: int = 6) -> plt.Figure:
    """A run summary: scene, planned and executed paths, the body at several instants, clearance.

    The scene is framed on everything that appears during the run (every body pose, the
    obstacles, the path and the goal).

    Args:
        result: A :class:`tenseg_sim.sim.simulation.RunResult`.
        snapshots: Number of body poses drawn.

    Returns:
        The figure (close it with ``matplotlib.pyplot.close``).
    """
    sc, tr = result.scenario, result.trajectory.arrays()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 6.5), dpi=110, gridspec_kw={"width_ratios": [1.3, 1]})
    draw_scene(ax, sc, result.path)
    draw_snapshots(ax, result, snapshots)
    ax.plot(*result.planned.T, "--", lw=1.5, color="tab:orange", label="planned path", zorder=4)
    ax.plot(*tr["ee"].T, "-", lw=1.5, color="tab:red", label="executed path", zorder=4)
    set_extent(ax, *scene_extent([result]))
    m = result.metrics
    ax.set_title(f"{sc.name} / {m['controller']}: {'success' if m['success'] else 'stopped'}, "
                 f"{m['contacts']} contacts", fontsize=10)
    legend_below(ax)
    _clearance_panel(ax2, result)
    return fig


def plot_comparison(results, labels, out: str | Path) -> None:
    """Write one figure of several runs of a scenario: every executed path overlaid, and their clearance.

    Args:
        results: :class:`tenseg_sim.sim.simulation.RunResult` objects of the same scenario.
        labels: A name per run (the legend).
        out: PNG file to write.
    """
    sc = results[0].scenario
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 6.5), dpi=110, gridspec_kw={"width_ratios": [1.3, 1]})
    draw_scene(ax, sc, results[0].path)
    draw_body(ax, sc, np.asarray(sc.start), color="0.75", alpha=0.6)
    for k, (result, label) in enumerate(zip(results, labels, strict=True)):
        tr, color, m = result.trajectory.arrays(), f"C{k}", result.metrics
        ax.plot(*result.planned.T, "--", lw=0.8, color=color, zorder=4)
        ax.plot(*tr["ee"].T, "-", lw=1.6, color=color, zorder=4,
                label=f"{label}: {'success' if m['success'] else 'stopped'}, {m['contacts']} contacts")
        if np.isfinite(tr["clearance"]).any():
            ax2.plot(tr["t"], tr["clearance"] * 1e3, color=color, label=label)
    set_extent(ax, *scene_extent(results))
    ax.set_title(f"{sc.name}: executed end-effector paths (dashed: planned)", fontsize=10)
    legend_below(ax)
    if sc.obstacles:
        ax2.axhline(0.0, color="k", lw=0.8)
        ax2.set_ylabel("min clearance (MuJoCo) [mm]")
        ax2.legend(fontsize=8)
    else:
        ax2.text(0.5, 0.5, "no obstacles", transform=ax2.transAxes, ha="center", va="center", color="0.4")
    ax2.set_xlabel("time [s]")
    save(fig, out)
