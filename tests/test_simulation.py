"""The contact-free assertion tests: closed-loop runs in MuJoCo."""

from dataclasses import replace
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tenseg_sim.config import overrides
from tenseg_sim.config.scenario import Obstacle, Scenario
from tenseg_sim.control import adaptation, tracking
from tenseg_sim.control.controller import Controller
from tenseg_sim.errors import PlanningError, ScenarioError, UnknownNameError
from tenseg_sim.outputs import render
from tenseg_sim.robot import body, statics
from tenseg_sim.sim import simulation
from tenseg_sim.sim.recorder import METRICS
from tenseg_sim.studies.generators import generate
from tenseg_sim.studies.random_scenario import random_scenario

SHIPPED = ("default", "narrow-gap", "free", "curl")


def _admitted(name, n):
    sc = Scenario.load(name)
    if n is None:
        return sc
    try:
        return sc.with_robot(segments=n)
    except ScenarioError as exc:
        pytest.skip(f"{name} does not admit n = {n}: {exc}")


# Tests that read conftest's session-scoped ``shipped_run`` (the run of a shipped scenario under a preset, made once
# per worker): one xdist group, so that each such run is made once; tests/test_plots.py is in it too.
SHIPPED_GROUP = pytest.mark.xdist_group("shipped_runs")


@pytest.mark.parametrize("controller", ["paper", "osqp"])
@pytest.mark.parametrize("n", [pytest.param(None, marks=SHIPPED_GROUP), 4, 8, 16], ids=lambda n: f"n{n or 'file'}")
@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenarios_succeed_without_contact(name, n, controller, shipped_run):
    sc = _admitted(name, n)
    try:
        # the file scenario's run is shared (test_no_pose_of_a_safe_run_has_non_adjacent_links_touching reads it too)
        m = (shipped_run(name, controller) if n is None else simulation.run(sc, controller)).metrics
    except PlanningError as exc:
        pytest.skip(f"{name} with n = {n} has no end-effector path: {exc}")
    assert m["contacts"] == 0, m["first_contact"]
    assert m["self_contacts"] == 0, m["first_self_contact"]
    if sc.obstacles:
        assert m["min_clearance"] > 0
    assert m["success"], m["reason"]
    assert m["final_error"] < Controller.load(controller).loop.goal_tolerance + 1e-3


@SHIPPED_GROUP
@pytest.mark.parametrize("controller", ["paper", "osqp", "daqp"])
@pytest.mark.parametrize("name", SHIPPED)
def test_no_pose_of_a_safe_run_has_non_adjacent_links_touching(name, controller, shipped_run):
    """Issue 11: every recorded pose keeps its non-adjacent links apart (analytic distance), and MuJoCo agrees."""
    r = shipped_run(name, controller)
    rb = r.scenario.robot
    analytic = [body.self_clearance(q, rb.a, rb.b) for q in r.trajectory.arrays()["q"]]
    assert min(analytic) > 0 and r.metrics["self_contacts"] == 0 and r.metrics["min_self_clearance"] > 0


def test_without_the_self_rows_the_curl_folds_into_itself_and_the_monitor_says_so():
    ctl = Controller.load("daqp")
    ctl = replace(ctl, step=replace(ctl.step, limits=tuple(x for x in ctl.step.limits if x.name != "self_distance")))
    m = simulation.run(Scenario.load("curl"), ctl).metrics
    assert m["self_contacts"] > 0 and not m["success"] and "self-contacts" in m["reason"]
    assert m["first_self_contact"] is not None and m["min_self_clearance"] < 0


# narrow-gap: conftest's shipped_run, shared with tests/test_testing.py's colliding run (group narrow_gap_daqp)
@pytest.mark.parametrize("name", ["default",
                                  pytest.param("narrow-gap", marks=pytest.mark.xdist_group("narrow_gap_daqp"))])
def test_pinv_baseline_collides_and_the_contact_check_reports_it(name, shipped_run):
    m = shipped_run(name, "pinv").metrics
    assert m["contacts"] > 0 and m["first_contact"] is not None
    assert m["min_clearance"] <= 0
    assert not m["success"] and "contacts" in m["reason"]


def test_run_that_cannot_finish_in_time_stops_safely():
    ctl = Controller.load("daqp")
    ctl = replace(ctl, loop=replace(ctl.loop, timeout=1.0))
    m = simulation.run(Scenario.load("default"), ctl).metrics
    assert not m["success"] and m["reason"].startswith("timeout")
    assert m["contacts"] == 0


