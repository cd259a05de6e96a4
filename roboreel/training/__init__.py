"""Training learned baselines: the data they learn from, the loop, checkpoints and loggers.

    python train.py policy=vid2robot_cpu suite=ND train.tasks=[pick_cube]

`roboreel.training.loop.train` is the entry; `roboreel.training.data.TrainingSet` the
suite's training set; `roboreel.training.checkpoint` the atomic, resumable checkpoints.
"""

from roboreel.training.checkpoint import CheckpointError
from roboreel.training.data import LeakageError, TrainingDataError

__all__ = ["CheckpointError", "LeakageError", "TrainingDataError"]
