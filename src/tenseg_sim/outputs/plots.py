"""Figures: planned paths (like the paper's Fig. 3), run summaries and comparisons.

The run summary (``plot.png``, :func:`run_figure`) and the comparison have a fixed size
(:data:`RUN_FIGSIZE`), whatever the run: the title is a short status of at most two lines, and the
legend sits under the figure (``layout="constrained"``).

Documentation: *Running* (``docs/running.md``).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.colors import BoundaryNorm, ListedColormap  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from tenseg_sim.config.scenario import Scenario  # noqa: E402
from tenseg_sim.outputs.camera import padded_box, scene_points  # noqa: E402
from tenseg_sim.outputs.summary import followed_plan, outcome, rows_margin, status_title  # noqa: E402
from tenseg_sim.path.grid import occupancy, workspace_radius  # noqa: E402
from tenseg_sim.path.planning import PlannedPath  # noqa: E402
from tenseg_sim.robot import geometry  # noqa: E402

#: Grids with at most this many nodes show their blocked nodes.
MAX_NODES_SHOWN = 80 * 80
#: Legend labels of the planner's circles: obstacles inflated by the disk cover, and the fixed base.
INFLATED_LABEL = "obstacle inflated by sqrt(a²+b²) + margin"
BASE_LABEL = "keep-out disk of the base"
#: Size of the run summary and the comparison [in] (at :data:`DPI`: 1408 x 726 px), whatever the run.
RUN_FIGSIZE = (12.8, 6.6)
#: Resolution of the figures [dots per inch].
DPI = 110
#: Font size of the legends [pt].
LEGEND_SIZE = 9
#: Angles of a whole circle [rad].
FULL = np.linspace(0.0, 2.0 * np.pi, 361)


def draw_scene(ax: plt.Axes, scenario: Scenario, path: PlannedPath | None = None,
               box: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """Obstacles, their inflation, the base's keep-out disk, the workspace edge and the goal on ``ax``.

    Args:
        ax: The axes.
        scenario: The obstacles, the robot's reach and the goal.
        path: The planned path, whose circles (obstacles inflated, and the base) are drawn dashed.
        box: ``(lo, hi)`` [m]: the reach limit is drawn only inside it (:func:`reach_arc`);
            ``None``: the whole circle.
    """
    for k, ob in enumerate(scenario.obstacles):
        ax.add_patch(Circle(ob.center, ob.radius, color="0.45", zorder=2, label="obstacle" if k == 0 else None))
    if path is not None:
        for c, r, name in zip(path.circles.centers, path.circles.radii, path.circles.labels, strict=True):
            base = name == "base"
            label = INFLATED_LABEL if name == "obstacles[0]" else BASE_LABEL if base else None
            ax.add_patch(Circle(c, r, fill=False, ls=":" if base else "--", lw=0.9, color="0.25" if base else "0.35",
                                zorder=2, label=label))
    ax.plot(*reach_arc(workspace_radius(scenario), box).T, ls=(0, (1, 2)), lw=1.0, color="tab:green",
            label="reach limit (planner)")
    ax.plot(*scenario.goal, "*", ms=13, color="tab:red", mec="k", mew=0.5, zorder=6, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def reach_arc(radius: float, box: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Points of the circle ``radius`` [m] about the base, shape (k, 2) [m].

    With a ``box`` ``(lo, hi)`` [m], only the parts inside it, separated by NaN rows: framed with a
    pad about the box, the arc then ends inside the frame instead of being cut by it.
    """
    arc = radius * np.column_stack((np.cos(FULL), np.sin(FULL)))
    if box is not None:
        arc[~np.all((arc >= box[0]) & (arc <= box[1]), axis=1)] = np.nan
    return arc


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
    """The legend of ``ax`` under the figure, where it hides nothing (needs ``layout="constrained"``)."""
    ax.figure.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncol=4, fontsize=LEGEND_SIZE,
                     frameon=False)


def set_extent(ax: plt.Axes, lo: np.ndarray, hi: np.ndarray) -> None:
    """Axis limits from a bounding box [m] (see :func:`tenseg_sim.outputs.camera.scene_extent`)."""
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])