def test_run_stuck_behind_a_gap_stops_safely_without_contact():
    """The body cannot follow the end effector through this gap: the loop stalls and holds."""
    base = random_scenario(10, 0, 1)
    sc = Scenario("stuck", base.robot, base.goal, base.start,
                  (Obstacle((0.5936, 0.3332), 0.05), Obstacle((0.6562, 0.6232), 0.05)))
    m = simulation.run(sc, "daqp").metrics
    assert not m["success"] and m["reason"].startswith("no progress")
    assert m["contacts"] == 0 and m["min_clearance"] > 0


@SHIPPED_GROUP
def test_trajectory_is_measured_in_mujoco(shipped_run):
    r = shipped_run("free", "daqp")
    tr = r.trajectory.arrays()
    n = r.scenario.robot.segments
    assert tr["q"].shape[1] == n and tr["u"].shape[1] == 2 * n
    assert np.all(np.diff(tr["t"]) > 0)
    loop = tr["phase"] == "loop"  # a row precedes each step, and one ends the loop; the hold follows
    assert r.metrics["steps"] == loop.sum() - 1 and loop[:loop.sum()].all() and set(tr["phase"]) == {"loop", "hold"}
    assert r.metrics["max_tracking_error"] > 0  # the robot lags its commands, and that is measured


@SHIPPED_GROUP
def test_mp4_decodes_with_expected_frames_and_size(tmp_path, shipped_run):
    r = shipped_run("free", "daqp")
    out = tmp_path / "run.mp4"
    frames = render.render_video(r, out, width=320, height=240, fps=10, progress=False)
    video = iio.imread(out)
    expected = len(render.frame_times(r.trajectory.t[-1], 10))
    assert frames == expected and video.shape == (expected, 240, 320, 3)
    assert video.std() > 1.0  # not a blank picture


def test_unknown_controller_lists_the_presets():
    with pytest.raises(UnknownNameError, match="available: daqp, global, osqp, paper, pinv"):
        simulation.run(Scenario.load("free"), "fastest")


CREEP = Path(__file__).parent / "data" / "creep-20.toml"


# under global: the run tests/test_motion_planning.py's global-strategy test reads too (shipped_run, one group)
@pytest.mark.parametrize("controller", ["paper", "osqp", "daqp", pytest.param("global", marks=SHIPPED_GROUP)])
def test_the_creep_fixture_has_no_contacts_with_any_safe_preset(controller, shipped_run):
    """Issue 9: this start lies inside the disk rows' margin; every safe preset crept into obstacle_5 before."""
    m = (shipped_run(CREEP, controller) if controller == "global" else
         simulation.run(Scenario.load(CREEP), controller)).metrics
    assert m["contacts"] == 0, m["first_contact"]
    assert m["min_clearance"] > 0 and m["min_reference_clearance"] > 0


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 100_000), controller=st.sampled_from(["paper", "daqp"]))
def test_closed_loop_in_random_dense_scenes_never_touches_an_obstacle(seed, controller):
    sc = generate("dense", seed, segments=int(np.random.default_rng(seed).integers(4, 16)))
    ctl = Controller.load(controller)
    ctl = replace(ctl, loop=replace(ctl.loop, timeout=3.0))
    try:
        m = simulation.run(sc, ctl).metrics
    except PlanningError:
        return  # no end-effector path to try; the safety of such scenes is not in question
    assert m["contacts"] == 0, (seed, m["first_contact"])
    assert m["min_clearance"] > 0


def test_a_body_that_does_not_follow_stops_the_reference(monkeypatch):
    """The tracking gate fires: with the springs frozen at the start command the reference must not run away."""
    sc = Scenario.load("narrow-gap")
    held = statics.inverse(sc.start, sc.robot.a, sc.robot.b, sc.robot.stiffness, sc.robot.preload).interleaved()
    monkeypatch.setattr(tracking.Tracker, "command", lambda self, q, *args: (held, np.zeros(q.size, bool)))
    r = simulation.run(sc, "daqp")
    m, tr = r.metrics, r.trajectory.arrays()
    assert not m["success"] and m["contacts"] == 0
    assert m["reason"].startswith(("no progress", "fault"))
    margin = Controller.load("daqp").step.margin
    assert tr["tracking_error"].max() <= Controller.load("daqp").loop.stop_error * margin + 0.003


def test_snap_through_is_counted_and_the_tracker_prevents_it_on_a_lightly_damped_robot(monkeypatch):
    """The check fires: open-loop equilibrium commands whip a lightly damped chain past the tension limit."""
    sc = Scenario.load("free").with_robot(segments=20, damping_ratio=0.2)
    ctl = Controller.load("daqp")
    tracked = simulation.run(sc, ctl).metrics
    assert tracked["snap_throughs"] == 0 and tracked["first_snap_through"] is None and tracked["success"]
    lim = sc.robot.working_limit

    def open_loop(self, q, v, q_ref, v_ref, a_ref=None):  # a step command to a far pose
        r = self.robot
        target = 0.95 * lim * np.sign(np.sin(np.arange(q.size)))
        return statics.inverse(target, r.a, r.b, r.stiffness, r.preload).interleaved(), np.zeros(q.size, bool)

    monkeypatch.setattr(tracking.Tracker, "command", open_loop)
    crude = simulation.run(sc, replace(ctl, loop=replace(ctl.loop, fault_error=0.99, stop_error=0.98,
                                                         slow_error=0.97))).metrics
    assert crude["snap_throughs"] > 0 and crude["first_snap_through"][1].startswith("hinge_")
    assert not crude["success"] and "snap-through" in crude["reason"]


