"""Scripted oracle solvers, one per task (a module named after it), on mplib planning.

Every solver module in this folder is imported here, so `SOLVERS` always lists them all.
"""

import importlib
import pkgutil

from roboreel.oracles.base import SOLVERS, OracleFailure, run_solver, solver_revision
from roboreel.oracles.planner import PandaPlanner

_INFRASTRUCTURE = {"articulated", "base", "grasps", "planner", "sequential", "templates"}  # shared helpers
for _mod in pkgutil.iter_modules(__path__):
    if _mod.name not in _INFRASTRUCTURE and not _mod.name.startswith("_"):
        importlib.import_module(f"{__name__}.{_mod.name}")

__all__ = ["SOLVERS", "OracleFailure", "PandaPlanner", "run_solver", "solver_revision"]
