"""Training Vid2Robot: its batches, its four losses and its optimiser (the `policy.learner`).

The loss is the mean of
* the action cross-entropy over 256 bins per dimension of the next C actions;
* temporal cycle consistency (Dwibedi et al. 2019, the classification form) between the
  prompt's frame embeddings and frames spread over the paired robot episode;
* a SigLIP-style sigmoid contrastive loss between prompt and robot videos, every
  same-task pair in the batch a positive;
* a video-text sigmoid loss between the prompt and an embedding of its task: a learned
  per-task table, the offline stand-in for the paper's SigLIP text tower.

With `prompt_swap_weight` > 0 (not the paper's), a fifth term makes the actions depend on the
prompt: each sample's action cross-entropy under a prompt of another task in the batch must
exceed that under its own by `prompt_swap_margin` (a hinge). Trained on two tasks that start
from the same scenes, the four losses alone gave a policy whose actions ignore the video: the
scene and its own first motions tell the task on all but the first steps (issue 39).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from baselines.vid2robot.model import Vid2RobotNet
from roboreel.training.schedules import warmup_cosine


def discretize(actions: torch.Tensor, low: torch.Tensor, high: torch.Tensor, bins: int) -> torch.Tensor:
    """Actions -> bin indices over [low, high] per dimension (bin k's centre: low + k (high-low)/(bins-1))."""
    span = (high - low).clamp_min(1e-6)
    return ((actions - low) / span * (bins - 1)).round().clamp(0, bins - 1).long()


def undiscretize(index: torch.Tensor, low: torch.Tensor, high: torch.Tensor, bins: int) -> torch.Tensor:
    return low + index.float() / (bins - 1) * (high - low)


def random_shift(frames: torch.Tensor, pad: int) -> torch.Tensor:
    """DrQ's augmentation: each (sample, camera) clip shifted by up to `pad` pixels (edge padding)."""
    if pad <= 0:
        return frames
    b, f, h, w, c = frames.shape
    x = F.pad(frames.permute(0, 1, 4, 2, 3).flatten(1, 2).float(), (pad,) * 4, mode="replicate")
    dx, dy = torch.randint(0, 2 * pad + 1, (2, b)).tolist()
    out = torch.stack([x[i, :, dy[i]:dy[i] + h, dx[i]:dx[i] + w] for i in range(b)])
    return out.view(b, f, c, h, w).permute(0, 1, 3, 4, 2).to(frames.dtype)


def tcc_loss(u: torch.Tensor, v: torch.Tensor, temperature: float = 0.1) -> torch.Tensor:
    """Cycle-back classification: u_i -> soft nearest neighbour in v -> back to u; (B, P, E), (B, R, E)."""
    u, v = F.normalize(u, dim=-1), F.normalize(v, dim=-1)
    alpha = torch.softmax(-torch.cdist(u, v).pow(2) / temperature, dim=-1)
    nn_v = alpha @ v
    beta = -torch.cdist(nn_v, u).pow(2) / temperature
    target = torch.arange(u.shape[1], device=u.device).expand(len(u), -1)
    return F.cross_entropy(beta.flatten(0, 1), target.flatten())


def sigmoid_loss(a: torch.Tensor, b: torch.Tensor, positive: torch.Tensor, scale, bias) -> torch.Tensor:
    """SigLIP's pairwise sigmoid loss; `positive` (len(a), len(b)) bool."""
    logits = F.normalize(a, dim=-1) @ F.normalize(b, dim=-1).T * scale.exp() + bias
    labels = positive.float() * 2 - 1
    return -F.logsigmoid(labels * logits).mean()


def load_pretrained_vit(model: Vid2RobotNet, path: str) -> str:
    """torchvision ViT weights (e.g. ``vit_b_16`` ImageNet) from a local file; the heads are dropped."""
    state = torch.load(path, map_location="cpu", weights_only=True)
    state = {k: v for k, v in state.items() if not k.startswith("heads.")}
    missing, unexpected = model.vit.vit.load_state_dict(state, strict=False)
    if unexpected or [k for k in missing if not k.startswith("heads")]:
        raise ValueError(f"{path} does not fit this ViT (missing {missing[:4]}, unexpected {unexpected[:4]})")
    return f"ViT from {path}"


class Vid2RobotLearner:
    """What `roboreel.training.loop` needs to train Vid2Robot (see its learner contract).

    Args:
        net: `Vid2RobotNet`'s size arguments (without num_cameras / num_tasks).
        cameras: robot cameras of the state frames (the first also gives the TCC robot video).
        lr, warmup_steps, min_lr, weight_decay: AdamW with linear warm-up, cosine to min_lr.
        augment_shift: DrQ random shift in pixels (0: none).
        aux_batch: samples of each batch the three auxiliary losses use (None: all).
        prompts_per_task: distinct prompt clips per task in a batch (None: one per sample).
        pretrained: a local torchvision ViT state dict to start the image encoder from.
        prompt_swap_weight, prompt_swap_margin: the prompt-swap hinge (see the module docstring; 0: off).
    """

    prompt_camera = "front"
    ema_power = None

    def __init__(self, net: dict, cameras=("front", "hand"), lr: float = 3e-4, warmup_steps: int = 2000,
                 min_lr: float = 1e-6, weight_decay: float = 0.05, augment_shift: int = 0,
                 aux_batch: int | None = None, prompts_per_task: int | None = None,
                 pretrained: str | None = None, prompt_swap_weight: float = 0.0, prompt_swap_margin: float = 0.5):
        self.net, self.cameras = dict(net), tuple(cameras)
        self.swap_weight, self.swap_margin = float(prompt_swap_weight), float(prompt_swap_margin)
        self.image_size = (int(net["image_size"]), int(net["image_size"]))
        self.lr, self.warmup, self.min_lr, self.wd = lr, warmup_steps, min_lr, weight_decay
        self.shift, self.aux_batch, self.pretrained = augment_shift, aux_batch, pretrained
        self.prompts_per_task = prompts_per_task
        self.weights_note = "random init"

    def model_args(self) -> dict:
        return dict(net=self.net, cameras=list(self.cameras), prompt_camera=self.prompt_camera)

    def build_model(self, stats: dict, tasks: list[str]) -> Vid2RobotNet:
        model = build_net(self.net, self.cameras, tasks, stats)
        if self.pretrained:
            self.weights_note = load_pretrained_vit(model, self.pretrained)
        return model

    def batch(self, data, rng: np.random.Generator, batch_size: int) -> dict:
        n = self.net
        out = data.sample(rng, batch_size, n["state_frames"], n["chunk"], n["prompt_frames"],
                          robot_video_frames=n["prompt_frames"], prompts_per_task=self.prompts_per_task,
                          state_stride=n["chunk"])  # the policy sees a frame once per executed chunk
        if self.swap_weight:
            out["other_prompt_index"] = other_task_clips(out["prompt_index"], out["task_index"], rng)
        return out

    def optimizer(self, model, steps: int):
        opt = torch.optim.AdamW(model.parameters(), lr=self.lr, weight_decay=self.wd)
        return opt, torch.optim.lr_scheduler.LambdaLR(opt, warmup_cosine(self.warmup, steps, self.lr, self.min_lr))

    def loss(self, model: Vid2RobotNet, batch: dict) -> tuple[torch.Tensor, dict]:
        dev = model.queries.device

        def tensor(x):
            return torch.from_numpy(np.asarray(x)).to(dev)

        t = {k: tensor(batch[k]) for k in ("prompt", "prompt_index", "proprio", "actions", "task_index")}
        prompt = random_shift(t["prompt"], self.shift)
        state = [random_shift(tensor(batch["state"][c]), self.shift) for c in self.cameras]
        clip_lat, clip_emb = model.encode_prompt(prompt)  # one pass per distinct clip
        prompt_lat, prompt_emb = clip_lat[t["prompt_index"]], clip_emb[t["prompt_index"]]
        state_lat, _ = model.encode_state(state)
        logits = model.action_logits(prompt_lat, state_lat, model.normalise_proprio(t["proprio"]))
        ref = model.action_reference(t["proprio"])
        target = discretize(t["actions"] - ref[:, None], model.bin_low, model.bin_high, model.bins)
        l_act = F.cross_entropy(logits.flatten(0, 2), target.flatten())
        k = self.aux_batch or len(prompt)
        robot = model.frame_embeddings(model.frame_tokens(random_shift(tensor(batch["robot_video"][:k]), self.shift)))
        p_emb, task = prompt_emb[:k], t["task_index"][:k]
        l_tcc = tcc_loss(p_emb, robot)
        same = task[:, None] == task[None, :]
        l_vv = sigmoid_loss(p_emb.mean(1), robot.mean(1), same, model.logit_scale[0], model.logit_bias[0])
        own = task[:, None] == torch.arange(model.task_text.num_embeddings, device=dev)[None]
        l_vt = sigmoid_loss(p_emb.mean(1), model.task_text.weight, own, model.logit_scale[1], model.logit_bias[1])
        loss = (l_act + l_tcc + l_vv + l_vt) / 4
        with torch.no_grad():
            acc = (logits.argmax(-1) == target).float().mean()
        parts = dict(loss_action=l_act, loss_tcc=l_tcc, loss_video=l_vv, loss_text=l_vt, bin_accuracy=acc)
        if self.swap_weight:
            l_swap, gap = self.swap_loss(model, batch, clip_lat, state_lat, t["proprio"], logits, target)
            loss = loss + self.swap_weight * l_swap / 4
            parts.update(loss_swap=l_swap, swap_gap=gap)
        return loss, {k: float(v.detach()) for k, v in parts.items()}

    def swap_loss(self, model, batch, clip_lat, state_lat, proprio, logits, target):
        """The prompt-swap hinge over the samples with another task's clip in the batch, and the mean
        gap (cross-entropy under the other prompt minus under its own) it pushes above the margin."""
        other = torch.from_numpy(np.asarray(batch["other_prompt_index"])).to(clip_lat.device)
        keep = other >= 0
        if not keep.any():
            zero = logits.sum() * 0.0
            return zero, zero.detach()
        wrong = model.action_logits(clip_lat[other[keep]], state_lat[keep], model.normalise_proprio(proprio[keep]))
        gap = per_sample_ce(wrong, target[keep]) - per_sample_ce(logits[keep], target[keep])
        return F.relu(self.swap_margin - gap).mean(), gap.detach().mean()


def other_task_clips(prompt_index: np.ndarray, task_index: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """For each sample, a random prompt clip of the batch whose task is not the sample's (-1: none there)."""
    clip_task = np.full(int(prompt_index.max()) + 1, -1)
    clip_task[prompt_index] = task_index
    out = np.full(len(task_index), -1)
    for i, task in enumerate(task_index):
        others = np.flatnonzero(clip_task != task)
        if len(others):
            out[i] = others[rng.integers(0, len(others))]
    return out


def per_sample_ce(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """(B, C, D, bins), (B, C, D) -> (B,) the mean cross-entropy of each sample's chunk."""
    ce = F.cross_entropy(logits.flatten(0, 2), target.flatten(), reduction="none")
    return ce.view(len(target), -1).mean(1)


def build_net(net: dict, cameras, tasks, stats: dict) -> Vid2RobotNet:
    """The network with its normalisation statistics as buffers (saved with the weights)."""
    model = Vid2RobotNet(**net, num_cameras=len(cameras), num_tasks=len(tasks))
    low, high = ("delta_min", "delta_max") if model.relative else ("action_min", "action_max")
    for name, key in (("bin_low", low), ("bin_high", high), ("proprio_mean", "proprio_mean"),
                      ("proprio_std", "proprio_std")):
        model.register_buffer(name, torch.as_tensor(np.asarray(stats[key]), dtype=torch.float32))
    return model
