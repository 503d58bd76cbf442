"""Faults and model mismatch (``[faults]``): each fault reaches the simulation, the loop copes or stops safely.

References are independent of the code under test: the statics' torque balance for the settled
angle of mismatched springs, the undelayed response for the delay, Monte Carlo of the filtered
noise against the exact body displacement for the margin, and the closed form of the nominal
phase margin (the Kalman filter itself: ``tests/test_kalman.py``).
"""

import json

import mujoco
import numpy as np
import pytest

from tenseg_sim import cli
from tenseg_sim.cli import commands
from tenseg_sim.config.faults import FaultSettings
from tenseg_sim.config.overrides import overridden_scenario, override_scenario
from tenseg_sim.config.scenario import Robot, Scenario
from tenseg_sim.control import adaptation, braking, estimation, supervisor
from tenseg_sim.control.supervisor import Supervisor
from tenseg_sim.control.tracking import PHASE_MARGIN, derated_bandwidth, phase_margin
from tenseg_sim.errors import ScenarioError
from tenseg_sim.robot import body, statics
from tenseg_sim.sim import model, simulation
from tenseg_sim.sim.faults import FAULTS, Fault, SpringMismatch
from tenseg_sim.sim.plant import Plant
from tenseg_sim.studies.random_scenario import random_scenario
from tenseg_sim.studies.sweep import SweepSpec, read_results, sweep

A, B, K, P = 0.03, 0.05, 2000.0, 20.0
#: A short task (5 segments, 2 obstacles; 2.3 s simulated) for the closed-loop tests.
SMALL = random_scenario(5, 2, 0)


def faulty(scenario, **faults):
    """``scenario`` with the ``[faults]`` fields given (dotted overrides, validated)."""
    for key, value in faults.items():
        scenario = override_scenario(scenario, f"faults.{key}", value)
    return scenario


def settle(scenario, q0, u, seconds=6.0):
    """MuJoCo's settled angles of the scenario's springs (faults applied) under the fixed commands ``u``."""
    spec = model.build(scenario)
    SpringMismatch(scenario.faults, scenario.robot).model(spec)
    m = spec.compile()
    d = mujoco.MjData(m)
    d.qpos[:], d.ctrl[:] = q0, u
    while d.time < seconds:
        mujoco.mj_step(m, d)
    return d.qpos.copy()


@pytest.mark.parametrize("faults", [{"stiffness_spread": 0.3, "seed": 4}, {"rest_length_error": 0.002, "seed": 7},
                                    {"stiffness_scale": 1.3, "stiffness_spread": 0.2, "rest_length_error": 0.001}])
def test_per_spring_stiffness_and_rest_length_errors_move_the_settled_angle_as_statics_predicts(faults):
    robot = Robot(4, A, B, K, P, damping_ratio=1.0)
    sc = faulty(Scenario.for_robot(robot), **faults)
    q0 = np.array([0.3, -0.2, 0.1, 0.0])
    cmd = statics.inverse(q0, A, B, K, P)
    springs = sc.faults.draw(4)
    k = K * springs.stiffness
    predicted = statics.forward(cmd.left + springs.rest_length[0::2], cmd.right + springs.rest_length[1::2], A, B,
                                k[0::2], k_right=k[1::2])
    settled = settle(sc, q0, cmd.interleaved())
    assert np.abs(predicted - q0).max() > 0.02  # the fault moves the hinges ...
    np.testing.assert_allclose(settled, predicted, atol=np.radians(0.05))  # ... by what statics predicts


def test_a_uniform_stiffness_scale_leaves_the_settled_angle_where_it_was():
    robot = Robot(4, A, B, K, P, damping_ratio=1.0)
    sc = faulty(Scenario.for_robot(robot), stiffness_scale=1.5)
    q0 = np.array([0.3, -0.2, 0.1, 0.0])
    cmd = statics.inverse(q0, A, B, K, P)
    assert sc.faults.draw(4).stiffness == pytest.approx(np.full(8, 1.5))
    np.testing.assert_allclose(settle(sc, q0, cmd.interleaved()), q0, atol=np.radians(0.05))


