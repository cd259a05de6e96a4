"""Training UniSkill (the `policy.learner`): skills from two-frame windows, the diffusion loss.

A sample is robot step t of a training trajectory:
* the policy's observation: frames and joint state at steps t-1, t (the observation
  horizon, clamped at 0) and the actions t-1 ... t+14 (the prediction horizon; past the
  end, the last action repeated and marked as padding, as LeRobot's `delta_timestamps`);
* its skill: the ISD of the robot's own front frames t and t+k (k = `skill_gap`), with
  their depth when the encoder reads depth (``isd.use_depth``; collect with depth=true);
* a human window of the same task at the same progress: a random training video, frame
  f = round(t (N-1) / (T-1)) and f + k (N-1) / (T-1), N the video's frames and T the
  task's mean trajectory length. This is also how evaluation aligns the shown demo with
  the robot's step (`policy.UniSkillPolicy`).

The loss is LeRobot's diffusion loss, plus (while the ISD is trained here) the stand-in's
forward-dynamics loss on both windows. The policy sees the skill detached, so the encoder
learns only from predicting frames, as a pretrained frozen encoder would have.

``skill_aug`` (the paper's, with ``aug_num``): a sample's skill is drawn uniformly from
its own and its task's `aug_num` nearest windows of the batch by progress (robot or
human), so it is replaced with probability aug_num / (aug_num + 1).
"""

from __future__ import annotations

import numpy as np
import torch

from baselines.uniskill.isd import to_input
from baselines.uniskill.model import UniSkillNet


def aligned_frame(step, num_frames: int, mean_steps: float):
    """The video frame at the same progress as robot step `step` (clamped to the video)."""
    scale = (num_frames - 1) / max(1.0, mean_steps - 1)
    return np.clip(np.round(np.asarray(step, dtype=np.float64) * scale).astype(np.int64), 0, num_frames - 1)


def human_gap(skill_gap: int, num_frames: int, mean_steps: float) -> int:
    """`skill_gap` robot steps in the video's frames (at least 1)."""
    return max(1, int(round(skill_gap * (num_frames - 1) / max(1.0, mean_steps - 1))))


def neighbours(task: np.ndarray, progress: np.ndarray, k: int) -> list[np.ndarray]:
    """For each window, the indices of its task's `k` nearest other windows by progress."""
    out = []
    for i in range(len(task)):
        same = np.flatnonzero((task == task[i]) & (np.arange(len(task)) != i))
        out.append(same[np.argsort(np.abs(progress[same] - progress[i]), kind="stable")[:k]])
    return out


