"""What the plot and the video say about a run: its short status and the plan it followed.

Documentation: *Running scenarios* (``docs/running.md``).
"""

from __future__ import annotations

import textwrap

import numpy as np
from numpy.typing import NDArray

#: Longest status line of a figure title [characters]; a longer status wraps onto a second line.
STATUS_WIDTH = 70


def outcome(metrics: dict) -> str:
    """``success: reached the goal``, or ``stopped:`` and the first clause of the reason, and the contacts."""
    if metrics["success"]:
        return "success: reached the goal"
    short = metrics["reason"].split(":")[0].split(" (")[0].split(";")[0]
    contacts = f", {metrics['contacts']} contacts" if metrics["contacts"] else ""
    return f"stopped: {short}{contacts}"


def status_title(head: str, metrics: dict) -> str:
    """``head - outcome``, wrapped at :data:`STATUS_WIDTH` characters onto at most two lines."""
    lines = textwrap.wrap(f"{head} – {outcome(metrics)}", STATUS_WIDTH, max_lines=2, placeholder=" ...")
    return "\n".join(lines)


def rows_margin(controller) -> float | None:
    """The clearance the obstacle rows of ``controller`` keep (its step's ``margin``) [m], or ``None`` for none.

    A solver that is not ``safe`` (``pinv``) drops the rows, so its preset's margin is none either.
    """
    from tenseg_sim.redundancy import SOLVERS

    solver = SOLVERS.get(controller.solver)
    margin = controller.step.margin  # 0 without obstacle rows
    return margin if margin > 0 and solver is not None and solver.safe else None


def followed_joint_path(metrics: dict) -> bool:
    """Whether the reference followed a joint-space plan (the ``global`` strategy's ``joint_path`` driver)."""
    return "joint_path" in ((metrics.get("strategy") or {}).get("drivers") or [])


def followed_plan(result) -> tuple[NDArray, str]:
    """The plan the run followed, as an end-effector path, and its legend label.

    The planned end-effector path, unless the reference followed a joint-space plan: then the
    path its end effector took (the reference's, from the recorded ``q_ref``), since the planned
    end-effector path is one the robot never followed.

    Args:
        result: A :class:`~tenseg_sim.sim.simulation.RunResult`.

    Returns:
        ``(points, label)``: shape (k, 2) [m] (empty without a plan).
    """
    if not followed_joint_path(result.metrics):
        return result.planned, "planned end-effector path"
    from tenseg_sim.robot import kinematics  # numba: not on `import tenseg_sim`, which imports the video module

    b = result.scenario.robot.b
    tips = np.array([kinematics.forward(q, b)[1] for q in result.trajectory.arrays()["q_ref"]])
    return tips, "joint-space plan (reference tip)"