def step_response(delay):
    """Hinge angles at every physics step when the command steps at 0.1 s, through the :class:`Plant`'s faults."""
    sc = faulty(Scenario.for_robot(Robot(2, A, B, K, P, damping_ratio=1.0)), delay=delay)
    plant = Plant(sc, 100.0)
    start, step = plant.d.ctrl.copy(), statics.inverse([0.3, -0.2], A, B, K, P).interleaved()
    out = []
    while plant.time < 0.6:
        plant.actuate(start if plant.time < 0.1 - 1e-9 else step)
        plant.step(1)
        out.append(plant.d.qpos.copy())
    return np.array(out), plant.m.opt.timestep


def test_a_delay_shifts_the_response_by_the_delay():
    on_time, dt = step_response(0.0)
    late, _ = step_response(0.04)
    shift = round(0.04 / dt)
    assert np.abs(on_time[-1]).max() > 0.15  # the step moves the hinges
    assert np.abs(late[:shift + 100] - on_time[0]).max() < 1e-12  # nothing happens for 0.1 s + delay
    np.testing.assert_allclose(late[shift:], on_time[:-shift], atol=1e-9)


def test_only_the_faults_that_change_the_commands_are_called_every_physics_step():
    """Mismatched springs act through the model; a delay on the commands, so only it is in ``actuating``."""
    sc = Scenario.load("default")
    springs = Plant(override_scenario(sc, "faults.stiffness_scale", 0.7), 100.0)
    assert springs.acting and not springs.actuating
    both = Plant(overridden_scenario(sc, [("faults.stiffness_scale", 0.7), ("faults.delay", 0.02)]), 100.0)
    assert [f.name for f in both.actuating] == ["delay"] and len(both.acting) == 2


class Spy:
    """Records what the loop commands: the state it saw and the rest lengths it sent."""

    def __init__(self, monkeypatch):
        self.seen, self.sent = [], []
        original = simulation._Loop._command  # every command goes through it (the loop's step, the brake, the hold)

        def command(loop, q, v):
            original(loop, q, v)
            self.seen.append((q.copy(), v.copy()))
            self.sent.append(loop.plant.command_u.copy())

        monkeypatch.setattr(simulation._Loop, "_command", command)


def test_the_delay_of_the_scenario_delays_the_commands_of_the_closed_loop(monkeypatch):
    spy = Spy(monkeypatch)
    result = simulation.run(faulty(SMALL, delay=0.02))
    u = result.trajectory.arrays()["u"][:-1]  # the last row is the state after the hold
    periods = 2  # 20 ms at 100 Hz
    assert result.metrics["faults"]["delay_steps"] == 20
    assert result.metrics["success"], result.metrics["reason"]
    # the record of step k holds the command in force: that of step k - 1 without delay, k - 1 - 2 with it
    np.testing.assert_allclose(u[1 + periods:], np.array(spy.sent[:len(u) - 1 - periods]), atol=0)
    assert np.abs(u[1 + periods:] - np.array(spy.sent[periods:len(u) - 1])).max() > 1e-6


