import numpy as np
import pytest

from tenseg_sim.config import overrides
from tenseg_sim.config.scenario import Scenario
from tenseg_sim.control.controller import Controller
from tenseg_sim.errors import ScenarioError


def test_values_are_parsed_as_toml_values_else_kept_as_strings():
    assert overrides.parse_assignment("robot.stiffness=3000") == ("robot.stiffness", 3000)
    assert overrides.parse_assignment("goal.position=[0.4, 0.1]") == ("goal.position", [0.4, 0.1])
    assert overrides.parse_assignment("planner.method=naive") == ("planner.method", "naive")
    assert overrides.parse_assignment("solver='osqp'") == ("solver", "osqp")
    with pytest.raises(ScenarioError, match="expected KEY=VALUE"):
        overrides.parse_assignment("=3")


def test_scenario_and_controller_fields_are_set_and_validated_like_the_files():
    sc, ctl = overrides.apply(Scenario.load("default"), Controller.load("daqp"), [
        ("robot.stiffness", 3000), ("goal.position", [0.45, 0.05]), ("limits.obstacle_distance.margin", 0.02),
        ("loop.speed", 0.05), ("render.fps", 10)])
    assert sc.robot.stiffness == 3000.0 and sc.goal == (0.45, 0.05) and sc.render.fps == 10
    assert ctl.step.margin == 0.02 and ctl.loop.speed == 0.05
    assert sc.obstacles == Scenario.load("default").obstacles
    with pytest.raises(ScenarioError, match="render.fps: must be an integer"):
        overrides.apply(sc, ctl, [("render.fps", 2.5)])
    with pytest.raises(ScenarioError, match=r"start.q: must be a list of 10 numbers"):
        overrides.apply(sc, ctl, [("start.q", [0.0, 0.0])])


def test_segments_keep_the_start_shape():
    sc, _ = overrides.apply(Scenario.load("free"), None, [("segments", 20)])
    assert sc == Scenario.load("free").with_robot(segments=20) and sc.robot.segments == 20
    assert np.isclose(sum(sc.start), sum(Scenario.load("free").start))


def test_a_planner_field_wins_over_the_scenario_table_and_the_preset():
    sc = Scenario.from_dict({**_data("default"), "planner": {"grid": [401, 401]}})
    sc, ctl = overrides.apply(sc, Controller.load("paper"), [("planner.grid", [201, 201])])
    assert ctl.planner_for(sc.planner).grid == (201, 201)
    sc, ctl = overrides.apply(sc, ctl, [("planner.grid", [51, 41])])
    assert ctl.planner_for(sc.planner).grid == (51, 41)


@pytest.mark.parametrize(("key", "message"), [
    ("robot.stifness", "robot.stifness: unknown key in robot; allowed: a, b, damping, damping_ratio, preload, "
                       "segments, stiffness"),
    ("goal.pos", "goal.pos: unknown key in goal; allowed: position"),
    ("step.margin", "step.margin: unknown field; allowed: robot.*"),
    ("planner.gird", "planner.gird: unknown key in planner"),
    ("limits.obstacle_distanc.margin", "unknown limit 'obstacle_distanc'"),
])
def test_unknown_keys_are_refused_naming_the_allowed_ones(key, message):
    with pytest.raises(ScenarioError, match=message):
        overrides.apply(Scenario.load("free"), Controller.load("daqp"), [(key, 1.0)])


def test_without_a_controller_controller_fields_are_refused():
    with pytest.raises(ScenarioError, match="loop.rate: is a controller field"):
        overrides.apply(Scenario.load("free"), None, [("loop.rate", 50.0)])
    sc, ctl = overrides.apply(Scenario.load("free"), None, [("planner.margin", 0.02)])
    assert ctl is None and sc.planner.settings().margin == 0.02


def _data(name):
    import tomllib

    return tomllib.loads(Scenario.load(name).to_toml())


