"""Redundancy resolution: the step QP of paper Section 4 as tasks and limits, and its solvers.

>>> from tenseg_sim.redundancy import Step, StepState, make_solver
>>> qp = Step().build(StepState.evaluate(q, robot, centers, radii, dp))   # the paper's step
>>> make_solver("daqp").solve(qp)                                       # or "paper", "osqp", "pinv"

A new solver is a subclass of :class:`Solver` registered with :func:`register_solver`; presets
then select it by name.

Documentation: *The step QP* (``docs/step-qp.md``).
"""

from tenseg_sim.errors import UnknownNameError
from tenseg_sim.redundancy.assembly import Step as Step
from tenseg_sim.redundancy.base import SAFETY_TOL as SAFETY_TOL
from tenseg_sim.redundancy.base import Infeasible as Infeasible
from tenseg_sim.redundancy.base import Solver as Solver
from tenseg_sim.redundancy.base import StepResult as StepResult
from tenseg_sim.redundancy.base import Unsupported as Unsupported
from tenseg_sim.redundancy.daqp_solver import DaqpSolver as DaqpSolver
from tenseg_sim.redundancy.osqp_solver import OsqpSolver as OsqpSolver
from tenseg_sim.redundancy.paper import PaperSolver as PaperSolver
from tenseg_sim.redundancy.pinv import PinvSolver as PinvSolver
from tenseg_sim.redundancy.qp import QP as QP
from tenseg_sim.redundancy.qp import kkt_residuals as kkt_residuals
from tenseg_sim.redundancy.qp import max_violation as max_violation
from tenseg_sim.redundancy.state import StepState as StepState

#: Registered solvers by name; presets choose from these.
SOLVERS: dict[str, type[Solver]] = {}


def register_solver(cls: type[Solver]) -> type[Solver]:
    """Register a solver class under its ``name`` (usable as a decorator)."""
    SOLVERS[cls.name] = cls
    return cls


def make_solver(name: str) -> Solver:
    """A fresh solver by name.

    Raises:
        UnknownNameError: ``name`` is not one of :data:`SOLVERS`.
    """
    if name not in SOLVERS:
        raise UnknownNameError("solver", name, list(SOLVERS))
    return SOLVERS[name]()


for _cls in (PaperSolver, OsqpSolver, DaqpSolver, PinvSolver):
    register_solver(_cls)