def test_sensor_noise_and_bias_reach_the_controller_and_it_commands_from_the_filters_estimate(monkeypatch):
    spy = Spy(monkeypatch)
    result = simulation.run(faulty(SMALL, sensor_noise=0.002, sensor_bias=0.001, seed=3))
    tr, m = result.trajectory.arrays(), result.metrics
    assert m["faults"]["settings"]["sensor_noise"] == 0.002 and m["faults"]["settings"]["seed"] == 3
    error = tr["q_measured"] - tr["q"]
    assert np.mean(error) == pytest.approx(0.001, abs=2e-4)
    assert np.std(error) == pytest.approx(0.002, rel=0.1)
    # the loop commands from what the Kalman filter estimated of the measurements (tests/test_kalman.py),
    # neither the measurements nor MuJoCo's state; its last row commands nothing (the run ended), and the
    # hold's rows follow (phase "hold")
    rows = int(np.count_nonzero(tr["phase"] == "loop"))
    q_seen = np.array([s[0] for s in spy.seen[:rows - 1]])
    np.testing.assert_array_equal(np.array([s[1] for s in spy.seen[:rows - 1]]), tr["qdot_estimated"][:rows - 1])
    assert np.abs(q_seen - tr["q_measured"][:rows - 1]).max() > 0.002
    assert np.abs(q_seen - tr["q"][:rows - 1]).max() > 0.0005  # the bias, which no filter can see
    assert np.abs(tr["qdot_estimated"] - tr["qdot"]).max() > 1e-3


def test_the_noise_margin_covers_the_filtered_noise_of_the_exact_body_and_the_bias_margin_bounds_the_bias():
    robot, sigma, rate, cutoff = Robot(10, A, B), 0.002, 100.0, 5.0
    margin = estimation.uncertainty_margin(sigma, 0.0, 0.0, robot, rate, cutoff, np.inf)
    alpha, rng, q = estimation.smoothing(rate, cutoff), np.random.default_rng(0), np.full(10, 0.1)
    eps, moved = np.zeros(10), []
    for k in range(4000):
        eps = alpha * eps + (1.0 - alpha) * sigma * rng.standard_normal(10)
        if k >= 100:
            moved.append(body.displacements(q + eps, q, A, B).max())
    assert np.mean(np.array(moved) > margin) < 0.01
    assert np.std(np.array(moved)) > 0  # the Monte Carlo is not degenerate
    bias_margin = estimation.uncertainty_margin(0.0, 0.002, 0.0, robot, rate, cutoff, np.inf)
    assert body.displacements(q + 0.002, q, A, B).max() <= bias_margin
    delay_margin = estimation.uncertainty_margin(0.0, 0.0, 0.02, robot, rate, cutoff, 0.002)
    assert delay_margin == pytest.approx(2 * 0.002)  # two reference steps of at most 2 mm


def test_the_declared_noise_and_delay_raise_every_margin_and_slow_the_reference_with_the_bandwidth():
    result = simulation.run(faulty(SMALL, sensor_noise=0.002, delay=0.02))
    m, preset = result.metrics, result.metrics["controller_preset"]
    bandwidth = derated_bandwidth(12.0, 0.02, 0.01, 5.0)
    assert m["faults"]["bandwidth"] == preset["tracking"]["bandwidth"] == pytest.approx(bandwidth)
    slowed = bandwidth / 12.0  # the tracking lag, speed over bandwidth, as without faults
    assert preset["loop"]["speed"] == pytest.approx(0.1 * slowed)
    assert preset["limits"]["step_bound"]["point_step"] == pytest.approx(0.002 * slowed)
    assert preset["limits"]["step_bound"]["dq_max"] == pytest.approx(0.01 * slowed)
    extra = m["faults"]["margin"]
    expected = estimation.uncertainty_margin(0.002, 0.0, 0.02, SMALL.robot, 100.0, 5.0, 0.002 * slowed)
    assert extra == pytest.approx(expected) and extra > 0.003
    assert preset["limits"]["obstacle_clearance"]["margin"] == pytest.approx(0.01 + extra)
    assert preset["planner"]["margin"] == pytest.approx(0.01 + extra)
    assert m["min_reference_clearance"] >= 0.01 + extra - 1e-9
    assert m["contacts"] == 0 and m["success"], m["reason"]


def test_without_faults_the_preset_is_kept_and_runs_without_integral_action():
    ctl, margin = adaptation.adapted(simulation.Controller.load("global"), SMALL)
    assert margin == 0.0 and ctl.tracking.integral_time == 0.0
    assert ctl.loop == simulation.Controller.load("global").loop


