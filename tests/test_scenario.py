import math

import pytest

from tenseg_sim.errors import ScenarioError, TensegSimError
from tenseg_sim.scenario import Scenario, shipped

GOOD = {
    "name": "t",
    "robot": {"segments": 3, "a": 0.03, "b": 0.05},
    "goal": {"position": [0.24, 0.1]},
    "obstacles": [{"center": [0.2, 0.2], "radius": 0.02}],
}


def _with(path, value):
    data = {k: (dict(v) if isinstance(v, dict) else [dict(o) for o in v] if isinstance(v, list) else v)
            for k, v in GOOD.items()}
    keys = path.split(".")
    table = data
    for k in keys[:-1]:
        table = table[int(k)] if k.isdigit() else table[k]
    if value is KeyError:
        del table[keys[-1]]
    else:
        table[keys[-1]] = value
    return data


def test_good_scenario_loads_with_defaults():
    sc = Scenario.from_dict(GOOD)
    assert sc.start == (0.0, 0.0, 0.0)
    assert sc.robot.stiffness == 2000.0 and sc.robot.preload == 20.0
    assert sc.centers.shape == (1, 2)


@pytest.mark.parametrize("name", ["default", "narrow-gap", "free", "curl"])
def test_shipped_scenarios_load(name):
    assert name in shipped()
    sc = Scenario.load(name)
    assert sc.name == name


@pytest.mark.parametrize(
    ("path", "value", "key", "fragment"),
    [
        ("robot.segments", 0, "robot.segments", "integer >= 1"),
        ("robot.segments", 2.5, "robot.segments", "integer >= 1"),
        ("robot.a", -0.01, "robot.a", "> 0"),
        ("robot.b", "big", "robot.b", "must be a number"),
        ("robot.a", math.nan, "robot.a", "finite"),
        ("robot.stiffness", 10.0, "robot.stiffness", "raise stiffness"),
        ("robot.color", "red", "robot.color", "unknown key"),
        ("robot.b", KeyError, "robot.b", "missing"),
        ("goal.position", [0.1], "goal.position", "list of 2"),
        ("goal.position", [math.inf, 0.0], "goal.position[0]", "finite"),
        ("goal.position", [5.0, 0.0], "goal.position", "out of reach"),
        ("goal.position", [0.2, 0.19], "goal.position", "inside obstacles[0]"),
        ("goal.position", [0.01, 0.0], "goal.position", "on the fixed base"),
        ("goal.position", [0.2, 0.1], "goal.position", "closest reachable point is 0.0087 m away"),
        ("obstacles.0.radius", 0.0, "obstacles[0].radius", "> 0"),
        ("obstacles.0.center", [0.06, 0.01], "obstacles[0]", "over the base"),
        ("obstacles.0.center", [0.25, 0.0], "start.q", "touches obstacles[0]"),
        ("obstacles.0.size", 1, "obstacles[0].size", "unknown key"),
        ("start", {"q": [0.0, 0.0]}, "start.q", "list of 3"),
        ("start", {"q": [0.0, 0.0, 3.0]}, "start.q", "must lie in"),
        ("colour", 1, "colour", "unknown key"),
    ],
)
def test_invalid_field_raises_one_clear_error(path, value, key, fragment):
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(_with(path, value))
    assert info.value.key == key
    assert fragment in str(info.value)
    assert isinstance(info.value, TensegSimError)


def test_malformed_toml_names_the_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[robot\nsegments = 3")
    with pytest.raises(ScenarioError, match="bad.toml: toml: malformed TOML"):
        Scenario.load(f)


def test_missing_file_lists_shipped_scenarios():
    with pytest.raises(ScenarioError, match="shipped: curl, default"):
        Scenario.load("no-such-scenario")


def test_toml_round_trip(tmp_path):
    sc = Scenario.load("default")
    f = tmp_path / "x.toml"
    f.write_text(sc.to_toml())
    assert Scenario.load(f) == sc


def test_changing_segments_keeps_the_start_shape():
    sc = Scenario.load("free").with_robot(segments=20)  # a 0.1 rad x 10 curl
    assert len(sc.start) == 20
    assert sum(sc.start) == pytest.approx(1.0)
    assert all(q == pytest.approx(0.05) for q in sc.start)


def test_a_start_that_overlaps_itself_is_refused_naming_the_links():
    data = {"robot": {"segments": 10, "a": 0.03, "b": 0.05}, "start": {"q": [0.9] * 10},
            "goal": {"position": [0.3, 0.3]}}
    with pytest.raises(ScenarioError, match=r"start.q: start pose overlaps itself: link_0 and link_7 touch"):
        Scenario.from_dict(data)
