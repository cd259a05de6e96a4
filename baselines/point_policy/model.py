"""PointPolicy's network: a point projector over a short history and a small GPT.

Each history frame's points (the 9 gripper points and the task objects' points, normalised
by the training set's statistics) are projected to one token; a causal transformer (GPT-style,
pre-norm) reads the history; the last token predicts the gripper points at the next `future`
waypoints (as steps from the current points, in units of the data's step std) and, per
waypoint, whether the hand is closed. The public design: 4 layers, 256 wide, 2 heads.
"""

from __future__ import annotations

import torch
from torch import nn

from baselines.point_policy.geometry import NUM_POINTS


class PointGPT(nn.Module):
    """History of point frames (B, H, P, 3) -> future gripper steps (B, F, 9, 3), closed logits (B, F).

    Args:
        num_points: points per frame (9 gripper + the task's object points).
        history, future: frames read, waypoints predicted.
        width, layers, heads: the transformer's size.
        dropout: in attention and the MLPs.
        stats: point_mean (3,), point_std (3,), step_std (scalar), kept as buffers.
    """

    def __init__(self, num_points: int, history: int, future: int, width: int = 256, layers: int = 4,
                 heads: int = 2, dropout: float = 0.1, stats: dict | None = None):
        super().__init__()
        self.history, self.future = history, future
        self.project = nn.Sequential(nn.Linear(num_points * 3, width), nn.GELU(), nn.Linear(width, width))
        self.position = nn.Parameter(torch.zeros(1, history, width))
        block = nn.TransformerEncoderLayer(width, heads, 4 * width, dropout, activation="gelu", batch_first=True,
                                           norm_first=True)
        self.gpt = nn.TransformerEncoder(block, layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(width)
        self.head = nn.Linear(width, future * (NUM_POINTS * 3 + 1))
        stats = stats or {}
        self.register_buffer("point_mean", torch.as_tensor(stats.get("point_mean", [0.0] * 3), dtype=torch.float32))
        self.register_buffer("point_std", torch.as_tensor(stats.get("point_std", [1.0] * 3), dtype=torch.float32))
        self.register_buffer("step_std", torch.as_tensor(float(stats.get("step_std", 1.0)), dtype=torch.float32))
        nn.init.normal_(self.position, std=0.02)

    def forward(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, h = frames.shape[:2]
        x = ((frames - self.point_mean) / self.point_std).reshape(b, h, -1)
        tokens = self.project(x) + self.position[:, -h:]
        mask = nn.Transformer.generate_square_subsequent_mask(h, device=frames.device, dtype=tokens.dtype)
        out = self.head(self.norm(self.gpt(tokens, mask=mask, is_causal=True)[:, -1]))
        out = out.reshape(b, self.future, NUM_POINTS * 3 + 1)
        return out[..., :-1].reshape(b, self.future, NUM_POINTS, 3), out[..., -1]

    def predict(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Absolute future gripper points (B, F, 9, 3) in metres and P(closed) (B, F)."""
        steps, logits = self(frames)
        current = frames[:, -1, :NUM_POINTS]
        return current[:, None] + steps * self.step_std, torch.sigmoid(logits)
