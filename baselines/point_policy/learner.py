"""Training PointPolicy (the `policy.learner`): future gripper points from keypoint tracks.

One model per task (``per_task``: the loop writes ``<out_dir>/<task>/last.pt``), trained on
the task's PD keypoint tracks (`data.KeypointSet`, through the loop's ``load_data`` hook).
The loss: mean squared error of the predicted future gripper points (in units of the data's
step std, relative to the current points) plus the binary cross-entropy of the hand's
closed state at each waypoint. AdamW, linear warm-up, cosine decay.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from baselines.point_policy.data import KeypointSet
from baselines.point_policy.geometry import NUM_POINTS
from baselines.point_policy.model import PointGPT
from roboreel.training.schedules import warmup_cosine


class PointPolicyLearner:
    """What `roboreel.training.loop` needs to train PointPolicy (see its learner contract).

    Args:
        net: PointGPT's size (width, layers, heads, dropout) and its horizons (history,
            future, stride: frames between waypoints, the controller's steps per query).
        lr, weight_decay, warmup_steps, min_lr: AdamW with warm-up and cosine decay.
        gripper_weight: weight of the closed-state loss.
    """

    per_task = True
    cameras: tuple = ()
    image_size = (0, 0)
    prompt_camera = "front"
    ema_power = None

    def __init__(self, net: dict, lr: float = 1e-4, weight_decay: float = 0.1, warmup_steps: int = 1000,
                 min_lr: float = 1e-6, gripper_weight: float = 0.1):
        self.net = dict(net)
        self.history, self.future, self.stride = int(net["history"]), int(net["future"]), int(net["stride"])
        self.lr, self.wd, self.warmup, self.min_lr = lr, weight_decay, warmup_steps, min_lr
        self.gripper_weight = gripper_weight
        self.num_points = None
        self.weights_note = "random init"

    def load_data(self, suite, tasks, data_root, demo_ids=None) -> KeypointSet:
        if len(tasks) != 1:
            raise ValueError(f"PointPolicy trains one model per task; got train.tasks={list(tasks)}: train one, e.g. "
                             "train.tasks=[push_cube] (a sweep: python train.py -m 'train.tasks=[push_cube],[close_drawer]')")
        data = KeypointSet.load(suite, tasks[0], data_root, demo_ids)
        self.num_points = NUM_POINTS + data.tracks[0].objects.shape[1]
        self.names = data.names
        return data

    def build_model(self, stats: dict, tasks) -> PointGPT:
        size = {k: self.net[k] for k in ("width", "layers", "heads", "dropout")}
        return PointGPT(self.num_points, self.history, self.future, stats=stats, **size)

    def model_args(self) -> dict:
        return dict(net=self.net, num_points=self.num_points, names=list(self.names))

    def batch(self, data: KeypointSet, rng: np.random.Generator, batch_size: int) -> dict:
        return data.sample(rng, batch_size, self.history, self.future, self.stride)

    def loss(self, model: PointGPT, batch: dict) -> tuple[torch.Tensor, dict]:
        dev = model.point_mean.device
        t = {k: torch.from_numpy(np.asarray(v)).to(dev) for k, v in batch.items()}
        steps, logits = model(t["inputs"])
        target = (t["targets"] - t["current"][:, None]) / model.step_std
        points = F.mse_loss(steps, target)
        gripper = F.binary_cross_entropy_with_logits(logits, t["closed"])
        with torch.no_grad():
            err_mm = 1e3 * ((steps - target) * model.step_std).norm(dim=-1).mean()
        return points + self.gripper_weight * gripper, dict(points=float(points.detach()),
                                                            gripper=float(gripper.detach()), error_mm=float(err_mm))

    def optimizer(self, model, steps: int):
        opt = torch.optim.AdamW(model.parameters(), lr=self.lr, weight_decay=self.wd)
        return opt, torch.optim.lr_scheduler.LambdaLR(opt, warmup_cosine(self.warmup, steps, self.lr, self.min_lr))