WHIP = Path(__file__).parent / "data" / "whip-45.toml"


def test_a_long_chain_is_accelerated_and_stopped_within_what_its_springs_can_hold_back(monkeypatch):
    """45 segments, hinge 1 at 0.95 of the working limit, where its springs can pull it back with 0.14 N m only.

    At the default acceleration and speed (the limit switched off, and the governor and the authority
    limit) hinge 1 runs away past the tension limit within 0.85 s and the body hits obstacles; at the
    limited ones nothing snaps or touches, nor with the authority limit alone. The run holds the
    reference at once at its timeout: without the authority limit's stop rows that stop itself whips
    hinge 1 through, 40 ms later (the loop braked to rest before the rows; they made that unneeded).
    """
    sc = Scenario.load(WHIP)
    ctl = Controller.load("paper")
    ctl = replace(ctl, loop=replace(ctl.loop, timeout=2.5))
    assert tracking.acceleration_limit(sc.robot, ctl.tracking) < 0.3 * ctl.loop.accel
    m = simulation.run(sc, ctl).metrics
    assert m["snap_throughs"] == 0 and m["contacts"] == 0 and m["self_contacts"] == 0, m["reason"]
    monkeypatch.setattr(adaptation, "acceleration_limit", lambda robot, settings: float("inf"))
    ungoverned = replace(ctl, tracking=replace(ctl.tracking, authority=0.0))
    whipped = simulation.run(sc, ungoverned.without_limit("authority")).metrics
    assert whipped["first_snap_through"][1] == "hinge_1" and whipped["first_snap_through"][0] < 1.0
    assert whipped["contacts"] > 0
    # the authority limit alone (no acceleration limit, no governor) keeps it too
    held = simulation.run(sc, ungoverned).metrics
    assert held["snap_throughs"] == 0 and held["contacts"] == 0 and held["self_contacts"] == 0, held["reason"]
    monkeypatch.undo()
    # the stop at the timeout: held at once, hinge 1 snaps through without the stop rows, whatever else is on
    short = replace(ctl, loop=replace(ctl.loop, timeout=1.0))
    stopped = simulation.run(sc, short.without_limit("authority")).metrics
    assert stopped["reason"].startswith("timeout") and stopped["first_snap_through"][1] == "hinge_1"
    assert stopped["first_snap_through"][0] > 1.0 and stopped["contacts"] > 0


def _plain(value):
    """Whether ``value`` is made of JSON's own Python types only (no numpy scalar or array), recursively."""
    if isinstance(value, dict):
        return all(type(k) is str and _plain(v) for k, v in value.items())
    if isinstance(value, list):
        return all(_plain(v) for v in value)
    return value is None or type(value) in (bool, int, float, str)


def _short_scene(kind: str, seed: int) -> Scenario:
    """A scene of a short run: the shipped curl, a random scene, or the default scene with every fault."""
    if kind == "random":
        return random_scenario(6 + seed % 5, 3, seed)
    if kind == "faults":
        sc, _ = overrides.apply(Scenario.load("default"), None, [
            ("faults.sensor_noise", 0.002), ("faults.delay", 0.02), ("faults.stiffness_spread", 0.2),
            ("faults.rest_length_error", 0.001),
            ("faults.tendon_failure", {"segment": 2, "side": "left", "time": 0.3})])
        return sc
    return Scenario.load("curl")


@pytest.mark.parametrize("kind", ["curl", "random", "faults"])
@pytest.mark.parametrize("controller", ["daqp", "osqp", "paper", "pinv", "global"])
def test_every_metric_of_every_preset_is_a_plain_json_value(controller, kind):
    """Issue 30: ``metrics.json`` failed on a numpy integer; every value is JSON's own type, at every depth."""
    ctl = Controller.load(controller).override("loop.timeout", 0.5)
    seed = ["daqp", "osqp", "paper", "pinv", "global"].index(controller)
    m = simulation.run(_short_scene(kind, seed), ctl).metrics
    assert list(m) == [metric.name for metric in METRICS]
    bad = {k: type(v).__name__ for k, v in m.items() if not _plain(v)}
    assert not bad, bad
