"""Progress of a run: the stage events of the API, the command line's status line and stage lines (issue 25.4)."""

import io
import os
import pty
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numba
import pytest
from numba.core import event

from tenseg_sim import cli
from tenseg_sim.config.scenario import Scenario
from tenseg_sim.control.controller import Controller
from tenseg_sim.control.reference import Reference
from tenseg_sim.motion.strategy import Global
from tenseg_sim.outputs import progress
from tenseg_sim.redundancy import make_solver
from tenseg_sim.sim import simulation
from tenseg_sim.sim.warmup import TINY

TOML = """name = "tiny"
[robot]
segments = 3
a = 0.03
b = 0.05
[start]
q = [0.1, 0.1, 0.1]
[goal]
position = [0.25, 0.1]
"""


class Recorder:
    def __init__(self):
        self.events = []

    def __call__(self, stage, done=0.0, total=0.0, unit=""):
        self.events.append((stage, done, total, unit))

    def stages(self):
        return [s for k, (s, *_) in enumerate(self.events) if k == 0 or self.events[k - 1][0] != s]


def _short(name):
    ctl = Controller.load(name)
    return replace(ctl, planner=replace(ctl.planner, grid=(21, 21)), loop=replace(ctl.loop, timeout=1.0))


def test_the_reporter_gets_the_stages_in_order_with_their_budgets():
    rec = Recorder()
    simulation.run(Scenario.from_dict(TINY), _short("global"), progress=rec)
    assert rec.stages()[:2] == ["plan", "rollout"] and rec.stages()[-1] == "run"
    rollout = [e for e in rec.events if e[0] == "rollout"]
    assert [e[1] for e in rollout] == sorted(e[1] for e in rollout) and rollout[0][2] > rollout[-1][1]
    assert {e[3] for e in rollout} == {"steps"}
    run = [e for e in rec.events if e[0] == "run"]
    assert len(run) > 3 and all(0.0 <= t <= budget + 1e-9 and budget == 1.0 for _, t, budget, _ in run)
    assert run[-1][1] > run[0][1] and {e[3] for e in run} == {"s simulated"}


def test_a_local_preset_has_no_rollout_and_the_default_reports_nothing(capsys):
    rec = Recorder()
    simulation.run(Scenario.from_dict(TINY), _short("daqp"), progress=rec)
    assert rec.stages() == ["plan", "run"]
    simulation.run(Scenario.from_dict(TINY), _short("daqp"))
    assert capsys.readouterr() == ("", "")


def test_a_joint_space_plan_reports_its_wall_time_cap():
    rec = Recorder()
    sc, ctl = Scenario.from_dict(TINY), _short("global")
    strategy = Global(sc, ctl, None, "no end-effector path", rec)
    strategy.plan(Reference(sc, ctl.step, make_solver(ctl.solver)))
    assert rec.events[0] == ("motion plan", 0.0, ctl.motion.wall_cap, "s")  # its budgets count work, not seconds


def test_in_a_log_each_stage_gets_one_line_when_it_ends():
    out = io.StringIO()
    with progress.StageReporter(out, live=False) as report:
        report("plan")
        report("rollout", 0, 100, "steps")
        report("rollout", 40, 100, "steps")
        report("motion plan", 0.0, 90.0, "s")
        report("run", 2.5, 7.25, "s simulated")
    lines = out.getvalue().splitlines()
    assert [line.split(" took ")[0] for line in lines] == [
        "tenseg-sim: plan", "tenseg-sim: rollout", "tenseg-sim: motion plan", "tenseg-sim: run"]
    assert lines[1].endswith("s (40 of 100 steps)") and lines[2].endswith("s (cap 90 s)")
    assert lines[3].endswith("s (2.50 of 7.25 s simulated)") and "\r" not in out.getvalue()


def test_on_a_terminal_a_status_line_shows_the_stage_against_its_budget():
    out = io.StringIO()
    with progress.StageReporter(out, live=True, interval=0.01) as report:
        report("rollout", 40, 100, "steps")
        time.sleep(0.2)
        report("motion plan", 0.0, 90.0, "s")
        time.sleep(0.2)
    text = out.getvalue()
    assert "\r\x1b[Ktenseg-sim: rollout: 40/100 steps, " in text
    assert "\r\x1b[Ktenseg-sim: motion plan: 0." in text and " s of a 90 s cap" in text
    assert text.endswith("\n") and text.count("\n") == 2


def test_an_error_leaves_no_half_stage_line():
    out = io.StringIO()
    with pytest.raises(RuntimeError), progress.StageReporter(out, live=False) as report:
        report("plan")
        raise RuntimeError("boom")
    assert out.getvalue() == ""


def test_numba_compiling_shows_on_the_line_and_counts_in_the_stage(monkeypatch):
    monkeypatch.setattr(progress, "NOTED_COMPILE", 0.0)
    out = io.StringIO()
    with progress.StageReporter(out, live=False) as report:
        report("rollout", 0, 10, "steps")
        event.start_event("numba:compile")
        assert report.status().endswith(progress.COMPILING)
        event.end_event("numba:compile")
        assert not report.status().endswith(progress.COMPILING)
        numba.njit(lambda x: x + 1)(1)  # a real compilation (not cached: a fresh lambda)
    assert "s of it compiling numba kernels, cached for later runs)" in out.getvalue()
    compiled = report.clock.total
    numba.njit(lambda x: x + 2)(1)  # after the reporter: not listened to any more
    assert report.clock.total == compiled > 0.0


def test_the_cli_prints_stage_lines_in_a_log_and_none_with_quiet(tmp_path, capsys):
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(TOML)
    argv = ["run", str(scenario), "--controller", "daqp", "--no-video", "--set", "loop.timeout=1.0"]
    cli.main([*argv, "--out", str(tmp_path / "a")])
    err = capsys.readouterr().err.splitlines()
    assert [line.split(" took ")[0] for line in err] == ["tenseg-sim: plan", "tenseg-sim: run"]
    cli.main([*argv, "--out", str(tmp_path / "b"), "--quiet"])
    assert capsys.readouterr().err == ""


def test_the_cli_shows_a_status_line_on_a_pseudo_terminal(tmp_path):
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(TOML)
    master, slave = pty.openpty()
    env = {**os.environ, "PYTHONPATH": str(Path(cli.__file__).parents[2])}
    proc = subprocess.Popen([sys.executable, "-m", "tenseg_sim.cli", "run", str(scenario), "--out", str(tmp_path / "o"),
                             "--controller", "daqp", "--no-video", "--set", "loop.timeout=1.0"],
                            stdout=subprocess.DEVNULL, stderr=slave, env=env)
    os.close(slave)
    chunks = []
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        chunks.append(chunk)
    assert proc.wait(timeout=300) in (0, 1)  # reached, or stopped at the 1 s budget
    os.close(master)
    text = b"".join(chunks).decode()
    assert "\r\x1b[Ktenseg-sim: plan took " in text and "\r\x1b[Ktenseg-sim: run took " in text
