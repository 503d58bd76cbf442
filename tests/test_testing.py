import importlib.metadata
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tenseg_sim.config.scenario import Robot, Scenario
from tenseg_sim.robot import segment
from tenseg_sim.testing import assert_contact_free, assert_no_snap_through, assert_reaches_goal

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


pytestmark = pytest.mark.xdist_group("narrow_gap_daqp")  # shares conftest's narrow_gap_daqp_run


@pytest.fixture(scope="module")
def gap_runs(narrow_gap_daqp_run, shipped_run):
    # pinv: the run tests/test_simulation.py's pinv-baseline test reads too (same group)
    return {"daqp": narrow_gap_daqp_run, "pinv": shipped_run("narrow-gap", "pinv")}


def _fake(q, metrics=None, scenario=None):
    """A result whose trajectory is the poses ``q`` (one per 10 ms), without obstacles."""
    q = np.atleast_2d(np.asarray(q, float))
    sc = scenario or Scenario.for_robot(Robot(q.shape[1], 0.03, 0.05))
    arrays = {"t": 0.01 * np.arange(len(q)), "q": q, "ee": np.zeros((len(q), 2)), "clearance": np.full(len(q), np.inf)}
    ctl = SimpleNamespace(name="mine", loop=SimpleNamespace(goal_tolerance=0.005))
    return SimpleNamespace(scenario=sc, controller=ctl, trajectory=SimpleNamespace(arrays=lambda: arrays),
                           metrics={"controller": "mine", "contacts": 0, "final_error": 0.0, **(metrics or {})})


def test_a_safe_run_passes_every_assertion(gap_runs):
    assert_contact_free(gap_runs["daqp"], min_clearance=0.005)
    assert_reaches_goal(gap_runs["daqp"])
    assert_no_snap_through(gap_runs["daqp"])


def test_a_colliding_run_fails_naming_the_time_the_link_and_the_obstacle(gap_runs):
    with pytest.raises(AssertionError) as exc:
        assert_contact_free(gap_runs["pinv"])
    message = str(exc.value)
    assert re.search(r"robot-obstacle contacts .*the first at t = \d+\.\d{3} s: link_\d+ touched obstacle_\d",
                     message)
    assert re.search(r"link_\d+ penetrated [\d.]+ mm into obstacle_\d at t = \d+\.\d{3} s", message)


def test_too_little_clearance_fails_with_the_closest_link_and_obstacle(gap_runs):
    closest = gap_runs["daqp"].metrics["min_clearance"]
    assert_contact_free(gap_runs["daqp"], min_clearance=0.99 * closest)
    with pytest.raises(AssertionError, match=r"link_\d+ came within [\d.]+ mm of obstacle_\d at t = [\d.]+ s "
                                             r"\(required: at least [\d.]+ mm\)"):
        assert_contact_free(gap_runs["daqp"], min_clearance=closest + 0.001)


def test_a_body_touching_itself_fails_naming_both_links():
    curl = np.full(8, 0.9)  # within the working limit, but the chain wraps onto itself
    assert_contact_free(_fake([np.zeros(8)]))
    with pytest.raises(AssertionError, match=r"link_\d touched link_\d at t = 0.010 s"):
        assert_contact_free(_fake([np.zeros(8), curl]))
    with pytest.raises(AssertionError, match=r"3 self-contacts .*at t = 1.500 s: link_2_upper touched link_5"):
        assert_contact_free(_fake([np.zeros(8)], {"self_contacts": 3, "first_self_contact": [1.5, "link_2_upper",
                                                                                              "link_5_lower"]}))


def test_missing_the_goal_fails_saying_how_far_and_why(gap_runs):
    assert_reaches_goal(gap_runs["daqp"], tolerance=0.001)
    with pytest.raises(AssertionError, match=r"narrow-gap / pinv: the end effector ended [\d.]+ mm from the goal "
                                             r"\[0.56, -0.046\] at t = [\d.]+ s \(tolerance 5.0 mm; closest"):
        assert_reaches_goal(gap_runs["pinv"])


def test_a_hinge_beyond_the_tension_limit_fails_naming_it():
    limit = segment.tension_limit(0.03, 0.05)
    assert_no_snap_through(_fake([np.zeros(4), np.full(4, 0.99 * limit)]))
    with pytest.raises(AssertionError, match=r"hinge_3 \(between link_2 and link_3\) snapped through at t = 0.010 s: "
                                             r"q = -1.09\d+ rad, beyond the tension limit"):
        assert_no_snap_through(_fake([np.zeros(4), [0.0, 0.0, -1.01 * limit, 0.0]]))
    with pytest.raises(AssertionError, match="the run counted 2 snap-throughs"):
        assert_no_snap_through(_fake([np.zeros(4)], {"snap_throughs": 2}))


@pytest.fixture(scope="module")
def user_session(tmp_path_factory):
    """A user's pytest session in a fresh process: a file of plugin fixtures and the README's example, run together.

    One process for both files: each start pays the import and the kernel load. ``-rA`` lists each test's outcome.
    """
    folder = tmp_path_factory.mktemp("user")
    (folder / "test_names.py").write_text(
        "def test_s(tenseg_scenario):\n    assert tenseg_scenario.robot.segments > 0\n\n"
        "def test_c(tenseg_controller):\n    assert tenseg_controller.loop.rate > 0\n\n"
        "def test_safe(tenseg_safe_controller):\n    assert tenseg_safe_controller.solver != 'pinv'\n")
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", README, re.S) if b.startswith("# not run: a pytest")]
    (folder / "test_my_controller.py").write_text(block)
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rA", "-p", "no:cacheprovider", "test_names.py",
                           "test_my_controller.py"], cwd=folder, capture_output=True, text=True)
    outcomes = {}  # file -> outcome -> count, from the short summary's "PASSED test_x.py::test_y[...]" lines
    for outcome, file in re.findall(r"^(PASSED|FAILED|ERROR|SKIPPED|XFAIL|XPASS) (test_\w+\.py)", proc.stdout, re.M):
        outcomes.setdefault(file, {}).setdefault(outcome, 0)
        outcomes[file][outcome] += 1
    return proc, outcomes


def test_the_pytest_plugin_is_registered_and_parametrises_over_shipped_names(user_session):
    assert "tenseg_sim.testing.pytest_plugin" in {e.value for e in importlib.metadata.entry_points(group="pytest11")}
    proc, outcomes = user_session
    # 4 scenarios + 5 presets + 4 safe presets
    assert outcomes.get("test_names.py") == {"PASSED": 13}, proc.stdout + proc.stderr


def test_the_readme_pytest_example_passes_under_pytest(user_session):
    proc, outcomes = user_session
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert set(outcomes.get("test_my_controller.py", {})) == {"PASSED"}, proc.stdout + proc.stderr
