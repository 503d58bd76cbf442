import csv

import imageio.v3 as iio

from tenseg_sim import cli
from tenseg_sim.control.controller import Controller
from tenseg_sim.studies import compare


def test_compare_command_writes_table_plot_video_and_a_run_per_controller(tmp_path, capsys):
    argv = ["compare", "free", "--controllers", "daqp,pinv", "--out", str(tmp_path), "--video", "--width", "160",
            "--height", "120", "--fps", "2", "--quiet", "--segments", "8", "--view", "oblique"]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:3] == ["controller", "success", "contacts"]
    assert out[1].split()[:3] == ["daqp", "True", "0"] and out[2].split()[:3] == ["pinv", "True", "0"]
    with open(tmp_path / "compare.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["controller"] for r in rows] == ["daqp", "pinv"]
    assert {"min_clearance [m]", "sim_time [s]", "joint_motion [rad^2]", "contacts"} <= set(rows[0])
    assert (tmp_path / "compare.png").stat().st_size > 10_000
    assert iio.imread(tmp_path / "compare.mp4").shape[1:] == (120, 320, 3)  # two panels side by side
    for name in ("daqp", "pinv"):  # as `run` writes them (issue 25: the run folders had no plot.png)
        assert {p.name for p in (tmp_path / name).iterdir()} == {"metrics.json", "trajectory.csv", "scene.xml",
                                                                 "scenario.toml", "plot.png"}
        assert iio.imread(tmp_path / name / "plot.png").shape[:2] == (726, 1408)


def test_compare_returns_rows_and_replaces_only_an_earlier_comparison(tmp_path):
    rows = compare.compare("narrow-gap", ["daqp", "pinv"], tmp_path)
    by_name = {r["controller"]: r for r in rows}
    assert by_name["daqp"]["success"] and by_name["daqp"]["contacts"] == 0 and by_name["daqp"]["min_clearance"] > 0
    assert not by_name["pinv"]["success"] and by_name["pinv"]["contacts"] > 0
    (tmp_path / "notes.txt").write_text("mine")
    compare.compare("narrow-gap", [Controller.load("daqp")], tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["compare.csv", "compare.png", "daqp", "notes.txt"]


def test_compare_refuses_a_folder_of_other_files(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert cli.main(["compare", "free", "--out", str(tmp_path)]) == 2
    assert "holds no previous comparison" in capsys.readouterr().err


def test_table_formats_millimetres_and_missing_values():
    rows = [compare.row("a", {"success": True, "contacts": 0, "min_clearance": 0.0123, "final_error": 0.001,
                              "sim_time": 5.0, "joint_motion": 0.1, "path_length": 1.0, "wall_time": 1.0,
                              "control_step_us": 300.0, "reason": "reached the goal"}),
            compare.row("b", {"success": False, "contacts": 2, "reason": "timeout"})]
    text = compare.format_table(rows).splitlines()
    assert text[1].split()[:5] == ["a", "True", "0", "12.3", "1"] and text[1].endswith("reached the goal")
    assert text[2].split()[:4] == ["b", "False", "2", "n/a"]
    assert compare.labels([Controller.load("daqp"), Controller.load("daqp")]) == ["daqp-1", "daqp-2"]
