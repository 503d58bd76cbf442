from dataclasses import replace

import imageio.v3 as iio
import matplotlib.pyplot as plt
import numpy as np
import pytest

from tenseg_sim.outputs import plots, summary
from tenseg_sim.robot import geometry, kinematics
from tenseg_sim.studies import sweep_plots

pytestmark = pytest.mark.xdist_group("shipped_runs")  # shares conftest's shipped_run with tests/test_simulation.py


@pytest.fixture(scope="module")
def default_run(shipped_run):
    return shipped_run("default", "daqp")  # conftest: shared with any test that runs default under daqp


def _every_vertex(result):
    r = result.scenario.robot
    return np.vstack([geometry.triangles(q, r.a, r.b).reshape(-1, 2) for q in result.trajectory.arrays()["q"]])


def test_the_run_plot_frames_every_body_pose_obstacle_and_the_path(default_run):
    """Bug: the default run's plot stopped near y = -0.25 m while the body went lower."""
    fig = plots.run_figure(default_run)
    ax = fig.axes[0]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    pts = np.vstack([_every_vertex(default_run), default_run.path.waypoints, [default_run.scenario.goal]])
    for ob in default_run.scenario.obstacles:
        pts = np.vstack([pts, np.asarray(ob.center) + ob.radius * np.array([[1, 1], [-1, -1]])])
    assert x0 < pts[:, 0].min() and pts[:, 0].max() < x1 and y0 < pts[:, 1].min() and pts[:, 1].max() < y1
    plt.close(fig)


def test_the_run_plot_explains_its_colours_and_dashed_circles(default_run):
    fig = plots.run_figure(default_run)
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert any("inflated" in s for s in labels) and any("reach" in s for s in labels)
    assert [a.get_ylabel() for a in fig.axes[0].child_axes] == ["time of the body snapshot [s]"]  # the colour bar
    plt.close(fig)


def test_a_failed_run_with_a_long_reason_keeps_the_figure_size_and_a_short_wrapped_status(default_run, tmp_path):
    """Bug: the whole reason became a panel's title and widened the PNG (1,629 to 5,208 px)."""
    reason = "no progress for 2 s (goal 0.42 m away): " + "held back by obstacles[1] (joint centre 8); " * 20
    failed = replace(default_run, metrics={**default_run.metrics, "success": False, "reason": reason, "contacts": 3})
    plots.plot_run(default_run, tmp_path / "ok.png")
    plots.plot_run(failed, tmp_path / "failed.png")
    size = tuple(round(x * plots.DPI) for x in reversed(plots.RUN_FIGSIZE))
    assert iio.imread(tmp_path / "ok.png").shape[:2] == iio.imread(tmp_path / "failed.png").shape[:2] == size
    fig = plots.run_figure(failed)
    title = fig.get_suptitle().splitlines()
    assert title == ["default / daqp \u2013 stopped: no progress for 2 s, 3 contacts"]
    assert all(not a.get_title() for a in fig.axes)  # no panel repeats the reason
    long = plots.run_figure(replace(failed, metrics={**failed.metrics, "reason": "x" * 500}))
    assert len(long.get_suptitle().splitlines()) == 2
    assert max(map(len, long.get_suptitle().splitlines())) <= summary.STATUS_WIDTH
    plt.close("all")


def _line(ax, label):
    return next(line for line in ax.lines if line.get_label() == label)


def test_the_plan_is_drawn_dashed_over_the_executed_path(default_run):
    """Bug: the planned path hid under the executed one where they coincide."""
    fig = plots.run_figure(default_run)
    ax = fig.axes[0]
    plan, executed = _line(ax, "planned end-effector path"), _line(ax, "executed end-effector path")
    assert plan.get_zorder() > executed.get_zorder() and plan.get_linewidth() < executed.get_linewidth()
    assert plan.get_linestyle() == "--" and np.allclose(plan.get_xydata(), default_run.path.waypoints)
    plt.close(fig)