def snapshot_indices(result, snapshots: int) -> np.ndarray:
    """Records at ``snapshots`` instants evenly spaced along the body's motion, not in time.

    The motion is the mean travel of the body's vertices, summed over the records, so a pause
    (the hold at the goal, a stop) adds no snapshot that repeats the one before it; a body that
    never moves gets one.
    """
    tr, r = result.trajectory.arrays(), result.scenario.robot
    body = np.array([geometry.triangles(q, r.a, r.b).reshape(-1, 2) for q in tr["q"]])
    moved = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(body, axis=0), axis=2).mean(axis=1))))
    marks = np.linspace(0.0, moved[-1], snapshots)
    return np.unique(np.minimum(np.searchsorted(moved, marks), len(moved) - 1))


def draw_snapshots(ax: plt.Axes, result, snapshots: int) -> None:
    """The body at ``snapshots`` instants (:func:`snapshot_indices`), a colour each, and a colour bar of their times."""
    tr = result.trajectory.arrays()
    index = snapshot_indices(result, snapshots)
    colors = plt.get_cmap("viridis")(np.linspace(0.0, 1.0, len(index)))
    for i, color in zip(index, colors, strict=True):
        draw_body(ax, result.scenario, tr["q"][i], color=color, alpha=0.8)
    norm = BoundaryNorm(np.arange(len(index) + 1), len(index))
    bar = ax.figure.colorbar(ScalarMappable(norm, ListedColormap(colors)), cax=ax.inset_axes([1.02, 0.0, 0.035, 1.0]),
                             ticks=np.arange(len(index)) + 0.5)  # as tall as the scene, whatever its aspect
    bar.ax.set_yticklabels([f"{t:.2f}" for t in tr["t"][index]])
    bar.set_label("time of the body snapshot [s]")


def clearance_panel(ax: plt.Axes, result) -> None:
    """Clearance to the obstacles and between links [mm], the rows' margin and contact."""
    tr, margin = result.trajectory.arrays(), rows_margin(result.controller)
    if not np.isfinite(tr["clearance"]).any():
        ax.text(0.5, 0.5, "no obstacles", transform=ax.transAxes, ha="center", va="center", color="0.4")
        ax.set_yticks([])
        return
    low = float(np.nanmin(tr["clearance"]))
    ax.plot(tr["t"], tr["clearance"] * 1e3, color="tab:blue", lw=1.4,
            label=f"to the obstacles (MuJoCo), min {low * 1e3:.1f} mm")
    if margin is not None:
        ax.axhline(margin * 1e3, color="tab:blue", ls="--", lw=0.9,
                   label=f"margin of the obstacle rows, {margin * 1e3:g} mm")
    ax.axhline(0.0, color="k", lw=0.8, label="contact")
    ax.set_ylabel("clearance [mm]")
    ax.legend(fontsize=LEGEND_SIZE)


def goal_panel(ax: plt.Axes, result) -> None:
    """Distance of the end effector from the goal [mm], log scale, and the goal tolerance."""
    tr, tol = result.trajectory.arrays(), result.controller.loop.goal_tolerance
    dist = np.maximum(np.linalg.norm(tr["ee"] - np.asarray(result.scenario.goal), axis=1), 1e-6) * 1e3
    ax.semilogy(tr["t"], dist, color="tab:red", lw=1.4, label="end effector to the goal (MuJoCo)")
    ax.axhline(tol * 1e3, color="tab:red", ls="--", lw=0.9, label=f"goal tolerance, {tol * 1e3:g} mm")
    ax.set_ylabel("distance to the goal [mm]")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=LEGEND_SIZE)


def save(fig: plt.Figure, out: str | Path) -> None:
    """Write ``fig`` at its own size (lay it out with ``layout="constrained"``) and close it."""
    fig.savefig(out)
    plt.close(fig)


def plot_run(result, out: str | Path, snapshots: int = 6) -> None:
    """Write a run summary (:func:`run_figure`) to ``out`` (PNG, :data:`RUN_FIGSIZE` at :data:`DPI`)."""
    save(run_figure(result, snapshots), out)


def draw_paths(ax: plt.Axes, result, color: str | None = None, label: str | None = None) -> None:
    """The executed end-effector path (solid, wide, pale) under the plan the run followed (dashed, on top).

    Where they coincide both stay visible. Without ``color``: the executed path red, the plan black,
    each with its own label (the plan's from :func:`~tenseg_sim.outputs.summary.followed_plan`);
    with it (several runs on one axes), both in ``color``, the executed path paler, labelled ``label``.
    """
    plan, plan_label = followed_plan(result)
    executed = result.trajectory.arrays()["ee"]
    ax.plot(*executed.T, "-", lw=2.6, alpha=0.75 if color is None else 0.4, color=color or "tab:red", zorder=4,
            solid_capstyle="round", label=label or "executed end-effector path")
    if len(plan):
        ax.plot(*plan.T, ls=(0, (4, 2)), lw=1.1, color=color or "k", zorder=5,
                label=plan_label if color is None else None)


