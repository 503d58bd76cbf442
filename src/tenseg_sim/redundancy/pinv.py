"""Baseline: the pseudo-inverse of eq. (11), no obstacle rows. It collides."""

from __future__ import annotations

import numpy as np

from tenseg_sim.redundancy.base import Solver
from tenseg_sim.redundancy.problem import StepProblem


class PinvSolver(Solver):
    """``dq = J_e^T (J_e J_e^T)^-1 dp`` (eq. 11), scaled down uniformly to respect the step bound and limits."""

    name = "pinv"
    safe = False

    def _solve(self, p: StepProblem) -> tuple[np.ndarray, str, int, str]:
        dq = np.linalg.lstsq(p.ee_jacobian, p.dp, rcond=None)[0]  # eq. (11); minimum norm at singular poses
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(dq > 0, p.ub / dq, np.where(dq < 0, p.lb / dq, np.inf))
        dq = dq * min(1.0, float(np.min(ratio, initial=np.inf)))
        return dq, "unsafe", 1, "no safety rows"
