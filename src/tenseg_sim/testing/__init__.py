"""Assertions for tests of controllers: what tenseg-sim's own suite checks, for yours.

Each takes a :class:`~tenseg_sim.sim.simulation.RunResult` and raises :class:`AssertionError`
with a message naming the time, the links and the obstacle involved::

    from tenseg_sim.sim import simulation
    from tenseg_sim.testing import assert_contact_free, assert_reaches_goal

    result = simulation.run(Scenario.load("narrow-gap"), my_controller)
    assert_contact_free(result, min_clearance=0.005)
    assert_reaches_goal(result)

Links are named as in the model: ``link_0`` is the fixed base triangle, ``link_k`` the link
after ``hinge_k``. The pytest fixtures of the shipped scenarios and presets live in
:mod:`tenseg_sim.testing.pytest_plugin`.
"""

from __future__ import annotations

import numpy as np

from tenseg_sim.config.settings import within
from tenseg_sim.robot import body, segment


def _first(record) -> tuple[float, str, str] | None:
    """A ``(time, body, body)`` record of metrics.json (a list after a JSON round trip), or ``None``."""
    return None if not record else (float(record[0]), str(record[1]), str(record[2]))


def _contacts(result, key: str, first_key: str, what: str, scope: str = "") -> str | None:
    """The contacts counted under ``metrics[key]`` and the first of them (``metrics[first_key]``), as a message."""
    m = result.metrics
    if not m.get(key):
        return None
    first = _first(m.get(first_key))
    where = f"; the first at t = {first[0]:.3f} s: {first[1]} touched {first[2]}" if first else ""
    return f"{m[key]} {what} ({scope}summed over physics steps){where}"


def _obstacle_clearance(result, min_clearance: float) -> str | None:
    """The pose where the measured clearance is smallest, if below ``min_clearance``, as a message."""
    sc, tr = result.scenario, result.trajectory.arrays()
    if not sc.obstacles:
        return None
    i = int(np.argmin(tr["clearance"]))
    worst = float(tr["clearance"][i])
    if worst >= min_clearance and worst > 0.0:
        return None
    r = sc.robot
    gaps = body.obstacle_gaps(np.ascontiguousarray(tr["q"][i], dtype=float), r.a, r.b, sc.centers, sc.radii)
    link, obstacle = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
    return f"link_{link} {_gap(worst)} obstacle_{obstacle} at t = {tr['t'][i]:.3f} s {_required(min_clearance)}"


def _self_clearance(result, min_self_clearance: float) -> str | None:
    """The smallest distance between non-adjacent links over the measured poses, if too small, as a message."""
    r, tr = result.scenario.robot, result.trajectory.arrays()
    if r.segments < 2:
        return None
    gaps = np.array([body.self_gaps(np.ascontiguousarray(q, dtype=float), r.a, r.b).min() for q in tr["q"]])
    i = int(np.argmin(gaps))
    if gaps[i] >= min_self_clearance and gaps[i] > 0.0:
        return None
    pair = body.self_gaps(np.ascontiguousarray(tr["q"][i], dtype=float), r.a, r.b)
    k, ll = sorted(np.unravel_index(int(np.argmin(pair)), pair.shape))
    return f"link_{k} {_gap(gaps[i])} link_{ll} at t = {tr['t'][i]:.3f} s {_required(min_self_clearance)}"


def _gap(distance: float) -> str:
    if distance < 0:
        return f"penetrated {-1e3 * distance:.2f} mm into"
    return f"came within {1e3 * distance:.2f} mm of" if distance > 0 else "touched"


def _required(minimum: float) -> str:
    return f"(required: at least {1e3 * minimum:.2f} mm)" if minimum > 0 else "(required: no contact)"


def assert_contact_free(result, min_clearance: float = 0.0, min_self_clearance: float = 0.0) -> None:
    """Assert that the body touched neither an obstacle nor itself, with room to spare.

    Checks MuJoCo's contact counts (``contacts``, and ``self_contacts`` where the run records
    it), the clearance MuJoCo measured at every control step, and the exact distance between
    non-adjacent links at every measured pose.

    Args:
        result: The run.
        min_clearance: Smallest robot-obstacle clearance allowed [m].
        min_self_clearance: Smallest distance allowed between two non-adjacent links [m].

    Raises:
        AssertionError: Naming the time, the link and the obstacle (or the two links).
    """
    problems = [p for p in (_contacts(result, "contacts", "first_contact", "robot-obstacle contacts"),
                            _obstacle_clearance(result, min_clearance),
                            _contacts(result, "self_contacts", "first_self_contact", "self-contacts",
                                      "non-adjacent links, "),
                            _self_clearance(result, min_self_clearance)) if p]
    if problems:
        raise AssertionError(f"{_name(result)}: not contact-free: " + "; ".join(problems))


def assert_reaches_goal(result, tolerance: float | None = None) -> None:
    """Assert that the end effector ended within ``tolerance`` of the goal (:func:`~tenseg_sim.config.settings.within`).

    Args:
        result: The run.
        tolerance: Allowed final distance [m]; ``None``: the preset's ``loop.goal_tolerance``.

    Raises:
        AssertionError: Saying how far it ended, its closest approach, and why the run stopped.
    """
    tol = result.controller.loop.goal_tolerance if tolerance is None else tolerance
    error = float(result.metrics["final_error"])
    if within(error, tol):
        return
    tr = result.trajectory.arrays()
    dist = np.linalg.norm(tr["ee"] - np.asarray(result.scenario.goal), axis=1)
    i = int(np.argmin(dist))
    raise AssertionError(f"{_name(result)}: the end effector ended {1e3 * error:.1f} mm from the goal "
                         f"{list(result.scenario.goal)} at t = {tr['t'][-1]:.3f} s (tolerance {1e3 * tol:.1f} mm; "
                         f"closest {1e3 * dist[i]:.1f} mm at t = {tr['t'][i]:.3f} s): {result.metrics['reason']}")


def assert_no_snap_through(result) -> None:
    """Assert that no hinge went past the tension limit (where it snaps through).

    Beyond ``segment.tension_limit(a, b)`` no pair of spring tensions can hold a hinge; the
    check covers every measured pose, and the run's ``snap_throughs`` count where it records one.

    Raises:
        AssertionError: Naming the hinge, the two links it joins, the time and the angle.
    """
    r, tr, m = result.scenario.robot, result.trajectory.arrays(), result.metrics
    limit = segment.tension_limit(r.a, r.b)
    over = np.abs(tr["q"]) > limit
    problems = []
    if over.any():
        i, k = (int(v) for v in np.argwhere(over)[0])
        problems.append(f"hinge_{k + 1} (between link_{k} and link_{k + 1}) snapped through at t = {tr['t'][i]:.3f} s: "
                        f"q = {tr['q'][i, k]:.4f} rad, beyond the tension limit +-{limit:.4f} rad")
    if m.get("snap_throughs"):
        first = m.get("first_snap_through")
        problems.append(f"the run counted {m['snap_throughs']} snap-throughs" + (f" (first: {first})" if first else ""))
    if problems:
        raise AssertionError(f"{_name(result)}: " + "; ".join(problems))


def _name(result) -> str:
    return f"{result.scenario.name} / {result.metrics.get('controller', result.controller.name)}"


__all__ = ["assert_contact_free", "assert_reaches_goal", "assert_no_snap_through"]