def test_strategy_and_motion_fields_are_set_and_validated():
    _, ctl = overrides.apply(Scenario.load("default"), Controller.load("global"),
                             [("motion.attempts", 1), ("strategy.replans", 0)])
    assert ctl.motion.attempts == 1 and ctl.strategy.replans == 0
    with pytest.raises(ScenarioError, match="motion.attempts: must be >= 1"):
        overrides.apply(Scenario.load("default"), Controller.load("global"), [("motion.attempts", 0)])


@pytest.mark.parametrize("preset", ["paper", "daqp", "osqp", "pinv"])
def test_a_scenarios_explicit_fallback_wins_over_a_presets_false(tmp_path, preset):
    """The bug: the preset's ``fallback = false`` won, since the scenario's ``true`` equals the default."""
    from test_visibility import cup_scenario  # no monotone path: only the visibility fallback plans it

    from tenseg_sim.path import planning
    from tenseg_sim.sim.resolve import resolve

    f = tmp_path / "cup.toml"
    f.write_text(cup_scenario().to_toml() + "\n[planner]\nfallback = true\n")
    sc, ctl = resolve(f, preset)
    assert Controller.load(preset).planner.fallback is False
    assert ctl.planner.fallback is True and ctl.planner_for(sc.planner).fallback is True
    assert planning.plan(sc, ctl.planner).method == "visibility"
    sc, ctl = resolve(cup_scenario(), preset)  # a scenario that sets nothing keeps the preset's
    assert ctl.planner.fallback is False


def test_interacting_keys_are_validated_together():
    _, ctl = overrides.apply(Scenario.load("free"), Controller.load("daqp"),
                             [("loop.slow_error", 0.6), ("loop.stop_error", 0.7)])
    assert (ctl.loop.slow_error, ctl.loop.stop_error) == (0.6, 0.7)
    with pytest.raises(ScenarioError, match=r"^--set: solver: unknown 'gurobi'"):
        overrides.apply(Scenario.load("free"), Controller.load("daqp"), [("solver", "gurobi")])


@pytest.mark.parametrize("segments", [9, 12, 20])
def test_a_segments_override_resamples_the_start_as_with_robot_does(segments):
    """Merged into the tables, ``segments`` gives what ``Scenario.with_robot`` gives (no resampling at the same n)."""
    sc0 = Scenario.load("curl")  # 12 segments: the same n must keep the start exactly
    sc, _ = overrides.apply(sc0, None, [("segments", segments)])
    assert sc == sc0.with_robot(segments=segments)
    assert segments != 12 or sc.start == sc0.start


def test_a_field_of_a_limit_the_preset_switches_off_is_refused_naming_the_preset_and_the_way_on():
    """Bug: --set limits.obstacle_distance.margin=0.02 under global silently added the disk rows back with gain 1."""
    sc = Scenario.load("default")
    with pytest.raises(ScenarioError, match=r"--set: limits.obstacle_distance.margin: the preset 'global' switches "
                                            r"limits.obstacle_distance off .*--set 'limits.obstacle_distance=\{"):
        overrides.apply(sc, Controller.load("global"), [("limits.obstacle_distance.margin", 0.02)])
    _, ctl = overrides.apply(sc, Controller.load("global"),
                             [("limits.obstacle_distance", {"margin": 0.02, "gain": 0.02})])
    rows = ctl.step.limit("obstacle_distance")
    assert (rows.margin, rows.gain) == (0.02, 0.02) and ctl.step.limit("obstacle_clearance") is not None
    _, ctl = overrides.apply(sc, Controller.load("paper"), [("limits.obstacle_distance.margin", 0.02)])
    assert ctl.step.limit("obstacle_distance").margin == 0.02  # paper has the limit: one field is fine
    with pytest.raises(ScenarioError, match="limits.obstacle_distance.margn: unknown key"):
        overrides.apply(sc, Controller.load("global"), [("limits.obstacle_distance.margn", 0.02)])
    with pytest.raises(ScenarioError, match="limits.obstacle_distance: must be an inline table"):
        overrides.apply(sc, Controller.load("global"), [("limits.obstacle_distance", 0.02)])
