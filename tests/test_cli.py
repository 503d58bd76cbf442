import subprocess
import sys

import mujoco

from tenseg_sim import cli
from tenseg_sim.scenario import Scenario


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


def test_run_command_writes_every_output(tmp_path):
    import csv
    import json

    import imageio.v3 as iio

    out = tmp_path / "run"
    code = cli.main(["run", "free", "--out", str(out), "--controller", "daqp", "--width", "160", "--height", "120",
                     "--fps", "5", "--quiet"])
    assert code == 0
    m = json.loads((out / "metrics.json").read_text())
    for key in ("success", "reason", "contacts", "min_clearance", "final_error", "path_length", "planned_length",
                "joint_motion", "max_tracking_error", "steps", "sim_time", "wall_time", "controller", "segments"):
        assert key in m
    assert m["controller"] == "daqp" and m["controller_preset"]["solver"] == "daqp"
    with open(out / "trajectory.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][:3] == ["t", "q_1", "q_2"] and rows[0][-1] == "u_10_right"
    assert len(rows) - 1 == m["steps"] + 2
    assert mujoco.MjModel.from_xml_path(str(out / "scene.xml")).njnt == 10
    assert iio.imread(out / "run.mp4").shape[1:] == (120, 160, 3)
    assert (out / "plot.png").exists()


def test_run_refuses_a_folder_holding_other_files(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert cli.main(["run", "free", "--out", str(tmp_path), "--no-video", "--quiet"]) == 2
    assert "not empty" in capsys.readouterr().err and (tmp_path / "notes.txt").read_text() == "mine"


def test_unknown_controller_is_one_line_error(capsys):
    assert cli.main(["run", "free", "--out", "/tmp/never", "--controller", "nope", "--no-video"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown controller 'nope'; available: daqp, osqp, paper, pinv" in err[0]


def test_view_without_display_says_so(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli.main(["view", "default"]) == 2
    assert "needs a display" in capsys.readouterr().err
