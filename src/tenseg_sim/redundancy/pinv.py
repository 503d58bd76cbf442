"""Baseline: the pseudo-inverse of eq. (11), no obstacle rows. It collides."""

from __future__ import annotations

import numpy as np

from tenseg_sim.redundancy.base import Solver, StepResult, ee_error
from tenseg_sim.redundancy.problem import StepProblem


class PinvSolver(Solver):
    """``dq = J_e^+ dp``, scaled down uniformly to respect the step bound and joint limits."""

    name = "pinv"
    safe = False

    def _solve(self, p: StepProblem) -> StepResult:
        dq = np.linalg.pinv(p.ee_jacobian) @ p.dp
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(dq > 0, p.ub / dq, np.where(dq < 0, p.lb / dq, np.inf))
        dq = dq * min(1.0, float(np.min(ratio, initial=np.inf)))
        return StepResult(dq, "unsafe", ee_error(p, dq), np.empty(0, dtype=np.int64), 1, self.name)