class UniSkillLearner:
    """What `roboreel.training.loop` needs to train UniSkill (see its learner contract).

    Args:
        isd, diffusion: `UniSkillNet`'s encoder and `DiffusionConfig` arguments.
        cameras: the policy's cameras (front first: the skill's camera).
        image_size: square frames the policy and the ISD read.
        skill_gap: k, robot steps between a skill window's two frames.
        skill_aug, aug_num: the same-task skill swap (module docstring).
        lr: Adam without weight decay, LeRobot's diffusion betas, constant after `warmup_steps`.
        fdm_weight: weight of the forward-dynamics loss.
        pretrained: a local released ISD checkpoint (frozen, no forward-dynamics loss).
    """

    prompt_camera = "front"
    ema_power = 0.75

    def __init__(self, isd: dict, diffusion: dict, cameras=("front", "hand"), image_size: int = 128,
                 skill_gap: int = 8, skill_aug: bool = True, aug_num: int = 5, lr: float = 1e-4,
                 warmup_steps: int = 500, fdm_weight: float = 1.0, fdm_size: int = 32,
                 pretrained: str | None = None):
        self.isd_args, self.diffusion = dict(isd), dict(diffusion)
        self.cameras, self.image_size = tuple(cameras), (int(image_size), int(image_size))
        self.gap, self.skill_aug, self.aug_num = int(skill_gap), skill_aug, int(aug_num)
        self.lr, self.warmup, self.fdm_weight, self.fdm_size = lr, warmup_steps, fdm_weight, fdm_size
        self.pretrained = pretrained
        self.weights_note = "random init"
        self.obs_steps, self.horizon = int(diffusion["n_obs_steps"]), int(diffusion["horizon"])
        # The skill camera's depth, robot and human, when the encoder reads depth.
        self.depth_cameras = (self.prompt_camera,) if isd.get("use_depth") else ()

    def model_args(self) -> dict:
        return dict(isd=self.isd_args, diffusion=self.diffusion, cameras=list(self.cameras),
                    image_size=self.image_size[0], skill_gap=self.gap, fdm_size=self.fdm_size,
                    prompt_camera=self.prompt_camera)

    def build_model(self, stats: dict, tasks: list[str]) -> UniSkillNet:
        model = UniSkillNet(self.isd_args, self.diffusion, self.cameras, self.image_size[0], stats,
                            self.fdm_size, self.pretrained)
        self.weights_note = f"{model.weights_note}; ResNet-18s random init"
        return model

    def batch(self, data, rng: np.random.Generator, batch_size: int) -> dict:
        picks = data.draw(rng, batch_size)
        mean_steps = data.stats["mean_steps"]
        out = {c: [] for c in ("proprio", "actions", "pad", "robot_pair", "human_pair", "progress",
                               "robot_depth", "human_depth")}
        images = {c: [] for c in self.cameras}
        for k, j, t in picks:
            d = data.data[k]
            ep = d.episodes[j]
            obs = np.clip(np.arange(t - self.obs_steps + 1, t + 1), 0, None)
            for c in self.cameras:
                images[c].append(ep.frames[c][obs])
            out["proprio"].append(ep.proprio[obs])
            act = np.arange(t - self.obs_steps + 1, t - self.obs_steps + 1 + self.horizon)
            out["actions"].append(ep.actions[np.clip(act, 0, ep.steps - 1)])
            out["pad"].append((act < 0) | (act >= ep.steps))
            robot = [t, min(t + self.gap, ep.steps)]
            out["robot_pair"].append(ep.frames[self.prompt_camera][robot])
            demo_id = list(d.prompts)[rng.integers(0, len(d.prompts))]
            video = d.prompts[demo_id]
            f = int(aligned_frame(t, len(video), mean_steps[k]))
            human = [f, min(len(video) - 1, f + human_gap(self.gap, len(video), mean_steps[k]))]
            out["human_pair"].append(video[human])
            if self.depth_cameras:
                out["robot_depth"].append(ep.depth[self.prompt_camera][robot])
                out["human_depth"].append(d.prompt_depth[demo_id][human])
            out["progress"].append(t / max(1.0, mean_steps[k] - 1))
        batch = {k: np.stack(v) if v else None for k, v in out.items()}
        batch["images"] = {c: np.stack(v) for c, v in images.items()}
        batch["task_index"] = picks[:, 0].copy()
        # The swap is drawn here, so `rng` stays the batch's only source of randomness.
        batch["skill_source"] = self.skill_sources(batch["task_index"], batch["progress"], rng)
        return batch

    def skill_sources(self, task: np.ndarray, progress: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Which of the 2B windows (B robot, then B human) gives each sample's skill."""
        b = len(task)
        own = np.arange(b)
        if not self.skill_aug:
            return own
        near = neighbours(np.concatenate([task, task]), np.concatenate([progress, progress]), self.aug_num)
        return np.array([rng.choice(np.concatenate([[i], near[i]])) for i in own])

    def optimizer(self, model: UniSkillNet, steps: int):
        opt = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=self.lr,
                               betas=(0.95, 0.999), eps=1e-8, weight_decay=0.0)
        warm = max(1, self.warmup)
        return opt, torch.optim.lr_scheduler.LambdaLR(opt, lambda s: min(1.0, (s + 1) / warm))

    def loss(self, model: UniSkillNet, batch: dict) -> tuple[torch.Tensor, dict]:
        dev = model.mean_steps.device

        def tensor(x):
            return torch.from_numpy(np.asarray(x)).to(dev)

        depth = None
        if batch["robot_depth"] is not None:
            depth = tensor(np.concatenate([batch["robot_depth"], batch["human_depth"]]))
        windows = to_input(tensor(np.concatenate([batch["robot_pair"], batch["human_pair"]])), depth)
        if model.frozen_isd:
            with torch.no_grad():
                skills = model.skill(windows)
            l_fdm = torch.zeros((), device=dev)
        else:
            skills = model.skill(windows)
            l_fdm = model.fdm.loss(windows, skills)
        skill = skills.detach()[tensor(batch["skill_source"])]
        inputs = model.policy_inputs({c: tensor(batch["images"][c]) for c in model.cameras},
                                     tensor(batch["proprio"]), skill)
        inputs["action"] = tensor(batch["actions"])
        inputs["action_is_pad"] = tensor(batch["pad"])
        l_diff, _ = model.policy(inputs)
        loss = l_diff + self.fdm_weight * l_fdm
        return loss, dict(loss_diffusion=float(l_diff.detach()), loss_fdm=float(l_fdm.detach()))