def test_a_run_that_followed_a_joint_space_plan_draws_that_plan_not_the_end_effector_path(default_run):
    """Bug: under `global` on a joint path, the orange end-effector path was one the robot never followed."""
    strategy = {"strategy": "global", "drivers": ["joint_path", "end_effector"]}
    joint = replace(default_run, metrics={**default_run.metrics, "strategy": strategy})
    fig = plots.run_figure(joint)
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert "planned end-effector path" not in labels
    plan = _line(fig.axes[0], "joint-space plan (reference tip)").get_xydata()
    b = default_run.scenario.robot.b
    assert np.allclose(plan, [kinematics.forward(q, b)[1] for q in default_run.trajectory.arrays()["q_ref"]])
    plt.close(fig)


def test_the_base_keep_out_disk_is_labelled_and_no_circle_or_arc_is_cut_by_the_frame(default_run):
    """Bugs: the base's disk was an unlabelled "inflated obstacle"; the frame cut circles and the reach arc."""
    fig = plots.run_figure(default_run)
    ax = fig.axes[0]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    base = [p for p in ax.patches if p.get_label() == plots.BASE_LABEL]
    assert len(base) == 1 and np.allclose(base[0].center, [default_run.scenario.robot.b, 0.0])
    assert sum(p.get_label() == plots.INFLATED_LABEL for p in ax.patches) == 1  # one legend entry for the obstacles
    for c, r in zip(default_run.path.circles.centers, default_run.path.circles.radii, strict=True):
        assert x0 < c[0] - r and c[0] + r < x1 and y0 < c[1] - r and c[1] + r < y1
    arc = _line(ax, "reach limit (planner)").get_xydata()
    arc = arc[np.isfinite(arc).all(axis=1)]
    assert len(arc) > 10 and (arc[:, 0] > x0).all() and (arc[:, 0] < x1).all() and (arc[:, 1] > y0).all()
    assert (arc[:, 1] < y1).all()
    plt.close(fig)


def test_the_legend_is_readable_and_clear_of_the_axis_labels(default_run):
    """Bug: the legend was about 7 pt and collided with the x-axis label."""
    fig = plots.run_figure(default_run)
    fig.canvas.draw()
    legend, renderer = fig.legends[0], fig.canvas.get_renderer()
    assert min(t.get_fontsize() for t in legend.get_texts()) >= 9
    box = legend.get_window_extent(renderer)
    for ax in fig.axes:
        for label in (ax.xaxis.label, ax.yaxis.label):
            assert not box.overlaps(label.get_window_extent(renderer)), label.get_text()
    plt.close(fig)


def test_snapshots_are_spread_along_the_motion_so_a_pause_repeats_no_pose(default_run):
    """Bug: snapshots at neighbouring times (the hold at the goal) were hard to tell apart."""
    tr = default_run.trajectory
    hold = len(tr.t)
    paused = replace(tr, t=tr.t + [tr.t[-1] + 0.01 * (k + 1) for k in range(hold)], q=tr.q + [tr.q[-1]] * hold)
    run = replace(default_run, trajectory=paused)
    index = plots.snapshot_indices(run, 6)
    r, q = run.scenario.robot, paused.q
    gaps = [np.linalg.norm(geometry.triangles(q[i], r.a, r.b) - geometry.triangles(q[j], r.a, r.b), axis=-1).mean()
            for i, j in zip(index[:-1], index[1:], strict=True)]
    assert len(index) == 6 and min(gaps) > 0.5 * max(gaps)
    assert plots.snapshot_indices(replace(run, trajectory=replace(tr, q=[tr.q[0]] * len(tr.q))), 6).tolist() == [0]


def test_the_time_panels_are_in_millimetres_with_labelled_curves_margin_and_tolerance(default_run):
    """Bug: the right panel mixed mm and m, its blue curve was unlabelled, and it had no margin line."""
    fig = plots.run_figure(default_run)
    clearance, goal = fig.axes[1], fig.axes[2]
    assert clearance.get_ylabel() == "clearance [mm]" and goal.get_ylabel() == "distance to the goal [mm]"
    labels = clearance.get_legend_handles_labels()[1] + goal.get_legend_handles_labels()[1]
    assert len(labels) == len(clearance.lines) + len(goal.lines)  # every curve and line in a legend
    margin = _line(clearance, "margin of the obstacle rows, 10 mm")
    assert np.allclose(margin.get_ydata(), 10.0)
    assert np.allclose(_line(goal, "goal tolerance, 5 mm").get_ydata(), 5.0)
    tr = default_run.trajectory.arrays()
    measured = _line(goal, "end effector to the goal (MuJoCo)").get_ydata()
    assert np.allclose(measured, 1e3 * np.linalg.norm(tr["ee"] - default_run.scenario.goal, axis=1))
    plt.close(fig)


