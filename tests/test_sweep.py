import csv
import subprocess
import sys
import time

import pytest

from tenseg_sim import cli
from tenseg_sim.errors import ScenarioError
from tenseg_sim.studies.sweep import (
    TIMING_COLUMNS,
    SweepSpec,
    comparable,
    failed,
    parse_range,
    read_results,
    sweep,
)

SMALL = SweepSpec("random", 2, (0, 1), (("segments", (5, 6)), ("controller", ("daqp", "pinv"))))


def test_ranges_include_both_ends_and_reject_nonsense():
    assert parse_range("3:5", "x") == [3, 4, 5]
    assert parse_range([1, 2], "x") == [1, 2] and parse_range(7, "x") == [7]
    with pytest.raises(ScenarioError, match="empty"):
        parse_range("5:3", "vary.segments")
    with pytest.raises(ScenarioError, match="integers"):
        parse_range("a:b", "vary.segments")


def test_spec_file_expands_to_the_cartesian_product(tmp_path):
    f = tmp_path / "spec.toml"
    f.write_text('[base]\nscenario = "random"\nobstacles = 3\nseeds = "0:2"\n[vary]\nsegments = "4:5"\n'
                 'controller = ["paper", "pinv"]\n"limits.obstacle_distance.margin" = [0.01, 0.02]\n')
    spec = SweepSpec.load(f)
    assert len(spec.episodes()) == 2 * 2 * 2 * 3
    assert len({e.id for e in spec.episodes()}) == 24
    f.write_text("[base]\nscenaro = 'random'\n")
    with pytest.raises(ScenarioError, match="base.scenaro: unknown key"):
        SweepSpec.load(f)


def test_process_pool_and_dask_give_identical_rows(tmp_path):
    spec = SweepSpec("random", 2, (0, 1), (("segments", (5,)), ("controller", ("daqp", "pinv"))))  # 4 episodes
    pool = read_results(sweep(spec, tmp_path / "pool", workers=2, progress=False))
    # one Dask worker process: the rows are what is compared, and each process pays the import and kernel load
    dask = read_results(sweep(spec, tmp_path / "dask", workers=1, dask="local", progress=False))
    assert len(pool) == len(dask) == 4
    assert comparable(pool) == comparable(dask)
    assert all(r["git_revision"] and r["version_mujoco"] for r in pool)
    assert {p.name for p in (tmp_path / "pool").iterdir()} >= {"results.csv", "success_rate.png", "min_clearance.png",
                                                               "control_step_time.png", "joint_motion.png"}


def test_every_wall_time_metric_is_a_timing_column_that_comparable_drops():
    from tenseg_sim.sim.recorder import METRICS

    measured = {m.name for m in METRICS if m.name.endswith("_time") and m.name != "sim_time"} | {"control_step_us"}
    assert measured == set(TIMING_COLUMNS)


