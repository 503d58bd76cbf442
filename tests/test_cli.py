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
        assert cli.main(["scenario", "random", "--segments", "8", "--obstacles", "3", "--seed", "5", "--out", str(f)]) == 0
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
