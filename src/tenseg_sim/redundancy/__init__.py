"""Redundancy resolution: the QP of paper Section 4 and its solvers, chosen by name.

>>> from tenseg_sim.redundancy import build, make_solver
>>> solver = make_solver("daqp")   # or "paper", "osqp", "pinv"
"""

from tenseg_sim.errors import UnknownNameError
from tenseg_sim.redundancy.base import SAFETY_TOL as SAFETY_TOL
from tenseg_sim.redundancy.base import Solver as Solver
from tenseg_sim.redundancy.base import StepResult as StepResult
from tenseg_sim.redundancy.base import max_violation as max_violation
from tenseg_sim.redundancy.daqp_solver import DaqpSolver as DaqpSolver
from tenseg_sim.redundancy.osqp_solver import OsqpSolver as OsqpSolver
from tenseg_sim.redundancy.paper import PaperSolver as PaperSolver
from tenseg_sim.redundancy.pinv import PinvSolver as PinvSolver
from tenseg_sim.redundancy.problem import StepProblem as StepProblem
from tenseg_sim.redundancy.problem import build as build
from tenseg_sim.redundancy.problem import kkt_residuals as kkt_residuals
from tenseg_sim.redundancy.problem import point_gaps as point_gaps

SOLVERS: dict[str, type[Solver]] = {
    "paper": PaperSolver,
    "osqp": OsqpSolver,
    "daqp": DaqpSolver,
    "pinv": PinvSolver,
}


def make_solver(name: str) -> Solver:
    """A fresh solver by name.

    Raises:
        UnknownNameError: ``name`` is not one of :data:`SOLVERS`.
    """
    if name not in SOLVERS:
        raise UnknownNameError("solver", name, list(SOLVERS))
    return SOLVERS[name]()