def test_killed_sweep_resumes_and_runs_every_episode_exactly_once(tmp_path):
    out = tmp_path / "sweep"
    argv = [sys.executable, "-m", "tenseg_sim.cli", "sweep", "--segments", "5:6", "--controllers", "daqp,pinv",
            "--seeds", "0:1", "--obstacles", "2", "--out", str(out), "--quiet"]
    proc = subprocess.Popen(argv)
    deadline = time.time() + 120
    while time.time() < deadline:
        if (out / "results.csv").exists() and len((out / "results.csv").read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    partial = len((out / "results.csv").read_text().splitlines()) - 1
    assert 2 <= partial < 8, "the sweep should have been killed mid-way"
    assert cli.main(argv[3:]) == 0
    with open(out / "results.csv", newline="") as f:
        ids = [row["episode"] for row in csv.DictReader(f)]
    assert len(ids) == 8 and len(set(ids)) == 8


def test_an_episode_that_raises_is_recorded_and_the_others_complete(tmp_path):
    """slow_error 0.45 and stop_error 0.4 are each valid, but not together."""
    spec = SweepSpec("random", 2, (0,), (("segments", (5,)), ("loop.slow_error", (0.45,)),
                                         ("loop.stop_error", (0.4, 0.6))))
    rows = read_results(sweep(spec, tmp_path, progress=False))
    bad = [r for r in rows if r["loop.stop_error"] == 0.4]
    good = [r for r in rows if r["loop.stop_error"] == 0.6]
    assert len(bad) == 1 and "slow_error < stop_error" in bad[0]["error"] and bad[0]["success"] is False
    assert len(good) == 1 and good[0]["error"] is None and good[0]["steps"] > 0
    assert failed(rows) == bad


def test_failed_rows_end_the_command_with_a_nonzero_exit_and_their_count(tmp_path, capsys):
    argv = ["sweep", "--segments", "4", "--seeds", "0", "--obstacles", "1", "--out", str(tmp_path), "--quiet",
            "--set", "loop.slow_error=0.45", "--set", "loop.stop_error=0.4"]
    assert cli.main(argv) == 1
    err = capsys.readouterr().err
    assert "1 of 1 episodes failed" in err and "slow_error < stop_error" in err


def test_one_segment_value_on_the_command_line_is_an_integer(tmp_path):
    """Bug: `--segments 3` reached robot.segments as the string '3' and every row failed."""
    argv = ["sweep", "--segments", "3", "--controllers", "daqp", "--seeds", "0:0", "--out", str(tmp_path), "--quiet"]
    assert cli.main(argv) == 0
    (row,) = read_results(tmp_path / "results.csv")
    assert row["segments"] == 3 and row["error"] is None and row["steps"] > 0
    assert parse_range("3", "x", integer=True) == [3] and parse_range("3,5", "x", integer=True) == [3, 5]
    with pytest.raises(ScenarioError, match="--segments: must be an integer"):
        parse_range("three", "--segments", integer=True)


@pytest.mark.parametrize(("argv", "message"), [
    (["--controllers", "daqp,daqpp"], "unknown controller 'daqpp'; available: daqp, global, osqp, paper, pinv"),
    (["--set", "limits.obstacle_distance.margn=0.02"], "limits.obstacle_distance.margn: unknown key"),
    (["--set", "step.margin=0.02"], "step.margin: unknown field"),
    (["--set", "robot.stifness=3000"], "robot.stifness: unknown key in robot"),
    (["--set", "limits.step_bound.dq_max=-1"], "limits.step_bound.dq_max: must be > 0"),
    (["--scenario", "default", "--segments", "2:3"], "vary.segments = 2: goal.position"),
    (["--scenario", "nowhere"], "no such file 'nowhere'"),
])
def test_the_whole_spec_is_checked_before_the_sweep_starts(tmp_path, capsys, argv, message):
    assert cli.main(["sweep", "--segments", "4", "--seeds", "0", "--out", str(tmp_path / "o"), "--quiet", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "o").exists()


def test_a_spec_file_with_a_misspelt_key_is_refused(tmp_path):
    f = tmp_path / "spec.toml"
    f.write_text('[vary]\nsegments = "4"\n"limits.obstacle_distance.margn" = [0.01]\n')
    with pytest.raises(ScenarioError, match="margn: unknown key"):
        sweep(SweepSpec.load(f), tmp_path / "o", progress=False)
    assert SweepSpec.load(f).vary[0] == ("segments", (4,))


def test_a_different_sweep_into_the_same_folder_is_refused(tmp_path):
    from tenseg_sim.errors import TensegSimError

    spec = SweepSpec("random", 2, (0,), (("segments", (5,)),))
    sweep(spec, tmp_path, progress=False)
    before = (tmp_path / "results.csv").read_text()
    other = SweepSpec("random", 2, (0,), (("segments", (5,)), ("limits.obstacle_clearance.margin", (0.02,))))
    with pytest.raises(TensegSimError, match="different sweep"):
        sweep(other, tmp_path, progress=False)
    assert (tmp_path / "results.csv").read_text() == before


def test_interacting_keys_are_checked_per_combination_and_only_the_invalid_rows_fail(tmp_path):
    """Bug: slow_error [0.3, 0.6] x stop_error [0.5, 0.7] was refused though (0.6, 0.7) is valid."""
    spec = SweepSpec("random", 1, (0,), (("segments", (3,)), ("controller", ("pinv",)),
                                         ("loop.slow_error", (0.3, 0.6)), ("loop.stop_error", (0.5, 0.7))))
    spec.check()  # 0.6 fails with the preset's stop_error 0.5 alone, but not with 0.7
    rows = read_results(sweep(spec, tmp_path, progress=False))
    bad = failed(rows)
    assert len(rows) == 4 and [(r["loop.slow_error"], r["loop.stop_error"]) for r in bad] == [(0.6, 0.5)]
    assert "slow_error < stop_error" in bad[0]["error"] and bad[0]["success"] is False
    with pytest.raises(ScenarioError, match="loop.stop_error: must be > 0"):
        SweepSpec("random", 1, (0,), (("loop.slow_error", (0.3, 0.6)), ("loop.stop_error", (-1.0, 0.7)))).check()


def test_results_hold_every_metric_nested_ones_as_json(tmp_path):
    """Bug: results.csv lacked strategy, diagnosis, planner, governed_steps, forced_steps, first_snap_through and
    controller_preset, though the docs say it holds every metrics.json field."""
    from tenseg_sim.sim.recorder import METRICS

    spec = SweepSpec("random", 1, (0,), (("segments", (3,)), ("controller", ("pinv",))))
    results = sweep(spec, tmp_path, progress=False)
    with open(results, newline="") as f:
        header = next(csv.reader(f))
    names = {m.name for m in METRICS} - {"scenario"} | {"scenario_name"}
    assert names <= set(header) and len(header) == len(set(header))
    (row,) = read_results(results)
    assert row["controller_preset"]["solver"] == "pinv" and row["strategy"]["strategy"] == "local"
    assert row["scenario"] == "random" and row["scenario_name"] and isinstance(row["forced_steps"], int)
