"""`Pi05Net`: the in-process pi0.5 with what training and evaluation share.

It holds the flow-matching model, the tokenizer (its JSON, saved with the weights), the
normalisation statistics and the input conventions, so that `learner.py` and `policy.py`
cannot disagree: images to [-1, 1] at the tower's size (LeRobot's `resize_with_pad`), the
state (the 9 joint positions) min-max normalised to [-1, 1] and discretised into the prompt,
actions (absolute joint targets) min-max normalised to [-1, 1], padded to `max_action_dim`.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from baselines.pi05.model import Pi05Size, build_flow
from baselines.pi05.state_prompt import state_prompt
from baselines.pi05.tokenizer import load_tokenizer, tokenize
from baselines.pi05.weights import has_weights, load_pretrained
from roboreel.tasks.proprio import PROPRIO_LAYOUT

STATE = PROPRIO_LAYOUT["qpos"]
ACTION_DIM = 8


def to_unit(x: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor) -> torch.Tensor:
    return 2 * (x - lo) / (hi - lo).clamp_min(1e-6) - 1


def from_unit(x: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor) -> torch.Tensor:
    return (x + 1) / 2 * (hi - lo).clamp_min(1e-6) + lo


class Pi05Net(nn.Module):
    """Args:
        size: `Pi05Size` fields (text, vision, expert).
        tokenizer_json: the built tokenizer, or None with `pretrained` holding a real one.
        stats: the training set's statistics (action and proprio min / max).
        chunk, max_action_dim, num_steps: action horizon, padded action size, Euler steps.
        video: whether a demonstration prefix is prepended (the video-conditioned rows).
        grid, pos_dim: the demo tokens' pooled grid and position-embedding size.
        max_tokens: the prompt's token budget (the state makes it long).
        cameras: the robot cameras, in image order.
        grad_checkpointing: recompute the Gemma MLP blocks in the backward pass (`model.checkpoint_mlps`).
        pretrained: a local folder: its tokenizer, and its weights unless `load_weights` is False (a
            checkpoint follows): ``model.safetensors`` (LeRobot's pi0.5 layout, `weights.py`) or
            openpi's orbax ``params/`` (`openpi_weights.py`).
    """

    def __init__(self, size: dict, tokenizer_json: str | None, stats: dict, chunk: int = 50,
                 max_action_dim: int = 32, num_steps: int = 10, video: bool = True, grid: int = 4,
                 pos_dim: int = 768, max_tokens: int = 200, cameras=("front", "hand"),
                 train_expert_only: bool = False, pretrained: str | None = None, load_weights: bool = True,
                 grad_checkpointing: bool = False):
        super().__init__()
        self.tokenizer = load_tokenizer(tokenizer_json, pretrained)
        self.size = Pi05Size(**size)
        self.flow = build_flow(self.size, len(self.tokenizer), chunk, max_action_dim, num_steps, video, grid,
                               pos_dim, train_expert_only=train_expert_only, grad_checkpointing=grad_checkpointing)
        self.chunk, self.grid, self.max_tokens, self.cameras = chunk, grid, max_tokens, tuple(cameras)
        self.image = int(self.size.vision["image"])
        for name, value in (("action_lo", stats["action_min"]), ("action_hi", stats["action_max"]),
                            ("state_lo", stats["proprio_min"][STATE]), ("state_hi", stats["proprio_max"][STATE])):
            self.register_buffer(name, torch.as_tensor(np.asarray(value, np.float32)))
        self.weights_note = "random init (no pi05_base weights given)"
        if pretrained and load_weights and has_weights(pretrained):
            self.weights_note = load_pretrained(self, pretrained)

    @property
    def video(self) -> bool:
        return self.flow.demo_encoder is not None

    @property
    def tower_frozen(self) -> bool:
        return bool(self.flow.paligemma_with_expert.config.freeze_vision_encoder)

    def frame_features(self, frames: np.ndarray) -> torch.Tensor:
        """(N, H, W, 3) uint8 demo frames -> (N, grid*grid, width) pooled tower features."""
        px = self.pixels(frames)
        return self.flow.demo_features(px[None], self.grid)[0]

    def device_(self) -> torch.device:
        return self.action_lo.device

    def pixels(self, images: np.ndarray) -> torch.Tensor:
        """(..., H, W, 3) uint8 -> (N, 3, S, S) in [-1, 1] at the tower's size, padded as LeRobot's pi0."""
        from roboreel.collect.lerobot_compat import _from_lerobot

        (resize_with_pad,) = _from_lerobot("lerobot.policies.pi0.modeling_pi0", ("resize_with_pad",), "pi0.5")
        x = torch.as_tensor(np.asarray(images), device=self.device_()).reshape(-1, *images.shape[-3:])
        x = x.permute(0, 3, 1, 2).float() / 255.0
        if x.shape[-2:] != (self.image, self.image):
            x = resize_with_pad(x, self.image, self.image, pad_value=0)
        return x * 2 - 1

    def inputs(self, images: dict, proprio: np.ndarray, prompts: list[str], demo=None, features=None):
        """The model's inputs of a batch: image list and masks, prompt tokens, demo (features, frame ids).
        `features`: the demo frames' tower features when already known (`learner.DemoFeatureCache`)."""
        b = len(prompts)
        imgs = [self.pixels(images[c]) for c in self.cameras]
        masks = [torch.ones(b, dtype=torch.bool, device=self.device_()) for _ in self.cameras]
        state = to_unit(torch.as_tensor(np.asarray(proprio)[:, STATE], device=self.device_()).float(),
                        self.state_lo, self.state_hi)
        text = [state_prompt(p, s) for p, s in zip(prompts, state.cpu().numpy(), strict=True)]
        tokens, tmask = (t.to(self.device_()) for t in tokenize(self.tokenizer, text, self.max_tokens))
        feats = None
        if self.video and features is not None:
            feats = (features.to(self.device_()), torch.as_tensor(demo[1], device=self.device_()))
        elif self.video:
            frames, ids = demo
            t = frames.shape[1]
            px = self.pixels(frames).reshape(b, t, 3, self.image, self.image)
            feats = (self.flow.demo_features(px, self.grid), torch.as_tensor(ids, device=self.device_()))
        return imgs, masks, tokens, tmask, feats

    def loss(self, images, proprio, prompts, actions, pad, demo=None, features=None) -> torch.Tensor:
        imgs, masks, tokens, tmask, feats = self.inputs(images, proprio, prompts, demo, features)
        target = to_unit(torch.as_tensor(actions, device=self.device_()).float(), self.action_lo, self.action_hi)
        target = nn.functional.pad(target, (0, self.flow.config.max_action_dim - ACTION_DIM))
        losses = self.flow.loss(imgs, masks, tokens, tmask, target, feats)[..., :ACTION_DIM]
        keep = ~torch.as_tensor(pad, device=self.device_())
        return (losses * keep[..., None]).sum() / (keep.sum() * ACTION_DIM).clamp_min(1)

    @torch.no_grad()
    def act(self, images, proprio, prompts, demo=None, noise=None) -> np.ndarray:
        """(B, chunk, 8) absolute joint targets."""
        imgs, masks, tokens, tmask, feats = self.inputs(images, proprio, prompts, demo)
        x = self.flow.sample(imgs, masks, tokens, tmask, len(prompts), feats, noise=noise)
        return from_unit(x[..., :ACTION_DIM].float(), self.action_lo, self.action_hi).cpu().numpy()
