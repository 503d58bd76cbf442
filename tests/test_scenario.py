import math
from dataclasses import replace

import numpy as np
import pytest

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.scenario_file import shipped
from tenseg_sim.errors import ScenarioError, TensegSimError
from tenseg_sim.robot import geometry, inverse_kinematics, kinematics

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
        ("goal.position", [5.0, 0.0], "goal.position", "beyond the reach"),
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
        Scenario.from_dict(_with(path, value)).check_reachable()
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


def _ten(goal, obstacles=()):
    return {"robot": {"segments": 10, "a": 0.03, "b": 0.05}, "goal": {"position": list(goal)},
            "obstacles": [{"center": list(c), "radius": r} for c, r in obstacles]}


@pytest.mark.parametrize(("fraction", "angle"), [(0.97, 0.1), (0.99, 0.1), (0.995, 0.05), (1.0, 0.0)])
def test_goals_near_the_full_reach_are_accepted(fraction, angle):
    goal = (fraction * math.cos(angle), fraction * math.sin(angle))
    sc = Scenario.from_dict(_ten(goal))
    gap, q = kinematics.closest_reachable(sc.goal, 10, 0.05, sc.robot.working_limit)
    assert gap < 1e-6 and np.abs(q).max() <= sc.robot.working_limit


def test_a_goal_inside_the_inflated_circle_but_reachable_clear_is_accepted():
    # 45 mm from the centre of a 40 mm obstacle: inside radius + sqrt(a^2 + b^2) = 98 mm
    obstacles = [((0.5, 0.345), 0.04)]
    sc = Scenario.from_dict(_ten((0.5, 0.3), obstacles))
    found, _ = inverse_kinematics.clear_configurations(np.array(sc.goal), 10, 0.03, 0.05, sc.robot.working_limit,
                                                       sc.centers, sc.radii, 1e-4, 1, [])
    assert found
    _, ee = kinematics.forward(found[0], 0.05)
    assert np.linalg.norm(ee - sc.goal) < 1e-4
    assert geometry.body_clearance(found[0], 0.03, 0.05, sc.centers, sc.radii).min() > 0


def test_a_goal_that_every_configuration_reaches_touching_an_obstacle_is_refused_naming_it():
    # a 40 mm slot between two obstacles: the 60 mm base of the last triangle cannot enter it
    obstacles = [((0.9, 0.9), 0.03), ((0.5, 0.37), 0.05), ((0.5, 0.23), 0.05)]
    with pytest.raises(ScenarioError, match=r"goal.position: \[0.5, 0.3\] cannot be reached clear: every "
                                            r"configuration .* touches obstacles\[[12]\]"):
        Scenario.from_dict(_ten((0.5, 0.3), obstacles)).check_reachable()


def test_construction_runs_no_search_and_resolve_checks_the_goal_once(tmp_path, monkeypatch):
    from tenseg_sim.robot import inverse_kinematics
    from tenseg_sim.sim.resolve import resolve

    calls = []
    search = inverse_kinematics.clear_configurations
    monkeypatch.setattr(inverse_kinematics, "clear_configurations", lambda *a, **k: calls.append(1) or search(*a, **k))
    obstacles = [((0.9, 0.9), 0.03), ((0.5, 0.37), 0.05), ((0.5, 0.23), 0.05)]
    sc = Scenario.from_dict(_ten((0.5, 0.3), obstacles))  # unreachable clear, but constructing it searches nothing
    sc = replace(sc, name="copy")
    assert calls == []
    f = tmp_path / "slot.toml"
    f.write_text(sc.to_toml())
    with pytest.raises(ScenarioError, match=r"slot.toml: goal.position: \[0.5, 0.3\] cannot be reached clear"):
        resolve(f, "daqp", [("robot.stiffness", 2500.0), ("loop.speed", 0.05)])
    assert calls == [1]


@pytest.mark.parametrize("distance", [0.08, 0.055])
def test_a_goal_outside_an_obstacle_is_accepted_where_a_clear_configuration_reaches_it(distance):
    """Issue 25: the docs said a goal must be r + sqrt(a^2 + b^2) (108 mm here) from an obstacle's centre.

    The end effector is the midpoint of the last triangle's base edge, and the triangle lies behind it: with
    the last link pointing at the centre, the body's point nearest the centre is the end effector itself, so
    a contact-free configuration reaches any goal outside the obstacle that the rest of the chain can get to.
    """
    centre = np.array([0.5, 0.3]) + [0.0, distance]
    sc = Scenario.from_dict(_ten((0.5, 0.3), [(centre, 0.05)])).check_reachable()
    found, _ = inverse_kinematics.clear_configurations(np.array(sc.goal), 10, 0.03, 0.05, sc.robot.working_limit,
                                                       sc.centers, sc.radii, 1e-4, 1, [])
    assert found and geometry.body_clearance(found[0], 0.03, 0.05, sc.centers, sc.radii).min() > 0
    with pytest.raises(ScenarioError, match=r"is inside obstacles\[0\]: it must be > radius"):
        Scenario.from_dict(_ten((0.5, 0.3), [(np.array([0.5, 0.3]) + [0.0, 0.0499], 0.05)]))


def test_the_documented_goal_rules_are_the_ones_validation_applies():
    """Issue 25: a goal at 99.2 % of 2bn was accepted though the docs allowed 98 %; both now say what the code does."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    Scenario.from_dict(_ten((0.992 * math.cos(0.05), 0.992 * math.sin(0.05)))).check_reachable()
    with pytest.raises(ScenarioError, match="is out of reach"):  # within 2bn, but not within the working limit
        Scenario.from_dict(_ten((0.0, 0.95))).check_reachable()
    page = " ".join((root / "docs" / "scenarios.md").read_text().split())
    assert "98 %" not in page and "within `r + sqrt(a²+b²)` of an obstacle centre" not in page
    assert "inside an obstacle (`|goal − c| ≤ r`)" in page and "no pose within the working limit" in page
    assert "within 98 % of the reach" not in (root / "README.md").read_text()
