"""tenseg-sim: plan and run collision-free motions of tensegrity manipulators in MuJoCo.

Each sub-command is one call of the Python API: ``run`` plans an end-effector
path, drives the simulated robot along it with a controller preset and writes
metrics, trajectory, model, plot and video; ``compare`` does that for several
presets; ``sweep`` varies any field over many runs; ``plan``, ``model`` and
``scenario`` write paths, MJCF models and scenario files.

Errors from the project's hierarchy (and unwritable outputs) are printed on
one line (``tenseg-sim: error: ...``) with exit code 2. ``run`` exits 0 when
the goal was reached without contact, 1 when the run stopped safely short of
it (see ``reason`` in metrics.json); ``sweep`` exits 1 when an episode raised.

Documentation: *Running* (``docs/running.md``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from tenseg_sim import __version__
from tenseg_sim.cli.commands import (
    FAULT_FLAGS,
    cmd_compare,
    cmd_model,
    cmd_plan,
    cmd_run,
    cmd_scenario_check,
    cmd_scenario_random,
    cmd_sweep,
    cmd_view,
    cmd_warmup,
)
from tenseg_sim.config.settings import PLANNER_METHODS
from tenseg_sim.errors import TensegSimError

#: What the tool does (the top of ``--help``).
DESCRIPTION = ("Plan and run collision-free motions of tensegrity manipulators in MuJoCo: plan an end-effector path, "
               "drive the simulated robot along it with a controller preset, and write metrics, trajectory, model, "
               "plot and video; compare presets, sweep any field, write models and scenarios.")
SET_HELP = ("override a scenario or preset field, validated like the TOML files; repeatable. VALUE is a TOML "
            "value: --set robot.stiffness=3000 --set goal.position=[0.4,0.1] --set limits.obstacle_distance.margin=0.02"
            " --set faults.sensor_noise=0.002 (keys: robot.*, start.q, goal.position, obstacles, name, render.*, "
            "faults.*, planner.*, solver, loop.*, tracking.*, strategy.*, motion.*, tasks.<name>.*, limits.<name>.*)")


def _shipped() -> str:
    from tenseg_sim.config.scenario_file import shipped
    from tenseg_sim.control.controller import Controller, available

    presets = ", ".join(f"{n} ({Controller.load(n).description})" for n in available())
    return f"Shipped scenarios: {', '.join(shipped())}. Controller presets: {presets}."


def _add_run_inputs(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file or shipped name")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--segments", type=int,
                   help="override robot.segments; the start pose keeps its shape (the curl is resampled)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help=SET_HELP)
    p.add_argument("--width", type=int, help="video width [px] (default 640; compare: of each panel)")
    p.add_argument("--height", type=int, help="video height [px] (default 480)")
    p.add_argument("--fps", type=int, help="video frame rate (default 30)")
    p.add_argument("--view", choices=("top", "oblique", "orbit"),
                   help="video camera: top (looking down, orthographic; the planar default), oblique (tilted, "
                        "perspective; the spatial default, a three-quarter view) or orbit (spatial: turning)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--force", action="store_true", help="write into a non-empty folder (only tenseg-sim's outputs "
                                                        "are ever replaced)")
    _add_faults(p)


def _add_faults(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("faults", "how the simulated robot differs from the controller's model: the [faults] "
                                       "table (tenseg_sim.config.faults); each flag is --set faults.KEY=VALUE")
    for key, (metavar, text) in FAULT_FLAGS.items():
        g.add_argument(f"--{key.replace('_', '-')}", type=float, metavar=metavar, help=text)
    g.add_argument("--tendon-failure", metavar="SEGMENT:SIDE:TIME[:MODE]",
                   help="at TIME [s] the SIDE (left, right) spring of SEGMENT (1..n) breaks (MODE broken, the "
                        "default) or keeps its rest length (stuck), e.g. 3:left:2.0")
    g.add_argument("--fault-seed", type=int, metavar="N", help="seed of the per-spring draws and of the noise "
                                                               "(integer >= 0, default 0)")


def _add_model(sub) -> None:
    m = sub.add_parser("model", help="write the MJCF robot and scene files")
    m.add_argument("--segments", type=int, help="number of segments n")
    m.add_argument("--a", type=float, help="triangle half base width [m] (default 0.03)")
    m.add_argument("--b", type=float, help="triangle height [m] (default 0.05)")
    m.add_argument("--scenario", help="scenario file or shipped name (obstacles, start pose)")
    m.add_argument("--out", required=True, help="scene file to write; the robot file goes beside it")
    m.add_argument("--force", action="store_true", help="overwrite files not generated by tenseg-sim")
    m.set_defaults(func=cmd_model)


def _add_run(sub) -> None:
    r = sub.add_parser("run", help="plan, then run the closed loop in MuJoCo; writes metrics, trajectory, video")
    _add_run_inputs(r)
    r.add_argument("--controller", default="global", help="preset name or TOML file (default global)")
    r.add_argument("--no-video", action="store_true", help="skip run.mp4")
    r.set_defaults(func=cmd_run)
    c = sub.add_parser("compare", help="run several controllers on one scenario: table, overlaid paths, video")
    _add_run_inputs(c)
    c.add_argument("--controllers", default="paper,daqp,pinv", help="comma-separated presets or files "
                                                                    "(default paper,daqp,pinv)")
    c.add_argument("--video", action="store_true", help="also write compare.mp4, the runs side by side")
    c.set_defaults(func=cmd_compare)


def _add_sweep(sub) -> None:
    w = sub.add_parser("sweep", help="sweep segments, controllers and any field; local pool or Dask")
    w.add_argument("spec", nargs="?", help="sweep spec TOML (see tenseg_sim.studies.sweep)")
    w.add_argument("--out", required=True, help="folder for results.csv and the summary plots")
    w.add_argument("--segments", help="A:B (inclusive), one value, or a comma-separated list")
    w.add_argument("--controllers", help="comma-separated preset names, e.g. paper,osqp,pinv")
    w.add_argument("--seeds", help="A:B (inclusive), one value, or a comma-separated list of seeds of the "
                                   "random scenarios")
    w.add_argument("--obstacles", type=int, help="obstacles per random scenario (default 5)")
    w.add_argument("--scenario", help="'random' (default), 'dense', or a scenario name/file to sweep")
    w.add_argument("--set", action="append", metavar="KEY=VALUE", help=SET_HELP + "; fixed in every episode")
    w.add_argument("--workers", type=int, default=1, help="local processes or LocalCluster workers")
    w.add_argument("--dask", help="'local' for a Dask LocalCluster, or a scheduler address tcp://HOST:8786")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_faults(w)
    w.set_defaults(func=cmd_sweep)


def _add_plan(sub) -> None:
    pl = sub.add_parser("plan", help="plan the collision-free end-effector path")
    pl.add_argument("scenario", help="scenario file or shipped name")
    pl.add_argument("--out", required=True, help="folder for path.json and path.png")
    pl.add_argument("--grid", type=int, nargs=2, metavar=("ROWS", "COLS"), help="override planner.grid")
    pl.add_argument("--method", choices=PLANNER_METHODS, help="override planner.method")
    pl.add_argument("--margin", type=float, help="override planner.margin [m]")
    pl.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="override a scenario field (robot.*, start.q, goal.position, obstacles, planner.*), "
                         "validated like the TOML file; repeatable")
    pl.set_defaults(func=cmd_plan)


def _add_scenario(sub) -> None:
    s = sub.add_parser("scenario", help="make or check scenario files")
    ss = s.add_subparsers(dest="action", required=True)
    r = ss.add_parser("random", help="write a valid random scenario (deterministic per seed)")
    r.add_argument("--segments", type=int, required=True)
    r.add_argument("--obstacles", type=int, required=True)
    r.add_argument("--seed", type=int, required=True)
    r.add_argument("--out", required=True, help="scenario file to write")
    r.add_argument("--force", action="store_true", help="overwrite files not generated by tenseg-sim")
    r.set_defaults(func=cmd_scenario_random)
    c = ss.add_parser("check", help="validate a scenario and compile its model")
    c.add_argument("file")
    c.set_defaults(func=cmd_scenario_check)


def parser() -> argparse.ArgumentParser:
    """The argument parser of ``tenseg-sim``."""
    p = argparse.ArgumentParser(prog="tenseg-sim", description=DESCRIPTION,
                                epilog=_shipped())
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    _add_model(sub)
    _add_run(sub)
    _add_sweep(sub)
    v = sub.add_parser("view", help="open MuJoCo's interactive viewer on a scenario")
    v.add_argument("scenario")
    v.set_defaults(func=cmd_view)
    _add_plan(sub)
    _add_scenario(sub)
    w = sub.add_parser("warmup", help="compile the numba kernels into numba's on-disk cache (make's set-up runs "
                                      "it), so that the first run does not")
    w.add_argument("--quiet", action="store_true", help="no progress line")
    w.set_defaults(func=cmd_warmup)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    try:
        code = args.func(args, argv)
    except TensegSimError as exc:
        print(f"tenseg-sim: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output that cannot be written: the system's own message says why
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"tenseg-sim: error: cannot write the output: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    return int(code or 0)