def test_the_bandwidth_is_derated_to_keep_the_phase_margin():
    exact = phase_margin(12.0, 0.0, 0.0, 1e12)
    crossover = 12.0 * np.sqrt(2.0 + np.sqrt(5.0))
    assert exact == pytest.approx(np.arctan(2.0 * crossover / 12.0), abs=1e-6)  # 76 deg, closed form
    for delay in (0.0, 0.01, 0.02, 0.04):
        w = derated_bandwidth(12.0, delay, 0.01, 5.0)
        assert w < 12.0
        assert phase_margin(w, delay, 0.01, 5.0) == pytest.approx(PHASE_MARGIN, abs=1e-4)
    assert derated_bandwidth(12.0, 0.04, 0.01, 5.0) < derated_bandwidth(12.0, 0.02, 0.01, 5.0)
    assert derated_bandwidth(2.0, 0.0, 0.01, 5.0) == 2.0  # already within the margin


@pytest.mark.parametrize(("segment", "side"), [(1, "left"), (3, "right"), (5, "left")])
def test_a_broken_spring_is_detected_within_0_2_s_and_its_segment_named(segment, side):
    failure = {"segment": segment, "side": side, "time": 1.0}
    result = simulation.run(faulty(SMALL, tendon_failure=failure))
    m, f = result.metrics, result.metrics["faults"]
    assert not m["success"]
    assert m["reason"].startswith(f"fault: segment {segment} is not following its command (tendon failure?)")
    assert f["failed_at"] == pytest.approx(1.0, abs=1e-3)
    assert 0.0 < f["stopped_after_failure"] <= 0.2
    assert f["contacts_after_failure"] is not None  # reported (a count, 0 here)
    # the hold slackens the spring left to the named segment, which pushes it further off
    assert f["limp_segment"] == segment
    longest = result.spec.compile().actuator_ctrlrange[:, 1]
    intact = 2 * segment - 2 + (1 if side == "left" else 0)
    assert result.trajectory.arrays()["u"][-1][intact] == longest[intact]


def test_the_pushing_spring_is_the_one_whose_torque_points_along_the_deviation():
    q_hold = np.zeros(3)
    for e in (0.06, -0.06):
        y = np.array([0.0, 0.3 + e, 0.0])
        spring = braking.pushing_spring(y, q_hold + [0.0, 0.3, 0.0], 1, A, B)
        u = np.full(2, 0.05)  # both springs stretched and in tension at this angle
        u[spring - 2] = 1.0  # the pushing one slack
        alone = statics.torque(y[1], u[0], u[1], A, B, K)
        assert alone * e < 0.0  # what is left pulls the hinge back
    assert braking.pushing_spring(q_hold, q_hold, 0, A, B) is None


def test_a_freed_base_hinge_coasts_by_its_momentum_over_its_damping_whatever_the_others_do():
    sc = Scenario.for_robot(Robot(4, A, B, K, P, damping_ratio=1.0))
    m = model.build(sc).compile()
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = [0.1, -0.2, 0.3, 0.0], [-2.0, 1.5, 1.0, -0.5]
    d.ctrl[:] = m.actuator_ctrlrange[:, 1]  # every spring slack: every hinge free, only damped
    predicted = braking.coast(m, d.qpos.copy(), d.qvel.copy(), 0)
    q0 = d.qpos[0]
    while d.time < 10.0:
        mujoco.mj_step(m, d)
    assert np.abs(d.qvel).max() < 1e-3
    assert d.qpos[0] - q0 == pytest.approx(predicted, rel=0.02)


