"""Figures: planned paths (like the paper's Fig. 3) and run summaries."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from tenseg_sim import geometry  # noqa: E402
from tenseg_sim.grid import occupancy, workspace_radius  # noqa: E402
from tenseg_sim.planning import PlannedPath  # noqa: E402
from tenseg_sim.scenario import Scenario  # noqa: E402

#: Grids with at most this many nodes show their blocked nodes.
MAX_NODES_SHOWN = 80 * 80


def draw_scene(ax: plt.Axes, scenario: Scenario, path: PlannedPath | None = None) -> None:
    """Obstacles, their inflation, the workspace edge and the goal on ``ax``."""
    for ob in scenario.obstacles:
        ax.add_patch(Circle(ob.center, ob.radius, color="0.45", zorder=2))
    if path is not None:
        for c, r in zip(path.circles.centers, path.circles.radii, strict=True):
            ax.add_patch(Circle(c, r, fill=False, ls="--", lw=0.8, color="0.3", zorder=2))
    ax.add_patch(Circle((0, 0), workspace_radius(scenario), fill=False, ls=":", lw=0.8, color="tab:green"))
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

    Shows obstacles and their inflation, the grid's extent, blocked nodes on
    small grids, the start pose, the coarse path (coarse-to-fine) and the path.
    """
    fig, ax = plt.subplots(figsize=(7, 6), dpi=120)
    draw_scene(ax, scenario, path)
    draw_body(ax, scenario, np.asarray(scenario.start), alpha=0.5)
    g = path.grid
    corners = g.points(np.array([0, 0, g.rows - 1, g.rows - 1]), np.array([0, g.cols - 1, g.cols - 1, 0]))
    ax.add_patch(Polygon(corners, closed=True, fill=False, lw=0.8, color="tab:purple", label="grid extent"))
    if g.rows * g.cols <= MAX_NODES_SHOWN:
        blocked = occupancy(g, path.circles, workspace_radius(scenario))
        pts = g.nodes()
        ax.plot(*pts[blocked].T, ".", ms=2, color="tab:red", alpha=0.5, label="blocked nodes")
        ax.plot(*pts[~blocked].T, ".", ms=1, color="0.6", alpha=0.5)
    if path.coarse is not None:
        ax.plot(*path.coarse.waypoints.T, "-", lw=1, color="tab:orange", label="coarse path")
    ax.plot(*path.waypoints.T, "-", lw=2, color="tab:blue", label=f"{path.method} path, {path.length:.4f} m")
    ax.plot(*g.start, "o", color="tab:blue", zorder=5, label="start")
    reach = scenario.robot.reach
    lo = np.clip(np.minimum(corners.min(axis=0), [-0.1 * reach, -0.2 * reach]), -1.05 * reach, None)
    hi = np.clip(np.maximum(corners.max(axis=0), [0.2 * reach, 0.2 * reach]), None, 1.05 * reach)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_title(f"{scenario.name}: grid {g.rows}x{g.cols}, {path.time_s * 1e3:.1f} ms")
    ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def plot_run(result, out: str | Path, snapshots: int = 6) -> None:
    """Write a run summary: scene, planned and executed paths, the body at several instants, clearance.

    Args:
        result: A :class:`tenseg_sim.simulation.RunResult`.
        out: PNG file to write.
        snapshots: Number of body poses drawn.
    """
    sc, tr = result.scenario, result.trajectory.arrays()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5.5), dpi=110, gridspec_kw={"width_ratios": [1.2, 1]})
    draw_scene(ax, sc, result.path)
    cmap = plt.get_cmap("viridis")
    for k, i in enumerate(np.linspace(0, len(tr["t"]) - 1, snapshots).astype(int)):
        draw_body(ax, sc, tr["q"][i], color=cmap(k / max(1, snapshots - 1)), alpha=0.55)
    ax.plot(*result.path.waypoints.T, "--", lw=1.5, color="tab:orange", label="planned path", zorder=4)
    ax.plot(*tr["ee"].T, "-", lw=1.5, color="tab:red", label="executed path", zorder=4)
    reach = sc.robot.reach
    pts = np.vstack((tr["ee"], result.path.waypoints, [[0, 0]]))
    lo, hi = pts.min(axis=0) - 0.25 * reach, pts.max(axis=0) + 0.25 * reach
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    m = result.metrics
    ax.set_title(f"{sc.name} / {m['controller']}: {'success' if m['success'] else 'stopped'}, "
                 f"{m['contacts']} contacts", fontsize=10)
    ax.legend(loc="lower left", fontsize=7)
    if np.isfinite(tr["clearance"]).any():
        ax2.plot(tr["t"], tr["clearance"] * 1e3, color="tab:blue", label="min clearance (MuJoCo)")
        ax2.axhline(0.0, color="k", lw=0.8)
        ax2.set_ylabel("clearance [mm]")
    ax2.set_xlabel("time [s]")
    ax2b = ax2.twinx()
    ax2b.plot(tr["t"], np.linalg.norm(tr["ee"] - np.asarray(sc.goal), axis=1), color="tab:red", lw=1,
              label="distance to goal")
    ax2b.set_ylabel("distance to goal [m]")
    ax2.set_title(m["reason"], fontsize=9)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def plot_sweep(rows: list[dict], out: str | Path) -> list[Path]:
    """Summary plots of a sweep against the number of segments, one line per controller.

    Writes ``success_rate.png``, ``min_clearance.png``, ``control_step_time.png`` and
    ``joint_motion.png`` in ``out``; returns their paths.
    """
    out = Path(out)
    panels = [("success_rate", "success rate", lambda rs: np.mean([bool(r["success"]) for r in rs])),
              ("min_clearance", "min clearance [mm] (median)", lambda rs: _median(rs, "min_clearance", 1e3)),
              ("control_step_time", "control step [us] (median)", lambda rs: _median(rs, "control_step_us", 1.0)),
              ("joint_motion", "joint motion [rad^2] (median)", lambda rs: _median(rs, "joint_motion", 1.0))]
    controllers = sorted({str(r.get("controller", "daqp")) for r in rows})
    written = []
    for name, label, stat in panels:
        fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
        for c in controllers:
            mine = [r for r in rows if str(r.get("controller", "daqp")) == c and r.get("segments") is not None]
            ns = sorted({int(r["segments"]) for r in mine})
            ys = [stat([r for r in mine if int(r["segments"]) == n]) for n in ns]
            ax.plot(ns, ys, "o-", ms=3, label=c)
        ax.set_xlabel("segments n")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = out / f"{name}.png"
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written


def _median(rows: list[dict], key: str, scale: float) -> float:
    values = [float(r[key]) * scale for r in rows
              if isinstance(r.get(key), (int, float)) and not isinstance(r[key], bool)]
    return float(np.median(values)) if values else float("nan")
