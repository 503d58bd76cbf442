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
    return {limit: [f"{what} ({', '.join(parts)})" if parts[0] else what for what, parts in items.items()]
            for limit, items in held.items()}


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
    n, m, lim = sc.robot.segments, len(sc.obstacles), sc.robot.working_limit
    at_limit = [f"hinge_{s + 1}" for s in np.flatnonzero(np.abs(reference.q) >= lim - AT_LIMIT)]
    safe = reference.solver.safe  # pinv's rows are assembled but not enforced: none holds it back
    active = _active(reference, report, n, m) if safe else {}
    guarding = {lim.name: lim.guards for lim in reference.step.limits}
    steps = sum(statuses.values())
    relaxed = (statuses.get("relaxed", 0) + statuses.get("held", 0)) / steps if steps else 0.0
    plans = strategy.get("plans", [])
    failure = plans[-1].get("error") if plans else None
    head = reason.replace(f": {failure}", "") if failure else reason
    doc = {"hinges_at_limit": at_limit, "active_rows": active, "relaxed_share": relaxed,
           "plans": len(plans), "planning_time": float(sum(p.get("time_s", 0.0) for p in plans)),
           "chronology": chronology(strategy, head)}
    parts = [singular] if (singular := _singular(reference, report)) else []
    blockers = [row for name, rows in active.items() if guarding.get(name) == "obstacles" for row in rows]
    links = [row for name, rows in active.items() if guarding.get(name) == "links" for row in rows]
    if not safe:
        parts.append(f"the {reference.solver.name} solver enforces no rows")
    if blockers:
        parts.append(f"held back by {', '.join(blockers[:4])}")
    if links:
        parts.append(f"by its own links ({', '.join(links[:3])})")
    if at_limit:
        parts.append(f"{', '.join(at_limit[:6])} at the working limit")
    if steps:
        parts.append(f"{relaxed:.0%} of the steps could not follow the path (relaxed)")
    if statuses.get("fallback", 0):
        parts.append(f"{statuses['fallback'] / steps:.0%} of the steps fell back from the paper's method to DAQP "
                     f"(fallback)")
    if plans:
        parts.append(f"{len(plans)} joint-space plan(s), the attempts in order in diagnosis.chronology")
    return doc, f"{head}: {'; '.join(parts)}" if parts else head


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
