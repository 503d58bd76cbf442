"""Why a run stopped short of the goal, in terms a user can act on.

:func:`diagnose` reads the reference's last step and the run's counts: which hinges sat at their
working limit, which obstacles (and which pairs of links) held the reference back through active
rows, what share of the steps were relaxed (the end effector could not follow its path), and what
the strategy tried, in order (``chronology``), and for how long; the reason it gives is one line.

Documentation: *The closed loop* (``docs/closed-loop.md``).
"""

from __future__ import annotations

import numpy as np

from tenseg_sim.control.reference import Reference, StepReport
from tenseg_sim.redundancy.base import StepResult
from tenseg_sim.redundancy.spatial_step import SpatialStep
from tenseg_sim.redundancy.tasks.singularity import THRESHOLD, alignment

#: A hinge this close to its working limit counts as at the limit [rad].
AT_LIMIT = 1e-3


def _active(reference: Reference, report: StepReport | None, n: int, m: int) -> dict[str, list[str]]:
    """What the active rows of the last step stand for, by limit (:meth:`~tenseg_sim.redundancy.Limit.describe`)."""
    held: dict[str, dict[str, list[str]]] = {}
    if report is None:
        return {}
    for slot in report.active:
        limit, key = report.problem.row(int(slot))
        owner = reference.step.limit(limit)  # None only if the driver changed the step since
        what, part = owner.describe(key, n, m) if owner is not None else (f"row {key}", "")
        held.setdefault(limit, {}).setdefault(what, []).append(part)
    return described(held)


def _singular(reference: Reference, report: StepReport | None) -> str:
    """The singular pose the reference stopped at, in words with its figures, or ``""``.

    Singular: the end effector's share along the last step's direction, ``|J_e^T u| / |J_e|_F``
    (:func:`~tenseg_sim.redundancy.tasks.singularity.alignment`), is below
    :data:`~tenseg_sim.redundancy.tasks.singularity.THRESHOLD`.
    """
    if report is None or report.problem.b.size < 2:
        return ""
    state, dp = reference.current, report.problem.b[:2]
    share = alignment(state.ee_jacobian, dp)
    if share >= THRESHOLD:
        return ""
    bent = float(np.abs(reference.q).max())
    pose = "straight" if bent < AT_LIMIT else f"nearly straight, largest |q| {bent:.3f} rad"
    along = float(np.linalg.norm(state.ee_jacobian.T @ dp) / np.linalg.norm(dp))
    return (f"the arm is at a singular pose ({pose}): the end-effector step has no component along the needed "
            f"direction ({1e3 * along:.2f} mm/rad of {1e3 * np.linalg.norm(state.ee_jacobian):.0f} mm/rad, "
            f"{share:.1%}; the last step missed {1e3 * report.ee_error:.2f} of {1e3 * np.linalg.norm(dp):.2f} mm)")


def diagnose(reason: str, reference: Reference, report: StepReport | None, statuses: dict[str, int],
             strategy: dict) -> tuple[dict, str]:
    """A stopped run's diagnosis, and its reason on one line.

    Args:
        reason: Why the loop stopped.
        reference: The reference where it stopped.
        report: Its last step (``None`` if it never took one).
        statuses: Solver statuses of every step, counted.
        strategy: The strategy's record (rollout, plans).

    Returns:
        ``(diagnosis, reason)``: the ``metrics.json`` document, its ``chronology`` what the strategy
        tried in order and how the loop stopped; and ``reason`` on one line, with what held the
        reference back (without the last plan's error, which the chronology holds).
    """
    sc = reference.scenario
    n, m = sc.robot.segments, len(sc.obstacles)
    at_limit = hinges_at_limit(reference.q, sc.robot.working_limit)
    safe = reference.solver.safe  # pinv's rows are assembled but not enforced: none holds it back
    active = _active(reference, report, n, m) if safe else {}
    guarding = {lim.name: lim.guards for lim in reference.step.limits}
    plans = strategy.get("plans", [])
    failure = plans[-1].get("error") if plans else None
    head = reason.replace(f": {failure}", "") if failure else reason
    doc = {"hinges_at_limit": at_limit, "active_rows": active, "relaxed_share": relaxed_share(statuses),
           "plans": len(plans), "planning_time": float(sum(p.get("time_s", 0.0) for p in plans)),
           "chronology": chronology(strategy, head)}
    parts = [singular] if (singular := _singular(reference, report)) else []
    parts += obstructions(active, guarding, at_limit, statuses, "" if safe else reference.solver.name)
    if plans:
        parts.append(f"{len(plans)} joint-space plan(s), the attempts in order in diagnosis.chronology")
    return doc, f"{head}: {'; '.join(parts)}" if parts else head


def hinges_at_limit(q: np.ndarray, working_limit: float) -> list[str]:
    """The hinges within :data:`AT_LIMIT` of the working limit, by name."""
    return [f"hinge_{s + 1}" for s in np.flatnonzero(np.abs(q) >= working_limit - AT_LIMIT)]


