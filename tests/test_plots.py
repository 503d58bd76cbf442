import matplotlib.pyplot as plt
import numpy as np
import pytest

from tenseg_sim.outputs import plots
from tenseg_sim.robot import geometry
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
    assert any(a.get_ylabel() == "time of the body snapshot [s]" for a in fig.axes)  # the colour bar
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
