"""RoboReel's tasks: one ManiSkill3 env per file, registered on import of this package.

Importing `roboreel.tasks` registers every task (with ManiSkill and in `TASKS`), so a
task is never "not found" because of what a user happened to import.
"""

from roboreel.tasks import pick_cube  # noqa: F401
from roboreel.tasks.base import TASKS, RoboReelEnv, register_task
from roboreel.tasks.factory import make_env

__all__ = ["TASKS", "RoboReelEnv", "register_task", "make_env"]
