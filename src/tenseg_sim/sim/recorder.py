"""What a run records: the per-step :class:`Trajectory`, the counters, and ``metrics.json``.

:class:`Recorder` appends one :class:`Trajectory` row per control step and counts the steps
(solver statuses, corrected, shortened, governed, forced, saturated), the joint motion, the
largest tracking error and the time to the goal. :data:`METRICS` is the schema of
``metrics.json`` (:class:`Metric`: name, unit, meaning); :func:`document` builds the document
from it, every value a plain JSON value (:func:`plain`).

Documentation: *The closed loop* (``docs/closed-loop.md``).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.settings import LoopSettings
from tenseg_sim.control.reference import StepReport
from tenseg_sim.robot import nearest
from tenseg_sim.sim.plant import Plant


@dataclass
class Trajectory:
    """Per-control-step records (every field is a column group of ``trajectory.csv``).

    Attributes:
        t: Time [s].
        q: Joint angles in MuJoCo, shape (steps, n) [rad].
        qdot: Joint velocities in MuJoCo, shape (steps, n) [rad/s].
        q_measured: The angles the controller read (with the sensor faults), shape (steps, n) [rad].
        qdot_estimated: The velocities it used (MuJoCo's without faults, else estimated from the
            measured angles, :mod:`tenseg_sim.control.estimation`), shape (steps, n) [rad/s].
        ee: Measured end-effector position, shape (steps, 2) [m].
        q_ref: Reference (commanded) joint angles, shape (steps, n) [rad].
        u: Rest-length commands in force, ``u_1_left, u_1_right, ...`` [m].
        clearance: Minimum robot-obstacle signed distance measured by MuJoCo [m].
        self_clearance: Minimum distance between non-adjacent links measured by MuJoCo [m].
        ref_clearance: Exact clearance of the reference body [m].
        tracking_error: Largest distance of a body point from the reference body [m].
        status: Solver status of the reference step taken at that time ("" if none).
        ee_error: End-effector residual of that step [m].
        phase: ``loop`` while the closed loop runs (a row before each step, and the row where it
            ends), ``hold`` after it: holding the reference for ``hold_time`` (the spatial loop brakes
            first), the final state.
    """

    t: list[float] = field(default_factory=list)
    q: list[NDArray] = field(default_factory=list)
    qdot: list[NDArray] = field(default_factory=list)
    q_measured: list[NDArray] = field(default_factory=list)
    qdot_estimated: list[NDArray] = field(default_factory=list)
    ee: list[NDArray] = field(default_factory=list)
    q_ref: list[NDArray] = field(default_factory=list)
    u: list[NDArray] = field(default_factory=list)
    clearance: list[float] = field(default_factory=list)
    self_clearance: list[float] = field(default_factory=list)
    ref_clearance: list[float] = field(default_factory=list)
    tracking_error: list[float] = field(default_factory=list)
    status: list[str] = field(default_factory=list)
    ee_error: list[float] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)

    def arrays(self) -> dict[str, NDArray]:
        """The records as numpy arrays."""
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class Metric:
    """One entry of ``metrics.json``.

    Attributes:
        name: Its key.
        unit: Its unit ("" where none).
        doc: What it says.
    """

    name: str
    unit: str
    doc: str


#: The schema of ``metrics.json``, in the document's order.
METRICS: tuple[Metric, ...] = (
    Metric("success", "", "reached the goal, settled, with no contact and no snap-through"),
    Metric("reason", "", "why the run stopped"),
    Metric("contacts", "", "physics steps with a robot-obstacle contact"),
    Metric("first_contact", "", "the first robot-obstacle contact, or null"),
    Metric("self_contacts", "", "physics steps with a robot-robot contact"),
    Metric("first_self_contact", "", "the first robot-robot contact, or null"),
    Metric("min_clearance", "m", "smallest robot-obstacle distance MuJoCo measured (null without obstacles)"),
    Metric("min_self_clearance", "m", "smallest distance of non-adjacent links (null where none)"),
    Metric("min_reference_clearance", "m", "smallest clearance of the reference body (null without obstacles)"),
    Metric("snap_throughs", "", "physics steps with a hinge past the tension limit"),
    Metric("first_snap_through", "", "[time, hinge] of the first, or null"),
    Metric("time_to_goal", "s", "when the end effector first came within goal_tolerance, or null"),
    Metric("speed", "m/s", "end-effector path length to the goal over time_to_goal, or null"),
    Metric("final_error", "m", "end-effector distance from the goal at the end"),
    Metric("path_length", "m", "end-effector path length travelled"),
    Metric("planned_length", "m", "length of the planned end-effector path, or null"),
    Metric("planner", "", "the end-effector planner's method and fallback, or null"),
    Metric("joint_motion", "rad^2", "sum of the squared joint increments between control steps"),
    Metric("max_tracking_error", "m", "largest distance of a body point from the reference body"),
    Metric("max_ee_step_error", "m", "largest end-effector residual of a reference step"),
    Metric("step_status", "", "reference steps by solver status"),
    Metric("steps", "", "reference steps taken"),
    Metric("corrected_steps", "", "steps the exact check re-solved"),
    Metric("shortened_steps", "", "steps scaled below the paced solver's step"),
    Metric("governed_steps", "", "steps the governor limited"),
    Metric("forced_steps", "", "steps that changed the increment by more than the governor's bound"),
    Metric("saturated_steps", "", "control steps with a saturated rest-length command"),
    Metric("sim_time", "s", "simulated time, the final hold included"),
    Metric("wall_time", "s", "wall time to plan and run: plan, rollout, control, physics, record and other time"),
    Metric("plan_time", "s", "wall time of all planning: the end-effector path and every joint-space plan"),
    Metric("motion_plan_time", "s", "the joint-space planning's part of plan_time (plans and replans)"),
    Metric("rollout_time", "s", "wall time of the global strategy's rollout (0 without one)"),
    Metric("control_time", "s", "wall time of the controller: sensing, the gate, the reference steps, the tracker"),
    Metric("physics_time", "s", "wall time of the physics"),
    Metric("record_time", "s", "wall time of the per-step records (MuJoCo's clearances included)"),
    Metric("other_time", "s", "wall_time less the five times above: the loop's bookkeeping, set-up, the summary"),
    Metric("control_step_us", "us", "control wall time per control period of the loop (the hold excluded)"),
    Metric("strategy", "", "what the strategy did (drivers, rollout, plans)"),
    Metric("diagnosis", "", "why a stopped run's last step was blocked, or null"),
    Metric("faults", "", "the faults applied and what they did (the settings, each registered fault's entries, "
                         "what the controller was told), or null without faults"),
    Metric("controller", "", "the preset's name"),
    Metric("controller_preset", "", "the preset as run (adapted to the scenario)"),
    Metric("segments", "", "number of segments"),
    Metric("scenario", "", "the scenario's name"),
)


def plain(value: Any) -> Any:
    """``value`` as plain JSON values: numpy scalars and arrays, tuples become int, float, bool, list."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def document(values: Mapping[str, Any]) -> dict[str, Any]:
    """The ``metrics.json`` document: ``values`` in the order of :data:`METRICS`, plain (:func:`plain`).

    Raises:
        KeyError: ``values`` lacks a metric of the schema or has one it does not name.
    """
    names = [m.name for m in METRICS]
    if set(values) != set(names):
        raise KeyError(f"metrics not in the schema: {sorted(set(values) ^ set(names))}")
    return {name: plain(values[name]) for name in names}


