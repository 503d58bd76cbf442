"""Baseline: the pseudo-inverse of eq. (11), no rows. It collides.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from __future__ import annotations

import numpy as np

from tenseg_sim.redundancy.base import Solver, require_minimum_motion
from tenseg_sim.redundancy.qp import QP


class PinvSolver(Solver):
    """``dq = J_e^T (J_e J_e^T)^-1 dp`` (eq. 11), scaled down uniformly into the box; the rows are ignored."""

    name = "pinv"
    safe = False

    def check(self, problem: QP) -> None:
        """Only the paper's objective."""
        require_minimum_motion(self, problem)

    def _solve(self, p: QP) -> tuple[np.ndarray, str, int, str]:
        dq = np.linalg.lstsq(p.A, p.b, rcond=None)[0] if p.b.size else np.zeros(p.n)  # minimum norm if singular
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(dq > 0, p.ub / dq, np.where(dq < 0, p.lb / dq, np.inf))
        dq = dq * min(1.0, float(np.min(ratio, initial=np.inf)))
        return dq, "unsafe", 1, "no safety rows"
