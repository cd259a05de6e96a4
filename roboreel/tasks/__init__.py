"""RoboReel's tasks: one ManiSkill3 env per file, registered on import of this package.

Importing `roboreel.tasks` imports every task module in this folder, so a task is never
"not found" because of what a user happened to import, and adding a task is adding a
file (plus its `conf/task/<id>.yaml`).
"""

import importlib
import pkgutil

from roboreel.tasks.base import TASKS, RoboReelEnv, register_task
from roboreel.tasks.factory import make_env

_INFRASTRUCTURE = {"base", "cameras", "cube", "distractors", "factory", "proprio", "robot"}
for _mod in pkgutil.iter_modules(__path__):
    if _mod.name not in _INFRASTRUCTURE and not _mod.name.startswith("_"):
        importlib.import_module(f"{__name__}.{_mod.name}")

__all__ = ["TASKS", "RoboReelEnv", "register_task", "make_env"]
