"""Time integrators of the coupled pantograph-catenary system, chosen by name."""

from .base import SimulationError, Solver, State
from .registry import SOLVERS, make_solver

__all__ = ["SOLVERS", "SimulationError", "Solver", "State", "make_solver"]