def test_the_next_hinge_takes_up_the_swing_within_its_working_limit():
    q = braking.compensated(np.array([0.1, 0.2, 0.0]), 0, -0.3, 0.5, 0.01, 0.4)
    np.testing.assert_allclose(q, [0.1, 0.4, 0.0])  # 0.5 clipped to the limit
    np.testing.assert_array_equal(braking.compensated(np.zeros(2), 1, 0.3, 0.5, 0.01, 0.4), np.zeros(2))  # none after
    np.testing.assert_array_equal(braking.compensated(np.zeros(3), 0, 0.019, 0.5, 0.01, 0.4), np.zeros(3))  # 9.5 mm


#: A base spring breaking while the hinges move fast: the earlier hold (whole segment limp, the
#: rest held stiff) swept link 7 into obstacle 3 (218 contact steps; the local rollout plans it,
#: no OMPL, so the run repeats in any process).
BASE_BREAK = faulty(random_scenario(10, 5, 11), tendon_failure={"segment": 1, "side": "left", "time": 2.0})


def test_a_broken_base_spring_stops_the_run_clear_of_the_obstacles():
    m = simulation.run(BASE_BREAK).metrics
    assert m["reason"].startswith("fault: segment 1 is not following its command")
    assert m["contacts"] == 0 and m["faults"]["contacts_after_failure"] == 0
    assert m["snap_throughs"] == 0


def test_the_contact_check_fires_when_the_old_limp_hold_is_forced(monkeypatch):
    whole = Plant.slacken
    monkeypatch.setattr(Plant, "slacken", lambda self, segment, actuator=None: whole(self, segment))
    monkeypatch.setattr(braking, "compensated", lambda q_hold, *args: q_hold)
    monkeypatch.setattr(supervisor, "surprise_limit", lambda: np.inf)  # the stop as late as the follow limit makes it
    m = simulation.run(BASE_BREAK).metrics
    assert m["reason"].startswith("fault: segment 1 is not following its command")
    assert m["contacts"] > 0 and not m["success"]


def test_a_body_that_never_settles_on_the_start_pose_stops_the_run(monkeypatch):
    monkeypatch.setattr(Supervisor, "settled", lambda rules, seen, measurements: False)
    m = simulation.run(faulty(SMALL, sensor_noise=0.001)).metrics
    assert not m["success"]
    assert "the body did not settle on the start pose within 2 s" in m["reason"]
    assert m["steps"] == 0  # the reference never moved


def test_a_broken_spring_really_loses_its_tension():
    sc = faulty(SMALL, tendon_failure={"segment": 2, "side": "right", "time": 1.0})
    loop = Plant(sc, simulation.Controller.load("global").loop.rate)
    index = 2 * (2 - 1) + 1
    assert loop.m.actuator_gainprm[index, 0] > 0
    while loop.d.time < 1.0 + 1e-6:
        loop.step(1)
    assert loop.faults["tendon_failure"].struck_at == pytest.approx(1.0, abs=1e-3)
    assert loop.m.actuator_gainprm[index, 0] == 0.0 and loop.d.actuator_force[index] == 0.0
    assert loop.d.actuator_force[index - 1] < 0.0  # its partner still pulls


def test_a_stuck_spring_keeps_its_rest_length():
    sc = faulty(SMALL, tendon_failure={"segment": 3, "side": "left", "time": 0.5, "mode": "stuck"})
    loop = Plant(sc, simulation.Controller.load("global").loop.rate)
    index = 2 * (3 - 1)
    while loop.d.time < 0.5 + 1e-6:
        loop.step(1)
    stuck = loop.d.ctrl[index]
    loop.command_u = loop.command_u + 0.005
    loop.step(20)
    assert loop.d.ctrl[index] == stuck and loop.d.ctrl[index + 1] == pytest.approx(loop.command_u[index + 1])


def test_every_fault_at_its_target_together_keeps_the_run_clear_and_raises_no_false_alarm():
    sc = faulty(Scenario.load("default"), stiffness_spread=0.2, rest_length_error=0.001, sensor_noise=0.002,
                delay=0.02)
    m = simulation.run(sc).metrics
    assert m["success"], m["reason"]
    assert m["contacts"] == 0 and m["self_contacts"] == 0
    assert m["faults"]["max_hinge_error"] < m["faults"]["follow_limit"] / 2


