"""Scripted oracle solvers, one per task, on mplib motion planning."""

from roboreel.oracles import pick_cube  # noqa: F401  (registers its solver)
from roboreel.oracles.base import SOLVERS, OracleFailure, run_solver
from roboreel.oracles.planner import PandaPlanner

__all__ = ["SOLVERS", "OracleFailure", "PandaPlanner", "run_solver"]
