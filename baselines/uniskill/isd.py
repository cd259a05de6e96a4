"""UniSkill's inverse skill dynamics (ISD) encoder, and the stand-in that trains it here.

The ISD encoder (the public UniSkill design) reads a two-frame window (frame t and frame
t+k, RGB and optionally depth), embeds each frame's patches, runs a spatio-temporal
transformer over both frames' tokens and returns a 64-d *skill*: what changed between
them, whoever's arm did it. The paper loads the released encoder and keeps it frozen.

The released checkpoint cannot be downloaded here, so without `policy.pretrained` the
encoder is trained by `ForwardDynamics`: predict frame t+k (at low resolution) from
frame t and the skill. A skill that lets the decoder draw the next frame must say how
the scene moved. This is not the paper's encoder (its forward model is a diffusion image
editor trained on large video corpora); the records and the table footnote say so.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def to_input(frames: torch.Tensor, depth: torch.Tensor | None = None) -> torch.Tensor:
    """(B, 2, H, W, 3) uint8 (+ (B, 2, H, W) metres) -> (B, 2, C, H, W) float in [0, 1]
    (depth scaled by 2 m, the tabletop's range)."""
    x = frames.permute(0, 1, 4, 2, 3).float() / 255.0
    if depth is not None:
        x = torch.cat([x, (depth.float() / 2.0).clamp(0, 1)[:, :, None]], dim=2)
    return x


class ISDEncoder(nn.Module):
    """Two frames -> a `skill_dim` skill embedding.

    Args:
        image_size, patch_size: square input frames, cut into patches.
        width, layers, heads: the transformer over both frames' patch tokens.
        skill_dim: size of the skill (64 in the paper).
        use_depth: a fourth input channel of depth.
    """

    def __init__(self, image_size: int, patch_size: int, width: int, layers: int, heads: int,
                 skill_dim: int = 64, use_depth: bool = False):
        super().__init__()
        self.image_size, self.use_depth = image_size, use_depth
        channels = 4 if use_depth else 3
        self.patch = nn.Conv2d(channels, width, patch_size, stride=patch_size)
        tokens = (image_size // patch_size) ** 2
        self.space = nn.Parameter(torch.randn(1, 1, tokens, width) * 0.02)
        self.time = nn.Parameter(torch.randn(1, 2, 1, width) * 0.02)
        self.cls = nn.Parameter(torch.zeros(1, 1, width))
        layer = nn.TransformerEncoderLayer(width, heads, 4 * width, dropout=0.0, batch_first=True, norm_first=True)
        self.transformer = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(width)
        self.head = nn.Linear(width, skill_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 2, C, H, W) from `to_input` -> (B, skill_dim)."""
        b = len(x)
        tokens = self.patch(x.flatten(0, 1)).flatten(2).transpose(1, 2)  # (2B, N, W)
        tokens = tokens.view(b, 2, *tokens.shape[1:]) + self.space + self.time
        seq = torch.cat([self.cls.expand(b, -1, -1), tokens.flatten(1, 2)], dim=1)
        return self.head(self.norm(self.transformer(seq)[:, 0]))


class ForwardDynamics(nn.Module):
    """The stand-in's decoder: frame t and a skill -> frame t+k at `out_size` (RGB in [0, 1])."""

    def __init__(self, skill_dim: int, out_size: int = 32, channels: int = 32):
        super().__init__()
        self.out_size = out_size
        self.down = nn.Sequential(nn.Conv2d(3, channels, 3, padding=1), nn.GELU(),
                                  nn.Conv2d(channels, channels, 3, stride=2, padding=1), nn.GELU())
        self.film = nn.Linear(skill_dim, 2 * channels)
        self.up = nn.Sequential(nn.Upsample(scale_factor=2), nn.Conv2d(channels, channels, 3, padding=1), nn.GELU(),
                                nn.Conv2d(channels, 3, 3, padding=1))

    def forward(self, current: torch.Tensor, skill: torch.Tensor) -> torch.Tensor:
        """current (B, 3, h, w) in [0, 1] at out_size; the predicted next frame, same shape."""
        h = self.down(current)
        scale, shift = self.film(skill)[:, :, None, None].chunk(2, dim=1)
        return current + self.up(h * (1 + scale) + shift)  # the residual: what the skill moved

    def loss(self, x: torch.Tensor, skill: torch.Tensor) -> torch.Tensor:
        """Pixel MSE of frame t+k predicted from frame t of `x` (B, 2, C, H, W) and the skill."""
        rgb = F.interpolate(x[:, :, :3].flatten(0, 1), size=(self.out_size,) * 2, mode="area")
        rgb = rgb.view(len(x), 2, 3, self.out_size, self.out_size)
        return F.mse_loss(self(rgb[:, 0], skill), rgb[:, 1])


def load_isd(encoder: ISDEncoder, path: str) -> str:
    """Encoder weights from a local file (a state dict, or a dict holding one under "isd")."""
    state = torch.load(path, map_location="cpu", weights_only=True)
    state = state.get("isd", state)
    hint = "its size is set by policy.net.isd"
    try:
        missing, unexpected = encoder.load_state_dict(state, strict=False)
    except RuntimeError as exc:  # a tensor of another shape
        raise ValueError(f"{path} does not fit this ISD encoder ({str(exc).splitlines()[-1].strip()}); {hint}") from exc
    if missing or unexpected:
        raise ValueError(f"{path} does not fit this ISD encoder (missing {missing[:4]}, unexpected {unexpected[:4]}); {hint}")
    return f"ISD encoder from {path} (frozen)"
