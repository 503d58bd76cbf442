"""The kinematic reference: the paper's method, stepped at the reference pose and checked exactly.

:class:`Reference` solves the step QP of Section 4 at a configuration of its own, ``q_ref``, which
the tracker (:mod:`tenseg_sim.control.tracking`) makes the body follow: the rows constrain the
configuration they are written for, not a command to a body that lags it. Each step is scaled so
that no body point moves more than ``point_step``, then checked with exact distances at
``q_ref + dq``: every linearised limit's exact gap (:meth:`~tenseg_sim.redundancy.limits.Limit.gaps`)
and every link's clearance (:func:`tenseg_sim.robot.body.obstacle_gaps`) must stay at or above its
floor. A short row is tightened and the step solved again (at most :data:`CORRECTIONS` times), else
the step is halved or not taken. With a :class:`~tenseg_sim.control.governor.Governor` the step's
change is bounded too, or the step is forced. :class:`StepReport` says what a step did.

The safety argument in full: the documentation's *The closed loop* page (``docs/closed-loop.md``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.control.governor import Governor
from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy import QP, Solver, Step, StepState
from tenseg_sim.robot import body

#: Re-solves with tightened rows before the step is shortened instead.
CORRECTIONS = 4
#: Halvings of the step length tried before the step is dropped.
HALVINGS = 10
#: Governed shares tried between the governor's and the solver's step (each halving the distance to 1).
RELEASES = 4
#: Fractions of the governed step tried when no share passes the checks (0: no step, always admissible).
SHORTENINGS = (0.5, 0.25, 0.0)


@dataclass(frozen=True)
class StepReport:
    """What one reference step did.

    Attributes:
        dq: The increment taken, shape (n,) [rad].
        status: The solver's status of the first solve (see :class:`~tenseg_sim.redundancy.StepResult`).
        ee_error: ``|J_e dq - dp|`` of the increment taken [m].
        corrections: Re-solves with tightened rows the exact check needed.
        scale: Fraction of the paced solver's step taken (1 unless scaled to ``point_step`` or shortened).
        problem: The QP of the first solve.
        active: Slots of its active rows.
        governed: The governor's share of the change of the increment (1 without a governor or
            where it does not bind).
        forced: Whether the step taken changed the increment by more than the governor's bound
            (no gentler step passed the checks).
    """

    dq: NDArray
    status: str
    ee_error: float
    corrections: int
    scale: float
    problem: QP
    active: NDArray
    governed: float = 1.0
    forced: bool = False


@dataclass(frozen=True)
class _Logged:
    """One logged step: everything it depends on, and everything it changed (:class:`StepLog`)."""

    inputs: tuple
    dq: NDArray
    q: NDArray  # the new pose (its state is evaluated again where needed: the Jacobians would cost n^2 floats a step)
    ee: NDArray  # its end effector, as its state has it
    report: StepReport
    warm: Any
    link_clearances: NDArray | None  # its links' least clearances, where the step's check computed them


class StepLog:
    """The steps one reference took, for another reference of the same scene to take again without solving.

    A step is a deterministic function of its inputs: the reference's pose and last increment, the
    displacement, joint target and pace asked, the step's tasks and limits, and the solver's warm-start
    state (:meth:`~tenseg_sim.redundancy.Solver.warm_state`). Where a reference's next step has inputs
    equal, bit for bit, to the next logged one, its outcome is the logged one, exact check and
    governor included; from the first step that differs on, every step is solved. The global
    strategy's rollout logs its steps, and the run whose reference retraces them takes them from the log
    (:func:`tenseg_sim.motion.strategy.rollout`). The logged reports keep no QP (memory); a
    reference recomputes the QP of the last step it replayed on demand (:meth:`Reference.last_problem`).
    """

    def __init__(self) -> None:
        self.steps: list[_Logged] = []
        self.taken = 0  # steps a follower has taken from the log

    def next(self, inputs: tuple) -> _Logged | None:
        """The next logged step if its inputs are ``inputs``, else ``None`` (and the log is done)."""
        if self.taken < len(self.steps) and _same(self.steps[self.taken].inputs, inputs):
            self.taken += 1
            return self.steps[self.taken - 1]
        self.taken = len(self.steps) + 1  # the references parted: the log serves no longer
        return None


def _same(a: tuple, b: tuple) -> bool:
    """Whether two steps' inputs are equal (the step compared by value where not the same object)."""
    return a[:-1] == b[:-1] and (a[-1] is b[-1] or a[-1] == b[-1])