class Recorder:
    """The records and counters of one run.

    Args:
        scenario: The task (the links, the obstacles, the goal).

    Attributes:
        traj: The per-step records.
        statuses: Reference steps by solver status.
        corrected, shortened, governed, forced: Steps of each kind (:class:`StepReport`).
        saturated: Control steps with a saturated command.
        joint_motion: Sum of the squared joint increments [rad^2].
        tracking: Largest true tracking error [m].
        time_to_goal: When the end effector first came within the goal tolerance [s], or ``None``.
        control_s: Wall time of the controller [s].
        control_steps: Control periods of the loop (the hold's excluded).
        loop_control_s: The part of ``control_s`` spent in them [s].
        record_s: Wall time of :meth:`record` [s].
    """

    def __init__(self, scenario: Scenario) -> None:
        self.sc = scenario
        self.traj = Trajectory()
        self.statuses: dict[str, int] = {}
        self.corrected = self.shortened = self.governed = self.forced = self.saturated = 0
        self.joint_motion = self.tracking = self.control_s = self.loop_control_s = self.record_s = 0.0
        self.control_steps = 0
        self.time_to_goal: float | None = None

    def record(self, plant: Plant, q_ref: NDArray, q: NDArray, v: NDArray, seen: tuple[NDArray, NDArray],
               ee: NDArray, error: float, status: str = "", ee_error: float = 0.0, phase: str = "loop") -> None:
        """Append one row of the records.

        Args:
            plant: The simulated robot (time, commands in force, MuJoCo's clearances).
            q_ref: The reference's joint angles [rad].
            q: MuJoCo's joint angles [rad].
            v: MuJoCo's joint velocities [rad/s].
            seen: The angles and velocities the controller used [rad, rad/s].
            ee: The end effector [m].
            error: The tracking error [m].
            status: The step's solver status ("" if none).
            ee_error: The step's end-effector residual [m].
            phase: ``loop`` or ``hold`` (:class:`Trajectory`).
        """
        t0 = time.perf_counter()
        tr, r = self.traj, self.sc.robot
        if tr.q:
            self.joint_motion += float(np.sum((q - tr.q[-1]) ** 2))
        tr.t.append(plant.time)
        tr.q.append(q)
        tr.qdot.append(v)
        tr.q_measured.append(seen[0])
        tr.qdot_estimated.append(seen[1])
        tr.ee.append(ee)
        tr.q_ref.append(q_ref.copy())
        tr.u.append(plant.d.ctrl.copy())
        clearance, self_clearance = plant.clearances(r.a, r.b)
        tr.clearance.append(clearance)
        tr.self_clearance.append(self_clearance)
        tr.ref_clearance.append(nearest.least_clearance(q_ref, r.a, r.b, self.sc.centers, self.sc.radii))
        tr.tracking_error.append(error)
        tr.status.append(status)
        tr.ee_error.append(ee_error)
        tr.phase.append(phase)
        self.record_s += time.perf_counter() - t0

    def observed(self, t: float, true_error: float, true_dist: float, loop: LoopSettings) -> None:
        """Note the true tracking error [m] and distance to the goal [m] at ``t`` [s] (``loop.within_goal``)."""
        self.tracking = max(self.tracking, true_error)
        if self.time_to_goal is None and loop.within_goal(true_dist):
            self.time_to_goal = t

    def count(self, report: StepReport) -> None:
        """Count a reference step."""
        self.statuses[report.status] = self.statuses.get(report.status, 0) + 1
        self.corrected += int(report.corrections > 0)
        self.shortened += int(report.scale < 1.0)
        self.governed += int(report.governed < 1.0)
        self.forced += int(report.forced)

    @property
    def steps(self) -> int:
        """Reference steps taken."""
        return int(sum(self.statuses.values()))

    def motion(self, plant: Plant) -> dict[str, Any]:
        """The metrics of what the body did: contacts, clearances, snap-throughs, travel, the counters."""
        tr = self.traj.arrays()
        return {
            **body_metrics(tr, plant, self.time_to_goal, self.sc.goal),
            "joint_motion": self.joint_motion, "max_tracking_error": self.tracking,
            "max_ee_step_error": float(np.max(tr["ee_error"])),
            "step_status": self.statuses, "steps": self.steps,
            "corrected_steps": self.corrected, "shortened_steps": self.shortened,
            "governed_steps": self.governed, "forced_steps": self.forced, "saturated_steps": self.saturated,
            "sim_time": plant.time, "control_time": self.control_s, "physics_time": plant.physics_s,
            "record_time": self.record_s, "control_step_us": 1e6 * self.loop_control_s / max(1, self.control_steps),
        }


