"""The spatial closed loop: the shipped scenario reached without contact, the check firing, safe stops, outputs."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from tenseg_sim.cli import main
from tenseg_sim.config.loading import load_scenario
from tenseg_sim.config.spatial_scenario import SpatialScenario
from tenseg_sim.sim import simulation, spatial_model

pytestmark = pytest.mark.xdist_group("spatial")

#: A capsule across the body's sweep in the chain's plane: the local method cannot lift the body over it.
ACROSS = {
    "name": "across",
    "robot": {"kind": "spatial", "segments": 12, "a": 0.03, "b": 0.05},
    "start": {"q": [0.16, 0.0] * 6},
    "goal": {"position": [0.8, -0.35, 0.2]},
    "obstacles": [{"center": [0.9, 0.111, 0.1], "radius": 0.06},
                  {"from": [0.65, 0.0, -0.02], "to": [1.12, 0.0, -0.02], "radius": 0.04},
                  {"center": [0.62, -0.12, 0.2], "radius": 0.05}],
}


@pytest.fixture(scope="module")
def default_run():
    sc = load_scenario("spatial-default")
    return simulation.run(sc, "global")


def test_the_shipped_spatial_scenario_reaches_its_goal_without_any_contact(default_run):
    m = default_run.metrics
    assert m["success"], m["reason"]
    assert m["contacts"] == 0 and m["self_contacts"] == 0 and m["snap_throughs"] == 0
    assert m["min_clearance"] > 0.0
    assert m["final_error"] <= default_run.controller.loop.goal_tolerance


def test_the_spatial_run_leaves_the_plane_to_go_round_the_obstacles(default_run):
    ee = default_run.trajectory.arrays()["ee"]
    start = default_run.scenario.goal
    assert np.abs(ee[:, 2]).max() > 0.03  # out of the xy-plane by more than 3 cm
    assert len(start) == 3


def test_mujocos_clearance_never_falls_below_zero_and_the_reference_keeps_the_rows_margin(default_run):
    tr = default_run.trajectory.arrays()
    assert np.all(tr["clearance"] > 0.0)
    margin = default_run.controller.step.margin
    assert np.min(tr["ref_clearance"]) >= margin / 2 - 1e-9


@pytest.fixture(scope="module")
def across():
    return SpatialScenario.from_dict(ACROSS)


def test_the_contact_check_fires_on_a_controller_without_obstacle_rows(across):
    from tenseg_sim.control.controller import Controller

    # 5 s simulated, not the 40 s budget: the first contact comes at 3.3 s (the rest of the run only adds contacts)
    m = simulation.run(across, Controller.load("pinv").override("loop.timeout", 5.0)).metrics
    assert m["contacts"] > 0 and not m["success"]
    assert "contacts" in m["reason"] and m["first_contact"] is not None
    assert "the pinv solver enforces no rows" in m["reason"] and not m["diagnosis"]["active_rows"]


def test_a_body_the_rows_hold_back_stops_the_local_method_safely_and_says_why(across):
    from tenseg_sim.sim.resolve import resolve

    sc, local = resolve(across, "global", {"strategy.name": "local"})  # the same rows, no joint-space plan
    m = simulation.run(sc, local).metrics
    assert not m["success"]
    assert m["contacts"] == 0 and m["self_contacts"] == 0
    assert m["reason"].startswith("stalled") and "the local strategy does not plan" in m["reason"], m["reason"]
    # the planar loop's diagnosis: the obstacles whose active rows held the last step, by link
    assert m["diagnosis"]["reason"] == m["reason"] and "held back by obstacles[0] (link_" in m["reason"]
    assert m["diagnosis"]["active_rows"]["obstacle_clearance"] and 0.0 < m["diagnosis"]["relaxed_share"] < 1.0


def test_the_global_strategy_plans_round_what_holds_the_local_method_back(across):
    m = simulation.run(across, "global").metrics
    assert m["success"], m["reason"]
    assert m["contacts"] == 0 and m["self_contacts"] == 0
    # the end-effector driver first, then joint paths: a stall on the way is recovered by planning again, and
    # whether one comes depends on the last bits of numpy's and OpenBLAS's kernels (AVX2 or AVX-512 machines)
    drivers = m["strategy"]["drivers"]
    assert drivers[0] == "end_effector" and len(drivers) > 1 and set(drivers[1:]) == {"joint_path"}, drivers
    assert m["motion_plan_time"] > 0.0


def test_without_an_end_effector_path_global_plans_in_joint_space_from_the_start_and_paper_refuses(
        across, monkeypatch):
    """As the planar ``_plan``: a lattice that finds no path ends the local method's run before it starts; the
    global strategy records why and plans the whole body from the start, and reaches the goal."""
    from tenseg_sim.errors import PlanningError
    from tenseg_sim.sim import spatial_simulation

    def no_path(scenario, ctl):
        raise PlanningError("no path on the full 101x41x41 lattice either (a stand-in)")

    monkeypatch.setattr(spatial_simulation, "plan", no_path)
    with pytest.raises(PlanningError, match="a stand-in"):
        simulation.run(across, "paper")
    result = simulation.run(across, "global")
    m = result.metrics
    assert m["success"], m["reason"]
    assert m["contacts"] == 0 and m["self_contacts"] == 0
    assert m["strategy"]["drivers"] == ["joint_path"] and len(m["strategy"]["plans"]) == 1
    assert m["strategy"]["plans"][0]["from"] == 0.0
    assert m["planned_length"] is None and m["planner"]["fallback"].startswith("no end-effector path (no path on")
    assert result.planned.shape == (0, 3)


def test_the_cli_writes_a_spatial_run_folder(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "spatial-default", "--out", str(out), "--no-video", "--quiet"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["success"] and m["contacts"] == 0
    header = next(csv.reader((out / "trajectory.csv").open()))
    assert "ee_z [m]" in header
    again = load_scenario(out / "scenario.toml")
    assert isinstance(again, SpatialScenario)
    assert again == load_scenario("spatial-default")
    assert (out / "plot.png").stat().st_size > 10_000
    assert spatial_model.compile_model(again).nu == 2 * again.robot.segments


@pytest.fixture(scope="module")
def tiny_run():
    from dataclasses import replace

    from tenseg_sim.control.controller import Controller
    from tenseg_sim.sim.warmup import TINY_SPATIAL

    ctl = Controller.load("global")
    return simulation.run(SpatialScenario.from_dict(TINY_SPATIAL), replace(ctl, loop=replace(ctl.loop, timeout=0.5)))


@pytest.mark.parametrize("view", ["oblique", "orbit"])
def test_the_spatial_video_shows_the_run_from_a_three_quarter_camera(tiny_run, tmp_path, view):
    import imageio.v2 as imageio

    from tenseg_sim.outputs import spatial_video

    out = tmp_path / "run.mp4"
    frames = spatial_video.render_video(tiny_run, out, width=160, height=120, fps=10, progress=False, view=view)
    reader = imageio.get_reader(str(out))
    images = [reader.get_data(k) for k in range(reader.count_frames())]
    assert len(images) == frames > 1 and images[0].shape == (120, 160, 3)
    assert images[0].std() > 10  # a scene, not a blank frame


def test_an_unknown_spatial_view_is_refused(tiny_run, tmp_path):
    from tenseg_sim.errors import UnknownNameError
    from tenseg_sim.outputs import spatial_video

    with pytest.raises(UnknownNameError, match="oblique, orbit"):
        spatial_video.render_video(tiny_run, tmp_path / "x.mp4", view="top")


def test_the_cli_plans_and_checks_a_spatial_scenario(tmp_path, capsys):
    assert main(["plan", "spatial-default", "--out", str(tmp_path)]) in (0, None)
    path = json.loads((tmp_path / "path.json").read_text())
    assert path["method"] == "dp" and len(path["points"][0]) == 3
    assert np.allclose(path["points"][-1], load_scenario("spatial-default").goal)
    assert (tmp_path / "path.png").stat().st_size > 10_000
    assert main(["scenario", "check", "spatial-default"]) in (0, None)
    assert "spatial-default: valid; n = 12" in capsys.readouterr().out
    assert main(["plan", "spatial-default", "--out", str(tmp_path), "--grid", "21", "21"]) == 2


def test_compare_takes_a_spatial_scenario(tmp_path):
    from dataclasses import replace

    from tenseg_sim.control.controller import Controller
    from tenseg_sim.sim.warmup import TINY_SPATIAL
    from tenseg_sim.studies.compare import compare

    short = [replace(c, loop=replace(c.loop, timeout=0.5)) for c in map(Controller.load, ("global", "paper"))]
    rows = compare(SpatialScenario.from_dict(TINY_SPATIAL), short, tmp_path)
    assert [r["controller"] for r in rows] == ["global", "paper"]
    assert all(r["contacts"] == 0 for r in rows)
    assert (tmp_path / "compare.png").stat().st_size > 10_000
    assert "ee_z [m]" in (tmp_path / "global" / "trajectory.csv").read_text().splitlines()[0]


def test_a_segments_override_resamples_a_spatial_start_axis_by_axis():
    from tenseg_sim.sim.resolve import resolve

    sc, _ = resolve("spatial-default", None, {"segments": 16})
    assert sc.robot.segments == 16 and len(sc.start) == 16
    q = np.asarray(sc.start)
    assert np.all(q[1::2] == 0.0)  # the start's pitch hinges were straight: they stay so
    assert np.isclose(q[0::2].sum(), 6 * 0.16)  # and its yaw curl keeps its whole turn


def test_with_gravity_on_the_tracker_holds_the_chain_along_the_same_motion(default_run):
    from dataclasses import replace

    sc = default_run.scenario
    heavy = replace(sc, robot=replace(sc.robot, gravity=True))
    m = simulation.run(heavy, default_run.controller).metrics
    assert m["success"] and m["contacts"] == 0 and m["saturated_steps"] == 0
    assert m["max_tracking_error"] < 2 * default_run.metrics["max_tracking_error"] + 1e-3


def test_the_gate_holds_the_reference_while_the_body_lags_into_its_clearance():
    from tenseg_sim.sim.resolve import resolve

    fast = {"loop.speed": 1.0, "tracking.bandwidth": 1.0}  # a reference far faster than the body follows
    loose = {**fast, "loop.slow_error": 0.97, "loop.stop_error": 0.98, "loop.fault_error": 0.99}
    gated = simulation.run(*resolve("spatial-default", "global", fast)).metrics
    ungated = simulation.run(*resolve("spatial-default", "global", loose)).metrics
    assert gated["contacts"] == 0 and gated["step_status"]["held"] > 0
    assert gated["min_clearance"] > 0.01  # the rows' margin kept by MuJoCo's body too
    assert ungated["min_clearance"] < 0.006  # without the gate the lagging body eats into it


def test_the_spatial_loop_brakes_its_reference_to_a_stop_before_it_holds_at_the_goal():
    """clutter-1008 (23 modules) ends with hinge 1 at its working limit: stopped at once, hinge 1 snapped through."""
    from tenseg_sim.studies.spatial_benchmark import SPATIAL_CATEGORIES

    result = simulation.run(SPATIAL_CATEGORIES["clutter"].make(1008).scenario, "global")
    m, tr = result.metrics, result.trajectory.arrays()
    assert m["success"] and m["snap_throughs"] == 0 and m["contacts"] == 0 and m["self_contacts"] == 0
    steps = np.abs(np.diff(tr["q_ref"][tr["phase"] == "hold"], axis=0)).max(axis=1)
    assert steps[0] > 0.0 and steps[-1] == 0.0  # it braked, then stood