def test_a_bias_the_loop_cannot_see_fails_the_run_as_a_sensor_error():
    m = simulation.run(faulty(SMALL, sensor_bias=0.01)).metrics
    assert not m["success"]
    assert "(sensor error)" in m["reason"], m["reason"]
    assert m["final_error"] > m["controller_preset"]["loop"]["goal_tolerance"]


def test_without_faults_the_loop_reads_the_exact_state():
    result = simulation.run(SMALL)
    tr = result.trajectory.arrays()
    assert result.metrics["faults"] is None
    np.testing.assert_array_equal(tr["q_measured"], tr["q"])
    np.testing.assert_array_equal(tr["qdot_estimated"], tr["qdot"])


@pytest.mark.parametrize(("key", "value", "message"), [
    ("stiffness_scale", 0.0, "faults.stiffness_scale: must be > 0"),
    ("stiffness_spread", 1.0, "faults.stiffness_spread: must be within [0, 1)"),
    ("stiffness_spread", -0.1, "faults.stiffness_spread: must be within [0, 1)"),
    ("rest_length_error", -0.001, "faults.rest_length_error: must be >= 0"),
    ("rest_length_error", 0.02, "faults.rest_length_error: must be below the stiffest spring's stretch"),
    ("sensor_noise", 0.2, "faults.sensor_noise: must be within [0, 0.1] rad"),
    ("sensor_noise", -0.001, "faults.sensor_noise: must be within [0, 0.1] rad"),
    ("sensor_bias", -0.2, "faults.sensor_bias: must be within [-0.1, 0.1] rad"),
    ("delay", 1.5, "faults.delay: must be within [0, 1] s"),
    ("delay", "soon", "faults.delay: must be a number"),
    ("seed", -1, "faults.seed: must be >= 0"),
    ("seed", 1.5, "faults.seed: must be an integer"),
    ("stiffness_scale", 0.05, "faults.stiffness_scale: the softest spring"),
    ("bogus", 1.0, "faults.bogus: unknown key in faults; allowed: delay, rest_length_error, seed"),
    ("tendon_failure", {"segment": 0, "side": "left", "time": 1.0}, "faults.tendon_failure.segment: must be >= 1"),
    ("tendon_failure", {"segment": 11, "side": "left", "time": 1.0},
     "faults.tendon_failure.segment: must be in [1, 10] (robot.segments)"),
    ("tendon_failure", {"segment": 2, "side": "up", "time": 1.0},
     "faults.tendon_failure.side: unknown 'up'; allowed: left, right"),
    ("tendon_failure", {"segment": 2, "side": "left", "time": -1.0}, "faults.tendon_failure.time: must be >= 0"),
    ("tendon_failure", {"segment": 2, "side": "left", "time": 1.0, "mode": "cut"},
     "faults.tendon_failure.mode: unknown 'cut'; allowed: broken, stuck"),
    ("tendon_failure", {"segment": 2, "side": "left"}, "faults.tendon_failure.time: missing required key"),
    ("tendon_failure.time", 2.0, "faults.tendon_failure.segment: missing required key"),
])
def test_bad_faults_name_the_field_and_the_allowed_range(key, value, message, tmp_path):
    with pytest.raises(ScenarioError) as exc:
        faulty(Scenario.load("free"), **{key: value})
    assert message in str(exc.value)
    if "." in key:
        return
    text = Scenario.load("free").to_toml() + "\n[faults]\n" + f"{key} = {_toml(value)}\n"
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as exc:
        Scenario.load(str(path))
    assert message in str(exc.value) and str(path) in str(exc.value)


def _toml(value):
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    return json.dumps(value)