def test_a_solver_without_obstacle_rows_draws_no_margin(default_run):
    pinv = replace(default_run, controller=replace(default_run.controller, solver="pinv"))
    assert summary.rows_margin(default_run.controller) == pytest.approx(0.01)
    assert summary.rows_margin(pinv.controller) is None
    fig = plots.run_figure(pinv)
    assert not any("margin" in s for s in fig.axes[1].get_legend_handles_labels()[1])
    plt.close(fig)


def test_the_clearance_panel_says_no_obstacles(shipped_run):
    fig = plots.run_figure(shipped_run("free", "daqp"))
    assert "no obstacles" in [t.get_text() for t in fig.axes[1].texts]
    plt.close(fig)


def _sweep_rows(seeds, ns=(3, 4, 5)):
    return [{"controller": c, "segments": n, "seed": k, "success": k % 3 != 0, "min_clearance": 0.02,
             "control_step_us": 100.0, "joint_motion": 0.1, "speed": 0.09} for c in ("daqp", "pinv") for n in ns
            for k in range(seeds)]


def test_sweep_plots_use_integer_ticks_for_n():
    for panel in sweep_plots.SWEEP_PANELS:
        fig = sweep_plots.sweep_figure(_sweep_rows(sweep_plots.SWEEP_BIN_EPISODES), panel)
        ticks = [t for t in fig.axes[0].get_xticks() if 3 <= t <= 5]
        assert ticks == [3, 4, 5] and fig.axes[0].get_xlabel() == "segments n"
        plt.close(fig)


def test_a_sweep_of_two_values_of_n_gets_their_ticks_and_visible_intervals():
    """Bug: two values of n (5 seeds each) made one point at 5.5, ticks at 5.37 to 5.61, and no band."""
    rows = _sweep_rows(5, ns=(5, 6))
    for panel in sweep_plots.SWEEP_PANELS:
        fig = sweep_plots.sweep_figure(rows, panel)
        ax = fig.axes[0]
        assert list(ax.get_xticks()) == [5, 6] and ax.get_xlim() == (4.5, 6.5)
        assert all(len(line.get_xdata()) == 2 for line in ax.lines if line.get_label() in ("daqp", "pinv"))
        plt.close(fig)
    fig = sweep_plots.sweep_figure(rows, "success_rate")
    bars = [c for c in fig.axes[0].collections if c.get_segments()]
    assert len(bars) == 2 and all(len(c.get_segments()) == 2 for c in bars)  # an interval per point
    low, high = np.array(bars[0].get_segments())[:, :, 1].T
    assert (low < 0.6).all() and (high > 0.6).all()
    plt.close(fig)
    fig = sweep_plots.sweep_figure(_sweep_rows(5, ns=(7,)), "success_rate")
    assert list(fig.axes[0].get_xticks()) == [7] and fig.axes[0].get_xlim() == (6.5, 7.5)
    plt.close(fig)


def test_sweep_success_is_binned_with_wilson_bands_and_distinct_lines():
    rows = _sweep_rows(2, ns=range(3, 51))  # two seeds per n: points of 0, 1/2 or 1 unless binned
    fig = sweep_plots.sweep_figure(rows, "success_rate")
    ax = fig.axes[0]
    assert "bins" in ax.get_xlabel()
    assert len(ax.lines[0].get_xdata()) == len(sweep_plots.sweep_bins(list(range(3, 51)), 2)) == 5
    assert len(ax.collections) == 2  # one band per controller
    daqp, pinv = ax.lines
    assert daqp.get_marker() != pinv.get_marker() and daqp.get_linestyle() != pinv.get_linestyle()
    assert not np.allclose(daqp.get_xdata(), pinv.get_xdata())  # offset: equal rates stay visible
    low, high = ax.collections[0].get_paths()[0].vertices[:, 1].min(), 1.0
    assert 0 < low < 2 / 3 < high
    plt.close(fig)
