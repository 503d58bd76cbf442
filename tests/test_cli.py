import os
import subprocess
import sys

import mujoco
import pytest

from tenseg_sim import cli
from tenseg_sim.config.scenario import Scenario


def test_model_command_writes_robot_and_scene(tmp_path):
    out = tmp_path / "scene.xml"
    assert cli.main(["model", "--segments", "6", "--out", str(out)]) == 0
    assert (tmp_path / "tenseg_6.xml").exists()
    assert mujoco.MjModel.from_xml_path(str(out)).njnt == 6


def test_model_command_takes_scenario_with_override(tmp_path):
    out = tmp_path / "scene.xml"
    assert cli.main(["model", "--scenario", "free", "--segments", "12", "--out", str(out)]) == 0
    assert mujoco.MjModel.from_xml_path(str(out)).njnt == 12


def test_random_scenario_command_is_deterministic(tmp_path):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    for f in (a, b):
        argv = ["scenario", "random", "--segments", "8", "--obstacles", "3", "--seed", "5", "--out", str(f)]
        assert cli.main(argv) == 0
    assert Scenario.load(a) == Scenario.load(b)


def test_cli_refuses_to_overwrite_a_users_file(tmp_path, capsys):
    f = tmp_path / "mine.toml"
    f.write_text("my notes\n")
    code = cli.main(["scenario", "random", "--segments", "8", "--obstacles", "3", "--seed", "5", "--out", str(f)])
    assert code == 2 and f.read_text() == "my notes\n"
    assert "--force" in capsys.readouterr().err