def test_a_field_of_the_tendon_failure_can_be_overridden_alone():
    sc = faulty(Scenario.load("free"), tendon_failure={"segment": 2, "side": "left", "time": 1.0})
    sc = override_scenario(sc, "faults.tendon_failure.time", 2.5)
    assert sc.faults.tendon_failure.time == 2.5 and sc.faults.tendon_failure.segment == 2


def test_the_faults_table_round_trips_through_the_scenario_file(tmp_path):
    sc = faulty(Scenario.load("free"), stiffness_spread=0.2, delay=0.01, seed=5,
                tendon_failure={"segment": 2, "side": "right", "time": 1.5, "mode": "stuck"})
    path = tmp_path / "sc.toml"
    path.write_text(sc.to_toml())
    assert Scenario.load(str(path)).faults == sc.faults
    assert FaultSettings().active is False and FaultSettings(seed=3).active is False
    assert sc.faults.active


def test_the_fault_flags_of_the_cli_set_the_faults_table():
    args = cli.parser().parse_args(["run", "free", "--out", "x", "--stiffness-spread", "0.2", "--rest-length-error",
                                    "0.001", "--sensor-noise", "0.002", "--sensor-bias", "0.001", "--delay", "0.02",
                                    "--tendon-failure", "3:right:1.5:stuck", "--fault-seed", "4",
                                    "--set", "faults.delay=0.03"])
    sc, _ = commands._inputs(args, "global")
    f = sc.faults
    assert (f.stiffness_spread, f.rest_length_error, f.sensor_noise, f.sensor_bias, f.seed) == (0.2, 0.001, 0.002,
                                                                                               0.001, 4)
    assert f.delay == 0.03  # --set wins
    assert (f.tendon_failure.segment, f.tendon_failure.side, f.tendon_failure.time, f.tendon_failure.mode) == (
        3, "right", 1.5, "stuck")