class Reference:
    """The reference configuration and its last increment, advanced one QP step at a time.

    Args:
        scenario: Robot, start pose (the first reference) and obstacles.
        step: The tasks and limits of the step.
        solver: The redundancy solver.
        governor: Bounds the change of the increment from step to step (default none).
    """

    def __init__(self, scenario: Scenario, step: Step, solver: Solver, governor: Governor | None = None) -> None:
        self.scenario, self.step, self.solver, self.governor = scenario, step, solver, governor
        self.dq = np.zeros(scenario.robot.segments)
        self._memo: dict[bytes, dict] = {}  # exact values by pose and kind (:meth:`_once`)
        self.log: StepLog | None = None  # where its steps are logged (:meth:`record`)
        self.replay: StepLog | None = None  # the steps it takes again while it retraces them
        self._replayed: tuple | None = None  # the inputs of the last step taken from the log
        self._current: StepState | None = None  # evaluated on demand after a replayed step (:attr:`current`)
        self._q = self._ee = np.empty(0)
        self.current = self.state(np.asarray(scenario.start, dtype=float).copy())
        self._checked = [(k, limit) for k, limit in enumerate(step.limits)
                         if solver.safe and limit.gaps(self.current) is not None]
        self._stop_rows = any(limit.name == "authority" for limit in step.limits)

    @property
    def current(self) -> StepState:
        """The reference's :class:`~tenseg_sim.redundancy.StepState` (evaluated on first use after a replayed step)."""
        if self._current is None:
            self._current = self.state(self._q)
        return self._current

    @current.setter
    def current(self, state: StepState) -> None:
        self._current, self._q, self._ee = state, state.q, state.ee

    @property
    def q(self) -> NDArray:
        """The reference configuration [rad]."""
        return self._q

    @property
    def ee(self) -> NDArray:
        """The reference's end effector [m] (its state's, without evaluating it)."""
        return self._ee

    def _once(self, kind: tuple, q: NDArray, make: Callable[[NDArray], Any]) -> Any:
        """``make(q)``, computed once per pose ``q`` and ``kind`` (the values are pure functions of both).

        A step's exact check evaluates the pose it admits again in :meth:`_admissible`, and the next
        step's floors and the tracking gate evaluate it once more: each is computed once. Only the
        values at the reference outlive a step (:meth:`advance`). Callers must not modify them.
        """
        entry = self._memo.setdefault(q.tobytes(), {})
        if kind not in entry:
            entry[kind] = make(q)
        return entry[kind]

    def state(self, q: NDArray) -> StepState:
        """The :class:`~tenseg_sim.redundancy.StepState` of ``q`` in this scene (no targets)."""
        sc = self.scenario
        return self._once(("state",), q, lambda x: StepState.evaluate(x, sc.robot, sc.centers, sc.radii))

    def gaps(self, q: NDArray) -> list[NDArray]:
        """Exact values of the checked limits at ``q``, by key (one array per limit) [m]."""
        return self._once(("gaps",), q, lambda x: [limit.gaps(self.state(x)) for _, limit in self._checked])

    def link_clearances(self, q: NDArray) -> NDArray:
        """Each link's least clearance to the obstacles at ``q``, shape (n + 1,) [m]: :meth:`clearances` by row.

        Computed at most once per pose; a replayed step brings the value its logged check computed.
        """
        return self._once(("link_clearances",), q, lambda x: self.clearances(x).min(axis=1, initial=np.inf))

    def clearances(self, q: NDArray) -> NDArray:
        """Exact clearance of every link to every obstacle at ``q``, shape (n + 1, m) [m].

        Pairs farther than twice the margin get a lower bound of their clearance instead (all the
        body floors need of them, which are at most the margin).
        """
        r, sc, kind = self.scenario.robot, self.scenario, self._clearances_kind
        return self._once(kind, np.ascontiguousarray(q, dtype=float),
                          lambda x: body.obstacle_gaps(x, r.a, r.b, sc.centers, sc.radii, kind[1]))

    @property
    def _clearances_kind(self) -> tuple[str, float]:
        """The memo's key of :meth:`clearances`: its name and its cap, twice the margin [m]."""
        return "clearances", 2.0 * self.step.margin

    def advance(self, dp: NDArray, q_target: NDArray | None = None, pace: float = 1.0) -> StepReport:
        """Solve, check and take one step towards the end-effector displacement ``dp`` [m].

        Args:
            dp: Desired end-effector displacement [m].
            q_target: Joint target of a joint-space task [rad], if the step has one.
            pace: Fraction of the solver's step taken, in (0, 1]: the whole step slowed, push-outs
                and self-motion included, not only ``dp`` (given at full speed).

        Raises:
            SolverError: The solver found no admissible step.
        """
        dp = np.asarray(dp, dtype=float)
        inputs = self._inputs(dp, q_target, pace) if self.log is not None or self.replay is not None else None
        logged = None if self.replay is None else self.replay.next(inputs)
        if logged is not None:
            self.dq, self._current, self._q, self._ee = logged.dq, None, logged.q, logged.ee
            self._memo = {} if logged.link_clearances is None else {
                logged.q.tobytes(): {("link_clearances",): logged.link_clearances}}
            self.solver.restore_warm_state(logged.warm)
            self._replayed = inputs
            return logged.report
        report = self._advance(dp, q_target, pace)
        self._replayed = None  # after the solve: where it raises, the last step taken is still the logged one
        if self.log is not None:
            known = self._memo[self.q.tobytes()]  # what the step's check computed at the new pose
            links = self.link_clearances(self.q) if self._clearances_kind in known else None
            self.log.steps.append(_Logged(inputs, self.dq, self.q, self.ee, replace(report, problem=None),
                                          self.solver.warm_state(), links))
        return report

    def _inputs(self, dp: NDArray, q_target: NDArray | None, pace: float) -> tuple:
        """Everything a step depends on (:class:`StepLog`); the step last."""
        target = None if q_target is None else np.asarray(q_target, dtype=float).tobytes()
        warm = self.solver.warm_state()
        return (self.q.tobytes(), self.dq.tobytes(), dp.tobytes(), target, float(pace),
                None if warm is None else warm.tobytes(), self.step)

    def last_problem(self, report: StepReport) -> QP:
        """The QP of ``report``, the last step taken; solved again where it was taken from a log."""
        if report.problem is not None:
            return report.problem
        q, dq, dp, target, pace, warm, step = self._replayed
        again = Reference(self.scenario, step, type(self.solver)(), self.governor)
        again.current, again.dq = again.state(np.frombuffer(q)), np.frombuffer(dq)
        again.solver.restore_warm_state(np.frombuffer(warm, dtype=np.bool_))
        return again._advance(np.frombuffer(dp), None if target is None else np.frombuffer(target), pace).problem

    def _advance(self, dp: NDArray, q_target: NDArray | None, pace: float) -> StepReport:
        """:meth:`advance`, solved."""
        state = self.current._replace(dp=dp, q_target=q_target)
        first = self.solver.solve(self.step.build(state))
        problem = first.problem
        dq, corrections = self._governed(pace * first.dq), 0
        checked = bool(self._checked or (self.solver.safe and self.scenario.obstacles))
        floors = self._floors() if checked else None
        if checked:
            dq, corrections = self._exact(state, problem, dq, floors, pace)
        scale = float(np.linalg.norm(dq) / (pace * np.linalg.norm(first.dq))) if first.dq.any() else 1.0
        governed, forced = 1.0, False
        if self.governor is not None:
            dq, governed, forced = self._within_authority(problem, dq, floors)
        self.dq = dq
        self.current = self.state(self.q + dq)
        key = self.q.tobytes()
        self._memo = {key: self._memo[key]}  # only the values at the reference serve again
        ee_error = float(np.linalg.norm(problem.A @ dq - problem.b)) if problem.b.size else 0.0
        return StepReport(dq, first.status, ee_error, corrections, scale, problem, first.active, governed, forced)

    def hold(self) -> None:
        """Take no step (the reference stands still, at once: the tracking gate's stop needs it)."""
        self.dq = np.zeros_like(self.q)

    def _within_authority(self, problem: QP, dq: NDArray, floors: tuple | None) -> tuple[NDArray, float, bool]:
        """:func:`within_authority` of ``dq`` under the exact floors (none: every step is admissible).

        With the authority limit's stop rows in the step, a forced step must also be one the
        softest declared springs can answer (:meth:`~tenseg_sim.control.governor.Governor.stoppable`).
        """
        governor, q = self.governor, self.q
        stoppable = (lambda change: governor.stoppable(q, change)) if self._stop_rows else None
        return within_authority(governor, q, self.dq, dq, problem.lb, problem.ub,
                                lambda step: floors is None or self._admissible(*floors, step), stoppable)

    def _governed(self, dq: NDArray) -> NDArray:
        """``dq`` scaled down until no body point moves by more than ``point_step``."""
        r, limit = self.scenario.robot, self.step.point_step
        for _ in range(3):  # the displacement is nearly linear in the scale: one or two passes
            moved = float(body.displacements(self.q, self.q + dq, r.a, r.b).max())
            if moved <= limit:
                break
            dq = dq * (0.999 * limit / moved)
        return dq

    def _admissible(self, floors: list[NDArray], body_floors: NDArray, dq: NDArray) -> bool:
        q = self.q + dq
        return (all((g >= f).all() for g, f in zip(self.gaps(q), floors, strict=True))
                and bool((self.clearances(q) >= body_floors).all()))

    def _floors(self) -> tuple[list[NDArray], NDArray]:
        """The floors of the exact check at the reference: of the checked limits' gaps, and of the body's clearances."""
        return [np.minimum(g, 0.0) for g in self.gaps(self.q)], np.minimum(self.clearances(self.q), self.step.margin)

    def _exact(self, state: StepState, problem: QP, dq: NDArray, floors: tuple[list[NDArray], NDArray],
               pace: float) -> tuple[NDArray, int]:
        """The step corrected until every exact distance is at or above its floor (see the module docstring)."""
        floors, body_floors = floors
        corrections = 0
        while corrections < CORRECTIONS:
            deficits = [f - g for f, g in zip(floors, self.gaps(self.q + dq), strict=True)]
            if all(d.max(initial=0.0) <= 0.0 for d in deficits):
                break
            wanted = np.concatenate([problem.offsets[k] + np.flatnonzero(d > 0.0)
                                     for (k, _), d in zip(self._checked, deficits, strict=True)])
            amount = np.concatenate([d[d > 0.0] for d in deficits])
            if not np.isin(wanted, problem.slots).all():  # a row left out by activation: keep every row
                full = self.step.build(state, activation=False)
                problem = full.with_h(_carried(problem, full))
            h = problem.h.copy()
            h[np.searchsorted(problem.slots, wanted)] += 1.5 * amount + 1e-12
            problem = problem.with_h(h)
            corrections += 1
            try:
                dq = self._governed(pace * self.solver.solve(problem).dq)
            except SolverError:
                break
        for halving in range(HALVINGS + 1):
            if self._admissible(floors, body_floors, 0.5**halving * dq):
                return 0.5**halving * dq, corrections
        return np.zeros_like(dq), corrections