def relaxed_share(statuses: dict[str, int]) -> float:
    """The share of the steps that could not follow the path (relaxed, or held by the gate)."""
    steps = sum(statuses.values())
    return (statuses.get("relaxed", 0) + statuses.get("held", 0)) / steps if steps else 0.0


def obstructions(active: dict[str, list[str]], guarding: dict[str, str], at_limit: list[str], statuses: dict[str, int],
                 unenforced: str = "") -> list[str]:
    """What held the reference back, in words, for the planar and the spatial loop alike.

    Args:
        active: The last step's active rows in words, by limit name.
        guarding: What each limit guards (``"obstacles"``, ``"links"`` or ``"springs"``), by name.
        at_limit: The hinges at the working limit.
        statuses: Solver statuses of every step, counted.
        unenforced: The name of a solver that enforces no rows (pinv), else ``""``.
    """
    parts = [f"the {unenforced} solver enforces no rows"] if unenforced else []
    blockers = [row for name, rows in active.items() if guarding.get(name) == "obstacles" for row in rows]
    links = [row for name, rows in active.items() if guarding.get(name) == "links" for row in rows]
    if blockers:
        parts.append(f"held back by {', '.join(blockers[:4])}")
    if links:
        parts.append(f"by its own links ({', '.join(links[:3])})")
    if springs := [row for name, rows in active.items() if guarding.get(name) == "springs" for row in rows]:
        parts.append(f"slowed to what the springs can stop ({', '.join(springs[:3])})")
    if at_limit:
        parts.append(f"{', '.join(at_limit[:6])} at the working limit")
    steps = sum(statuses.values())
    if steps:
        parts.append(f"{relaxed_share(statuses):.0%} of the steps could not follow the path (relaxed)")
    if statuses.get("fallback", 0):
        parts.append(f"{statuses['fallback'] / steps:.0%} of the steps fell back from the paper's method to DAQP "
                     f"(fallback)")
    return parts


def described(rows: dict[str, dict[str, list[str]]]) -> dict[str, list[str]]:
    """Active rows grouped by limit and by what they keep apart, in words: ``"obstacles[0] (link_3, link_4)"``."""
    return {limit: [f"{what} ({', '.join(dict.fromkeys(parts))})" if parts[0] else what
                    for what, parts in items.items()] for limit, items in rows.items()}


def diagnose_spatial(reason: str, q: np.ndarray, working_limit: float, step: SpatialStep, last: StepResult | None,
                     statuses: dict[str, int], governed: int, n: int, m: int, unenforced: str = "") -> tuple[dict, str]:
    """A stopped spatial run's diagnosis, and its reason on one line, in the planar loop's terms.

    Args:
        reason: Why the loop stopped.
        q: The reference where it stopped [rad].
        working_limit: The hinges' working limit [rad].
        step: The step of the driver that took the last step (its rows' slots).
        last: The last solved step (``None`` if none was solved).
        statuses: Solver statuses of every step, counted (``held``: braked by the gate).
        governed: Steps the governor slowed (the springs' authority).
        n: Joints.
        m: Obstacles.
        unenforced: The name of a solver that enforces no rows (pinv), else ``""``.

    Returns:
        ``(diagnosis, reason)``: the hinges at the limit, the last step's active rows in words, the
        relaxed and governed shares; the reason with what held the reference back.
    """
    at_limit = hinges_at_limit(q, working_limit)
    rows: dict[str, dict[str, list[str]]] = {}
    for slot in [] if last is None or unenforced else last.active:
        limit, _ = step.limit_of(int(slot), n, m)
        what, part = step.describe(int(slot), n, m)
        rows.setdefault(limit.name, {}).setdefault(what, []).append(part)
    active = described(rows)
    steps = sum(statuses.values())
    doc = {"hinges_at_limit": at_limit, "active_rows": active, "relaxed_share": relaxed_share(statuses),
           "governed_share": governed / steps if steps else 0.0}
    parts = obstructions(active, {lim.name: lim.guards for lim in step.limits}, at_limit, statuses, unenforced)
    if governed:
        parts.append(f"{doc['governed_share']:.1%} of the steps slowed by the governor (the springs' authority)")
    return doc, f"{reason}: {'; '.join(parts)}" if parts else reason


def chronology(strategy: dict, reason: str) -> list[dict]:
    """What the strategy tried, in order, and how the loop stopped (``reason``): ``{"event", "time_s"}`` each.

    ``time_s`` is the wall time of the attempt [s] (none on the stop), kept out of the text so that
    identical runs give identical events.
    """
    events = []
    if "rollout" in strategy:
        rollout = strategy["rollout"]
        events.append({"event": f"rollout of the local method: {rollout['outcome']}", "time_s": rollout["time_s"]})
    for k, plan in enumerate(strategy.get("plans", []), 1):
        what = (f"failed: {plan['error']}" if "error" in plan else
                f"{plan.get('planner', 'a')} path of {plan['waypoints']} waypoints, {plan['length']:.3f} rad")
        events.append({"event": f"joint-space plan {k} {what}", "time_s": plan["time_s"]})
    return [*events, {"event": f"stopped: {reason}"}]