def run_figure(result, snapshots: int = 6) -> plt.Figure:
    """A run summary: scene, the plan followed and the executed path, the body at several instants, clearance.

    The figure has a fixed size (:data:`RUN_FIGSIZE`); its title is the run's short status
    (:func:`~tenseg_sim.outputs.summary.status_title`, at most two lines). The scene is framed on
    everything that appears during the run, the planner's circles and the reach limit over the
    directions the run covers.

    Args:
        result: A :class:`tenseg_sim.sim.simulation.RunResult`.
        snapshots: Number of body poses drawn (fewer where the body paused).

    Returns:
        The figure (close it with ``matplotlib.pyplot.close``).
    """
    sc, m = result.scenario, result.metrics
    fig, axes = plt.subplot_mosaic([["scene", "clearance"], ["scene", "goal"]], figsize=RUN_FIGSIZE, dpi=DPI,
                                   layout="constrained", width_ratios=[1.35, 1])
    ax, clearance, goal = axes["scene"], axes["clearance"], axes["goal"]
    goal.sharex(clearance)
    frame = content_frame([result])
    draw_scene(ax, sc, result.path, inset(frame))
    draw_snapshots(ax, result, snapshots)
    draw_paths(ax, result)
    set_extent(ax, *frame)
    legend_below(ax)
    clearance_panel(clearance, result)
    goal_panel(goal, result)
    fig.suptitle(status_title(f"{sc.name} / {m['controller']}", m), fontsize=11)
    return fig


def content_frame(results) -> tuple[np.ndarray, np.ndarray]:
    """The scene panel's frame ``(lo, hi)`` [m]: the :func:`~tenseg_sim.outputs.camera.padded_box` of what it draws.

    That is the runs' :func:`~tenseg_sim.outputs.camera.scene_points` and the planner's circles of
    the first run, so that no circle is cut.
    """
    points = [scene_points(results)]
    if results[0].path is not None:
        c, r = results[0].path.circles.centers, results[0].path.circles.radii[:, None]
        points += [c - r, c + r]
    return padded_box(np.vstack(points))


def inset(box: tuple[np.ndarray, np.ndarray], fraction: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
    """``box`` shrunk by ``fraction`` of its size on every side: where a line must end to stay clear of the frame."""
    lo, hi = box
    gap = fraction * float(np.max(hi - lo))
    return lo + gap, hi - gap


def plot_comparison(results, labels, out: str | Path) -> None:
    """Write one figure of several runs of a scenario: every executed path overlaid, and their clearance.

    Args:
        results: :class:`tenseg_sim.sim.simulation.RunResult` objects of the same scenario.
        labels: A name per run (the legend).
        out: PNG file to write.
    """
    sc = results[0].scenario
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=RUN_FIGSIZE, dpi=DPI, layout="constrained",
                                  gridspec_kw={"width_ratios": [1.3, 1]})
    frame = content_frame(results)
    draw_scene(ax, sc, results[0].path, inset(frame))
    draw_body(ax, sc, np.asarray(sc.start), color="0.75", alpha=0.6)
    for k, (result, label) in enumerate(zip(results, labels, strict=True)):
        tr, color, m = result.trajectory.arrays(), f"C{k}", result.metrics
        draw_paths(ax, result, color, f"{label}: {outcome(m)}")
        if np.isfinite(tr["clearance"]).any():
            ax2.plot(tr["t"], tr["clearance"] * 1e3, color=color, label=label)
    set_extent(ax, *frame)
    fig.suptitle(f"{sc.name}: executed end-effector paths (dashed: the plan each followed)", fontsize=11)
    legend_below(ax)
    if sc.obstacles:
        ax2.axhline(0.0, color="k", lw=0.8)
        ax2.set_ylabel("min clearance (MuJoCo) [mm]")
        ax2.legend(fontsize=LEGEND_SIZE)
    else:
        ax2.text(0.5, 0.5, "no obstacles", transform=ax2.transAxes, ha="center", va="center", color="0.4")
    ax2.set_xlabel("time [s]")
    save(fig, out)