@pytest.mark.parametrize(("flags", "message"), [
    (["--sensor-noise", "0.5"], "faults.sensor_noise: must be within [0, 0.1] rad"),
    (["--stiffness-spread", "1"], "faults.stiffness_spread: must be within [0, 1)"),
    (["--delay", "-0.01"], "faults.delay: must be within [0, 1] s"),
    (["--tendon-failure", "3:left"], "--tendon-failure: must be SEGMENT:SIDE:TIME[:MODE]"),
    (["--tendon-failure", "x:left:1"], "--tendon-failure: must be SEGMENT:SIDE:TIME[:MODE]"),
    (["--tendon-failure", "12:left:1"], "faults.tendon_failure.segment: must be in [1, 10]"),
    (["--set", "faults.sensor_bias=1"], "faults.sensor_bias: must be within [-0.1, 0.1] rad"),
])
def test_bad_fault_flags_are_one_line_errors_naming_the_field(flags, message, tmp_path, capsys):
    assert cli.main(["run", "free", "--out", str(tmp_path / "run"), "--no-video", *flags]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tenseg-sim: error: ") and message in err and err.count("\n") == 1


@pytest.mark.parametrize(("key", "value", "message"), [
    ("faults.sensor_noise", 0.5, "faults.sensor_noise: must be within [0, 0.1] rad"),
    ("faults.stiffness_spread", 2.0, "faults.stiffness_spread: must be within [0, 1)"),
    ("faults.bogus", 1.0, "faults.bogus"),
])
def test_a_sweep_refuses_bad_fault_values_before_running(key, value, message, tmp_path):
    spec = SweepSpec("free", vary=((key, (0.0 if key != "faults.bogus" else 1.0, value)),))
    with pytest.raises(ScenarioError) as exc:
        sweep(spec, tmp_path, progress=False)
    assert message in str(exc.value)
    assert not (tmp_path / "results.csv").exists()


def test_a_sweep_varies_a_fault_and_records_it(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text('[base]\nscenario = "random"\nseeds = [0]\n[vary]\nsegments = [4]\n'
                    '"faults.sensor_noise" = [0.0, 0.002]\n')
    rows = read_results(sweep(SweepSpec.load(path), tmp_path / "out", progress=False))
    assert [float(r["faults.sensor_noise"]) for r in rows] == [0.0, 0.002]
    assert rows[0]["faults"] is None and rows[1]["faults"]["settings"]["sensor_noise"] == 0.002


def test_a_failure_after_the_run_ended_is_recorded_but_no_stop_is_timed():
    late = simulation.run(faulty(SMALL, tendon_failure={"segment": 2, "side": "left", "time": 30.0})).metrics
    assert late["success"] and late["faults"]["failed_at"] is None and late["faults"]["contacts_after_failure"] is None
    during_hold = late["sim_time"] - 0.4  # the hold lasts 0.5 s
    m = simulation.run(faulty(SMALL, tendon_failure={"segment": 2, "side": "left", "time": during_hold})).metrics
    assert m["success"], m["reason"]
    assert m["faults"]["failed_at"] == pytest.approx(during_hold, abs=1e-3)
    assert m["faults"]["stopped_after_failure"] is None and m["faults"]["contacts_after_failure"] == 0


#: A value of each key of the ``[faults]`` table that activates the fault owning it.
ONE_FAULT = {"stiffness_scale": 0.9, "stiffness_spread": 0.1, "rest_length_error": 0.0005, "sensor_noise": 0.001,
             "sensor_bias": 0.001, "delay": 0.01, "tendon_failure": {"segment": 2, "side": "left", "time": 1.0}}


def test_the_registered_faults_own_every_key_of_the_faults_table_once():
    owned = [key for cls in FAULTS.values() for key in cls.keys]
    assert sorted(owned) == sorted(set(owned)) == sorted(ONE_FAULT)
    assert set(ONE_FAULT) | {"seed"} == set(FaultSettings().to_dict())


@pytest.mark.parametrize("key", sorted(ONE_FAULT))
def test_a_key_of_the_faults_table_activates_the_fault_that_owns_it_and_no_other(key):
    plant = Plant(faulty(SMALL, **{key: ONE_FAULT[key]}), 100.0)
    assert [type(f) for f in plant.acting] == [cls for cls in FAULTS.values() if key in cls.keys]
    assert list(plant.faults) == list(FAULTS)  # every one reports, active or not
    assert Plant(SMALL, 100.0).acting == []


def test_a_new_fault_is_one_registered_class_and_a_run_picks_it_up(monkeypatch):
    class Offset(Fault):
        """A test fault: every measured angle 0.1 mrad high."""

        name = "offset"

        @classmethod
        def active_in(cls, settings):
            return True

        def sense(self, q):
            return q + 1e-4

        def report(self, stopped):
            return {"offset": 1e-4}

    monkeypatch.setitem(FAULTS, Offset.name, Offset)
    result = simulation.run(faulty(SMALL, stiffness_scale=0.95))
    tr = result.trajectory.arrays()
    assert result.metrics["faults"]["offset"] == 1e-4
    np.testing.assert_allclose(tr["q_measured"] - tr["q"], 1e-4, atol=1e-12)


def test_a_hinge_whose_springs_cannot_hold_it_is_held_by_the_stop_rules_before_it_snaps():
    # curl, 4 mm of rest-length error: hinge 9, at its working limit, saturates and runs off; stopped later
    # for the tracking error it made, and held stiff, it snapped through into the body (2376 self-contact steps)
    m = simulation.run(faulty(Scenario.load("curl"), rest_length_error=0.004)).metrics
    assert m["reason"].startswith("fault: segment 9 is not following its command"), m["reason"]
    assert "its command saturated" in m["reason"]
    assert m["faults"]["limp_segment"] == 9
    assert m["contacts"] == 0 and m["self_contacts"] == 0 and m["snap_throughs"] == 0
