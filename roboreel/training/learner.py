"""The learner contract: what a baseline brings to the one training loop (`roboreel.training.loop`).

A learner knows its model and its losses; the loop owns the training set, seeding, the optimiser
step, EMA, logging and checkpoints. Every learner (`policy.learner`, built with `_target_`)
satisfies `Learner`; tests/test_contracts.py checks each trainable policy's.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
import torch


@runtime_checkable
class Learner(Protocol):
    """Besides these, a learner may have:

    * ``depth_cameras``: the cameras whose depth `TrainingSet.load` decodes too;
    * ``ema_power`` (None, or the power of LeRobot's EMA warm-up) or ``ema_decay`` (a constant, openpi's);
    * ``load_data(suite, tasks, data_root, demo_ids)``: a training set of its own (with ``stats``,
      ``signature``, ``fingerprint``, ``summary()``), and ``per_task = True``: one model per task.
    """

    cameras: tuple[str, ...]        # the robot cameras `TrainingSet.load` decodes
    image_size: tuple[int, int]     # (h, w) they are decoded at
    prompt_camera: str              # the camera of the prompt videos

    def build_model(self, stats: dict, tasks: list[str]) -> torch.nn.Module:
        """The model, from the training set's statistics (it loads ``policy.pretrained`` itself)."""

    def batch(self, data: Any, rng: np.random.Generator, batch_size: int) -> dict:
        """One batch of numpy arrays; `rng` is its only randomness."""

    def loss(self, model: torch.nn.Module, batch: dict) -> tuple[torch.Tensor, dict]:
        """(the scalar loss, {name: float} to log)."""

    def optimizer(self, model: torch.nn.Module, steps: int) -> tuple[torch.optim.Optimizer, Any]:
        """(the optimiser, its LR scheduler) for a run of `steps`."""

    def model_args(self) -> dict:
        """What `build_model` needs again at evaluation (saved in the checkpoint)."""