def body_metrics(tr: dict[str, NDArray], plant: Plant, time_to_goal: float | None, goal: Any) -> dict[str, Any]:
    """The metrics both kinds of run share: contacts, clearances, snap-throughs, arrival, speed, travel.

    Args:
        tr: The trajectory's columns (``t``, ``ee``, ``clearance``, ``self_clearance``, ``ref_clearance``).
        plant: The plant: its monitor's contact counts and its snap-through counts.
        time_to_goal: When the end effector first came within the goal tolerance [s], or ``None``.
        goal: The goal [m].
    """
    mon = plant.monitor
    travelled = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(tr["ee"], axis=0), axis=1))))
    arrived = None if time_to_goal is None else int(np.searchsorted(tr["t"], time_to_goal))
    return {
        "contacts": mon.contacts, "first_contact": mon.first_contact,
        "self_contacts": mon.self_contacts, "first_self_contact": mon.first_self_contact,
        "min_clearance": float(np.min(tr["clearance"])) if mon.has_obstacles else None,
        "min_self_clearance": float(np.min(tr["self_clearance"])) if np.isfinite(tr["self_clearance"]).any() else None,
        "min_reference_clearance": float(np.min(tr["ref_clearance"])) if mon.has_obstacles else None,
        "snap_throughs": plant.snaps, "first_snap_through": plant.first_snap, "time_to_goal": time_to_goal,
        "speed": None if arrived is None else float(travelled[arrived] / max(time_to_goal, 1e-9)),
        "final_error": float(np.linalg.norm(tr["ee"][-1] - np.asarray(goal))),
        "path_length": float(travelled[-1]),
    }
