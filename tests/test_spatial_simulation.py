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

#: A wall of spheres across the chain's way in the xy-plane, a gap above it too narrow for the body.
SQUEEZE = {
    "name": "squeeze",
    "robot": {"kind": "spatial", "segments": 6, "a": 0.03, "b": 0.05},
    "goal": {"position": [0.45, 0.0, 0.12]},
    "obstacles": [{"center": [0.32, y, z], "radius": 0.05}
                  for y in (-0.1, 0.0, 0.1) for z in (-0.05, 0.05)]
                 + [{"from": [0.32, -0.2, 0.2], "to": [0.32, 0.2, 0.2], "radius": 0.05}],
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


def test_the_contact_check_fires_on_a_controller_without_obstacle_rows():
    sc = load_scenario("spatial-default")
    m = simulation.run(sc, "pinv").metrics
    assert m["contacts"] > 0 and not m["success"]
    assert "contacts" in m["reason"]


def test_a_gap_too_narrow_for_the_body_stops_the_run_safely():
    sc = SpatialScenario.from_dict(SQUEEZE)
    m = simulation.run(sc, "global").metrics
    assert not m["success"]
    assert m["contacts"] == 0 and m["self_contacts"] == 0
    assert m["reason"].startswith(("stalled", "timeout")), m["reason"]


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