def _carried(active: QP, full: QP) -> NDArray:
    """Right-hand sides of ``full`` with the tightening already applied to the rows of ``active``."""
    h = full.h.copy()
    h[np.searchsorted(full.slots, active.slots)] = active.h
    return h


def within_authority(governor: Governor, q: NDArray, dq_prev: NDArray, dq: NDArray, lb: NDArray, ub: NDArray,
                     admissible: Callable[[NDArray], bool], stoppable: Callable[[NDArray], bool] | None = None
                     ) -> tuple[NDArray, float, bool]:
    """``(step, share, forced)``: the step ``dq`` brought within the governor's bound where ``admissible`` allows.

    The change of the increment from ``dq_prev`` is cut to the governor's share; a cut step the exact
    check refuses has its share raised towards 1 (:data:`RELEASES` times), then the governed step is
    shortened (:data:`SHORTENINGS`); of the admissible candidates and ``dq`` itself, the one that
    exceeds the bound least is taken. ``share`` is the governor's; ``forced`` says that the step
    taken exceeds it. Both references, planar and spatial, use it.

    With ``stoppable`` (the planar reference, under the authority limit's stop rows) a step beyond
    the bound is taken only where its change is one the springs can answer; of the candidates
    shortened to no step, no step (a stop at once, which the stop rows cover) always remains. The
    governor's bound is tighter than ``stoppable``'s (:meth:`~tenseg_sim.control.governor.Governor.stoppable`),
    so a run without forced steps is the same with it or without it.

    Args:
        governor: The acceleration governor.
        q: The reference pose [rad].
        dq_prev: The last increment [rad].
        dq: The step the solver proposes [rad].
        lb: Lower bounds of the step [rad].
        ub: Upper bounds of the step [rad].
        admissible: Whether a step passes the exact check.
        stoppable: Whether a change of the increment ``[rad]`` asks no hinge for more than its
            springs can give (default: every change).
    """
    change = dq - dq_prev
    bound = governor.share(q, change)
    if bound >= 1.0:
        return dq, 1.0, False
    share, answered = bound, (lambda step: True) if stoppable is None else (lambda step: stoppable(step - dq_prev))
    for _ in range(RELEASES + 1):
        step = np.clip(dq_prev + share * change, lb, ub)
        if admissible(step) and (share == bound or answered(step)):
            return step, bound, share > bound
        share = 0.5 * (1.0 + share)
    governed = np.clip(dq_prev + bound * change, lb, ub)
    shortened = [np.clip(f * governed, lb, ub) for f in SHORTENINGS]  # the last: no step
    candidates = [c for c in (dq, *shortened[:-1]) if answered(c) and (c is dq or admissible(c))]
    candidates += [c for c in shortened[-1:] if admissible(c)]
    if not candidates:  # dq passed the exact check: where nothing else is left, it is taken as before
        candidates = [dq]
    excess = governor.excess(q, np.array(candidates) - dq_prev)
    best = int(np.argmin(excess))
    return candidates[best], bound, bool(excess[best] > 1.0)
