"""The spatial reference: its configuration and last increment, each step exact-checked, paced and governed.

The spatial counterpart of :class:`~tenseg_sim.control.reference.Reference` (``docs/closed-loop.md``,
*Long chains*). :meth:`SpatialReference.advance` solves the step QP with its exact check
(:meth:`~tenseg_sim.redundancy.spatial_step.SpatialStep.solve`), scales the step by the pace
(:func:`~tenseg_sim.control.adaptation.pace`: slower after every forced step), and bounds the
change of the increment from one step to the next by the acceleration governor
(:class:`~tenseg_sim.control.governor.Governor`: what the weakest hinge's springs can exert back).
Safety beats dynamics as in the planar reference: a governed step must pass the same exact
check, else its share is raised towards 1 (:data:`~tenseg_sim.control.reference.RELEASES`); where
none passes, the step is *forced*: of the checked step and the governed step shortened
(:data:`~tenseg_sim.control.reference.SHORTENINGS`, down to no step, which the check always
admits), the admissible one with the least torque demand.

Documentation: *The spatial manipulator* (``docs/spatial.md``, *The closed loop*).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.control.adaptation import pace
from tenseg_sim.control.governor import Governor
from tenseg_sim.control.reference import StepReport, within_authority
from tenseg_sim.errors import SolverError
from tenseg_sim.redundancy.base import Solver, StepResult
from tenseg_sim.redundancy.spatial_state import SpatialStepState
from tenseg_sim.redundancy.spatial_step import HALVINGS, SpatialStep


@dataclass(frozen=True)
class SpatialStepOutcome:
    """What one spatial reference step did.

    Attributes:
        status: The solver's status (``failed`` where no admissible step was found: none was taken).
        ee_error: ``|J_e dq - dp|`` of the step taken, or ``|dp|`` where none was [m].
        governed: The governor's share of the change of the increment (1 where it did not bind).
        forced: Whether the step taken changed the increment by more than the governor's bound.
    """

    status: str
    ee_error: float
    governed: float = 1.0
    forced: bool = False


class SpatialReference:
    """The reference configuration ``q``, its last increment ``dq`` and its pace (module docstring).

    Args:
        start: The first configuration [rad].
        solver: The redundancy solver (a ``safe`` one is checked exactly).
        governor: Bounds the change of the increment (``None``: off, and no pace either).
        obstacles: ``(starts, ends, radii)`` of the scene's capsules [m].
        a: Half base width [m].
        b: Triangle height [m].
    """

    def __init__(self, start: NDArray, solver: Solver, governor: Governor | None,
                 obstacles: tuple[NDArray, NDArray, NDArray], a: float, b: float) -> None:
        self.q = np.asarray(start, dtype=float).copy()
        self.dq = np.zeros_like(self.q)
        self.solver, self.governor, self.obstacles, self.a, self.b = solver, governor, obstacles, a, b
        self.pace = 1.0
        self.last: StepResult | None = None  # the last step solved and checked (its active rows: the diagnosis)

    def hold(self) -> None:
        """Take no step: the reference stands still at once."""
        self.dq = np.zeros_like(self.q)

    def brake(self, step: SpatialStep) -> SpatialStepOutcome:
        """One step of a stop: the increment cut towards 0 within the governor's bound, exactly checked.

        Held at once, a long chain whose body moves as a whole demands of its base hinges several
        times the torque their springs can exert (``long-002``, 46 modules: 4.2 N m at hinge 1, the
        odd hinges saturated, the base snapped through within 60 ms). The braking step
        ``(1 - s) dq`` keeps every gap as a solved step does (the exact check, the box of
        ``step``); where none passes, the admissible candidate with the least torque demand (at
        worst no step). Without a governor, or with a solver that is not ``safe`` (pinv), it holds at once.
        """
        if self.governor is None or not self.solver.safe or not self.dq.any():
            self.hold()
            return SpatialStepOutcome("held", 0.0)
        state = SpatialStepState.evaluate(self.q, self.a, self.b, *self.obstacles, np.zeros(3), self.q)
        dq, governed, forced = self._within_authority(step, state, step.build(state), np.zeros_like(self.dq))
        self._take(dq)
        return SpatialStepOutcome("held", 0.0, governed, forced)

    def advance(self, step: SpatialStep, dp: NDArray, q_target: NDArray | None) -> SpatialStepOutcome:
        """Solve, check, pace and govern one step towards ``dp`` [m] (or ``q_target`` [rad]), and take it."""
        state = SpatialStepState.evaluate(self.q, self.a, self.b, *self.obstacles, dp, q_target)
        try:
            if not self.solver.safe:  # pinv, the baseline without rows: as the planar reference, no check
                result = self.solver.solve(step.build(state))
                self._take(result.dq)
                return SpatialStepOutcome(result.status, result.ee_error)
            result = self.last = step.solve(self.solver, state)  # the exact check
        except SolverError:  # no admissible step: the reference stays where every gap is kept
            self.hold()
            return SpatialStepOutcome("failed", float(np.linalg.norm(dp)))
        dq = self._shortened(step, state, self.pace * result.dq)
        governed, forced = 1.0, False
        if self.governor is not None:
            dq, governed, forced = self._within_authority(step, state, result.problem, dq)
            self.pace = pace(self.pace, StepReport(dq, result.status, 0.0, 0, 1.0, result.problem, result.active,
                                                   governed, forced))
        self._take(dq)
        problem = result.problem
        error = float(np.linalg.norm(problem.A @ dq - problem.b)) if problem.b.size else 0.0
        return SpatialStepOutcome(result.status, error, governed, forced)

    def _take(self, dq: NDArray) -> None:
        self.dq = np.asarray(dq, dtype=float)
        self.q = self.q + self.dq

    @staticmethod
    def _admissible(step: SpatialStep, state: SpatialStepState, dq: NDArray) -> bool:
        return not step.deficits(state, dq)[0].size

    def _shortened(self, step: SpatialStep, state: SpatialStepState, dq: NDArray) -> NDArray:
        """``dq`` halved until it passes the exact check (the paced step of an admitted one: rarely needed)."""
        for halving in range(HALVINGS):
            if self._admissible(step, state, 0.5**halving * dq):
                return 0.5**halving * dq
        return np.zeros_like(dq)

    def _within_authority(self, step: SpatialStep, state: SpatialStepState, problem, dq: NDArray
                          ) -> tuple[NDArray, float, bool]:
        """``(step, share, forced)``: ``dq`` brought within the governor's bound where the exact check allows."""
        return within_authority(self.governor, self.q, self.dq, dq, problem.lb, problem.ub,
                                lambda candidate: self._admissible(step, state, candidate))