def test_invalid_scenario_prints_one_line_and_exits_nonzero(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('[robot]\nsegments = 3\na = -1.0\nb = 0.05\n[goal]\nposition = [0.2, 0.0]\n')
    proc = subprocess.run([sys.executable, "-m", "tenseg_sim.cli", "scenario", "check", str(f)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "robot.a: must be > 0" in lines[0]
    assert "Traceback" not in proc.stderr


def test_plan_command_writes_path_json_and_png(tmp_path):
    import json

    assert cli.main(["plan", "default", "--out", str(tmp_path), "--grid", "51", "41", "--method", "naive"]) == 0
    doc = json.loads((tmp_path / "path.json").read_text())
    assert set(doc) == {"waypoints", "length", "method", "grid", "time_s"}
    assert doc["grid"] == [51, 41] and doc["method"] == "naive" and len(doc["waypoints"]) == 41
    assert (tmp_path / "path.png").stat().st_size > 10_000


@pytest.fixture(scope="module")
def free_run(tmp_path_factory):
    """One `tenseg-sim run free` with a small video and two overrides, shared by the tests that read its outputs."""
    out = tmp_path_factory.mktemp("free") / "run"
    code = cli.main(["run", "free", "--out", str(out), "--controller", "daqp", "--width", "160", "--height", "120",
                     "--fps", "5", "--quiet", "--set", "robot.stiffness=3000",
                     "--set", "limits.obstacle_distance.margin=0.02"])
    return code, out


def test_run_command_writes_every_output(free_run):
    import csv
    import json

    import imageio.v3 as iio

    code, out = free_run
    assert code == 0
    m = json.loads((out / "metrics.json").read_text())
    for key in ("success", "reason", "contacts", "min_clearance", "final_error", "path_length", "planned_length",
                "joint_motion", "max_tracking_error", "steps", "sim_time", "wall_time", "controller", "segments",
                "render_time", "video_frames", "command_time", "git_revision", "version_mujoco"):
        assert key in m
    assert m["controller"] == "daqp" and m["controller_preset"]["solver"] == "daqp"
    assert m["command_time"] > m["wall_time"] + m["render_time"]
    with open(out / "trajectory.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][:3] == ["t [s]", "q_1 [rad]", "q_2 [rad]"] and "qdot_10 [rad/s]" in rows[0]
    assert "u_10_right [m]" in rows[0] and rows[0][-2:] == ["status", "phase"]
    hold = round(m["controller_preset"]["loop"]["hold_time"] * m["controller_preset"]["loop"]["rate"])
    assert len(rows) - 1 == m["steps"] + 1 + hold  # a row a step, the goal's, one a control period of the hold
    assert mujoco.MjModel.from_xml_path(str(out / "scene.xml")).njnt == 10
    assert iio.imread(out / "run.mp4").shape[1:] == (120, 160, 3)
    assert (out / "plot.png").exists()


def test_run_folder_holds_the_exact_scenario_with_the_overrides(free_run):
    import json

    _, out = free_run
    sc = Scenario.load(out / "scenario.toml")
    assert sc == Scenario.load("free").with_robot(stiffness=3000.0)
    preset = json.loads((out / "metrics.json").read_text())["controller_preset"]
    assert preset["limits"]["obstacle_distance"]["margin"] == 0.02


def test_readme_metrics_table_lists_every_metrics_key(free_run):
    import json
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    lines = readme.splitlines()
    start = lines.index("| key of `metrics.json` | meaning |") + 2
    table = lines[start:lines.index("", start)]
    documented = {key for line in table for key in re.findall(r"`([a-z_<>-]+)`", line.split(" | ")[0])}
    metrics = json.loads((free_run[1] / "metrics.json").read_text())
    keys = {"version_<package>" if k.startswith("version_") else k for k in metrics}
    assert keys - documented == set()


def test_no_video_into_an_earlier_run_leaves_no_stale_output_and_keeps_user_files(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    for name in ("metrics.json", "run.mp4", "plot.png", "scenario.toml"):
        (out / name).write_text("from an earlier run")
    (out / "notes.txt").write_text("mine")
    assert cli.main(["run", "free", "--out", str(out), "--no-video", "--quiet", "--segments", "12"]) == 0
    assert not (out / "run.mp4").exists() and (out / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "notes.txt", "plot.png", "scenario.toml",
                                                     "scene.xml", "trajectory.csv"]
    assert Scenario.load(out / "scenario.toml").robot.segments == 12
    assert "for the whole command (start-up, outputs); wrote" in capsys.readouterr().out  # no video: not "video"


def test_the_summary_counts_the_video_in_the_whole_command_only_where_there_is_one(free_run):
    import json

    from tenseg_sim.cli.commands import _summary

    _, out = free_run
    m = json.loads((out / "metrics.json").read_text())
    assert "(start-up, outputs, video)" in _summary("free", m, out)


@pytest.mark.parametrize("argv", [["run", "free", "--no-video"], ["plan", "free"], ["sweep", "--segments", "3"],
                                  ["compare", "free"]])
def test_an_existing_file_as_output_folder_is_a_one_line_error(tmp_path, capsys, argv):
    f = tmp_path / "afile"
    f.write_text("mine")
    assert cli.main([*argv, "--out", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a file; give a folder" in err[0] and f.read_text() == "mine"


@pytest.mark.parametrize("argv", [["model", "--segments", "3"],
                                  ["scenario", "random", "--segments", "5", "--obstacles", "1", "--seed", "0"]])
def test_an_existing_folder_as_output_file_is_a_one_line_error(tmp_path, capsys, argv):
    assert cli.main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a folder; give a file name" in err[0]


def test_an_output_below_a_file_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "afile").write_text("mine")
    assert cli.main(["model", "--segments", "3", "--out", str(tmp_path / "afile" / "scene.xml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot write the output" in err[0]


@pytest.mark.parametrize(("argv", "message"), [
    (["run", "default", "--segments", "0", "--no-video"], "robot.segments: must be an integer >= 1, got 0"),
    (["model", "--segments", "3", "--a", "0"], "robot.a: must be > 0, got 0.0"),
    (["model", "--segments", "0"], "robot.segments: must be an integer >= 1, got 0"),
    (["run", "free", "--width", "0"], "render.width: must be > 0, got 0"),
    (["plan", "free", "--margin", "-1"], "planner.margin: must be >= 0"),
])
def test_zero_and_negative_values_on_the_command_line_are_validation_errors(tmp_path, capsys, argv, message):
    out = tmp_path / ("scene.xml" if argv[0] == "model" else "out")
    assert cli.main([*argv, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(("key", "message"), [
    ("robot.stifness=3", "robot.stifness: unknown key in robot; allowed: a, b, damping, damping_ratio, preload"),
    ("step.margin=0.02", "step.margin: unknown field; allowed: robot.*"),
    ("limits.obstacle_distance.margn=0.02", "limits.obstacle_distance.margn: unknown key"),
    ("limits.obstacle_distance.margin=0.02", "the preset 'global' switches limits.obstacle_distance off"),
    ("goal.position=[5.0, 5.0]", "goal.position: [5.0, 5.0] is beyond the reach"),
    ("loop.rate", "--set: expected KEY=VALUE, got 'loop.rate'"),
    ("solver=gurobi", "--set: solver: unknown 'gurobi'; allowed: daqp, osqp, paper, pinv"),  # not the preset file
])
def test_bad_set_overrides_are_one_line_errors(tmp_path, capsys, key, message):
    assert cli.main(["run", "free", "--out", str(tmp_path / "o"), "--no-video", "--set", key]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_plan_takes_set_overrides_of_the_planner_and_refuses_controller_fields(tmp_path, capsys):
    import json

    argv = ["plan", "default", "--out", str(tmp_path), "--set", "planner.grid=[51, 41]",
            "--set", "planner.method=naive"]
    assert cli.main(argv) == 0
    assert json.loads((tmp_path / "path.json").read_text())["grid"] == [51, 41]
    assert cli.main(["plan", "default", "--out", str(tmp_path), "--set", "loop.rate=50"]) == 2
    assert "loop.rate: is a controller field" in capsys.readouterr().err


def test_version_and_help_say_what_the_tool_does_and_what_it_ships(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out.strip() == "tenseg-sim 0.1.0"
    text = cli.parser().format_help()
    assert "collision-free motions of tensegrity manipulators" in text
    for name in ("default", "free", "narrow-gap", "daqp", "osqp", "paper", "pinv"):
        assert name in text


def test_run_help_says_segments_keep_the_start_shape(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "keeps its shape" in help_text and "straight" not in help_text


def test_missing_gl_library_is_a_one_line_error_naming_the_packages(tmp_path):
    """MUJOCO_GL names a backend whose library is missing (simulated): rendering says what to install."""
    script = ("import ctypes.util, sys; ctypes.util.find_library = lambda name: None; "
              "from tenseg_sim import cli; sys.exit(cli.main(sys.argv[1:]))")
    for backend, packages in (("osmesa", "libosmesa6"), ("egl", "libegl1 libegl-mesa0")):
        env = {**os.environ, "MUJOCO_GL": backend}
        proc = subprocess.run([sys.executable, "-c", script, "run", "free", "--out", str(tmp_path / backend),
                               "--quiet"], capture_output=True, text=True, env=env)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr
        assert f"MUJOCO_GL={backend}" in lines[0] and packages in lines[0]
    proc = subprocess.run([sys.executable, "-c", script, "scenario", "check", "free"], capture_output=True, text=True,
                          env={**os.environ, "MUJOCO_GL": "osmesa"})
    assert proc.returncode == 0 and "model compiles" in proc.stdout


def test_run_refuses_a_folder_holding_other_files(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert cli.main(["run", "free", "--out", str(tmp_path), "--no-video", "--quiet"]) == 2
    assert "not empty" in capsys.readouterr().err and (tmp_path / "notes.txt").read_text() == "mine"


def test_unknown_controller_is_one_line_error(capsys):
    assert cli.main(["run", "free", "--out", "/tmp/never", "--controller", "nope", "--no-video"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown controller 'nope'; available: daqp, global, osqp, paper, pinv" in err[0]


def test_view_without_display_says_so(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli.main(["view", "default"]) == 2
    assert "needs a display" in capsys.readouterr().err


@pytest.mark.parametrize("command", [["run"], ["scenario", "check"]])
def test_a_folder_given_as_the_scenario_is_named_as_the_input(tmp_path, capsys, command):
    """Bug: it said "cannot write the output: scen: Is a directory"."""
    (tmp_path / "scen").mkdir()
    out = ["--out", str(tmp_path / "o"), "--no-video"] if command == ["run"] else []
    assert cli.main([*command, str(tmp_path / "scen"), *out]) == 2
    err = capsys.readouterr().err
    assert "file: " in err and "scen' is a folder; give a scenario file" in err and "output" not in err
