"""The video-conditioned pi0.5's demonstration encoder (the paper's appendix, "Human
Demonstration Encoder"): two linear layers turning pooled image-tower features of the demo
frames into a 512-token prefix.

* Features: each 224x224 front-view frame through the frozen image tower (SigLIP So400m/14 of
  pi05_base, projected to the 2048-d token width), 16x16 patches average-pooled to 4x4, so 16
  tokens a frame and 32 frames x 16 = 512 tokens (`pool_patches`). Precomputed and cached.
* Position: a 3-D sinusoidal embedding of 768 dims, 256 each for y, x and t
  (`position_embedding_3d`): y and x at the centre of each pooled token's 4x4 patch group in
  the 16x16 patch grid (1.5, 5.5, 9.5, 13.5), base 1,000; t the absolute frame number in the
  video, base 10,000.
* Tokens: ``z = W_joint [f ; silu(W_pos e)]``, W_pos 768 -> 768, W_joint 2816 -> 2048
  (6,359,808 parameters; the paper says "approximately 6.5M").
"""

from __future__ import annotations

import torch
from torch import nn


def sincos_1d(positions: torch.Tensor, dim: int, base: float) -> torch.Tensor:
    """(..., dim) sine-cosine features of `positions`: sin(p w_i) then cos(p w_i), w_i = base^(-2i/dim)."""
    if dim % 2:
        raise ValueError(f"a sine-cosine embedding needs an even size, got {dim}")
    omega = base ** (-torch.arange(dim // 2, dtype=torch.float64) / (dim // 2))
    angles = positions.to(torch.float64)[..., None] * omega
    return torch.cat([angles.sin(), angles.cos()], dim=-1).float()


def group_centres(patches: int, grid: int) -> torch.Tensor:
    """Centres, in patch units, of `grid` equal groups of `patches` patches (16, 4 -> 1.5, 5.5, 9.5, 13.5)."""
    if patches % grid:
        raise ValueError(f"{patches} patches do not pool evenly to {grid}")
    size = patches // grid
    return torch.arange(grid, dtype=torch.float64) * size + (size - 1) / 2


def position_embedding_3d(frame_numbers: torch.Tensor, dim: int = 768, grid: int = 4, patches: int = 16,
                          spatial_base: float = 1000.0, temporal_base: float = 10000.0) -> torch.Tensor:
    """(..., T, grid*grid, dim) embeddings of pooled tokens (row-major y, x) of frames `frame_numbers` (..., T)."""
    if dim % 3:
        raise ValueError(f"the 3-D embedding splits its size over y, x and t: {dim} is not a multiple of 3")
    part = dim // 3
    c = group_centres(patches, grid)
    yy, xx = torch.meshgrid(c, c, indexing="ij")
    spatial = torch.cat([sincos_1d(yy.reshape(-1), part, spatial_base),
                         sincos_1d(xx.reshape(-1), part, spatial_base)], dim=-1)  # (grid*grid, 2 part)
    temporal = sincos_1d(frame_numbers, part, temporal_base)  # (..., T, part)
    shape = (*frame_numbers.shape, grid * grid)
    return torch.cat([spatial.expand(*shape, 2 * part), temporal[..., None, :].expand(*shape, part)], dim=-1)


def pool_patches(features: torch.Tensor, grid: int = 4) -> torch.Tensor:
    """(..., N*N, D) patch features of a square patch grid average-pooled to (..., grid*grid, D)."""
    n = int(round(features.shape[-2] ** 0.5))
    if n * n != features.shape[-2] or n % grid:
        raise ValueError(f"{features.shape[-2]} patches are not a square grid that pools to {grid}x{grid}")
    lead, d = features.shape[:-2], features.shape[-1]
    x = features.reshape(-1, n, n, d).permute(0, 3, 1, 2)
    x = nn.functional.adaptive_avg_pool2d(x, grid)
    return x.permute(0, 2, 3, 1).reshape(*lead, grid * grid, d)


class DemoEncoder(nn.Module):
    """Pooled demo features and their positions -> the demonstration prefix.

    Args:
        feature_dim: the width of the image-tower features (2048: pi0.5's token width).
        pos_dim: the 3-D position embedding's size (768).
        width: the prefix token width (2048).
        grid, patches: pooled grid and the tower's patch grid side (4, 16).
        spatial_base, temporal_base: the sinusoids' bases (1,000, 10,000).
    """

    def __init__(self, feature_dim: int = 2048, pos_dim: int = 768, width: int = 2048, grid: int = 4,
                 patches: int = 16, spatial_base: float = 1000.0, temporal_base: float = 10000.0):
        super().__init__()
        self.pos = nn.Linear(pos_dim, pos_dim)
        self.joint = nn.Linear(feature_dim + pos_dim, width)
        self.pos_dim, self.grid, self.patches = pos_dim, grid, patches
        self.spatial_base, self.temporal_base = spatial_base, temporal_base

    def forward(self, features: torch.Tensor, frame_numbers: torch.Tensor) -> torch.Tensor:
        """(B, T, grid*grid, feature_dim) pooled features, (B, T) frame numbers -> (B, T*grid*grid, width)."""
        e = position_embedding_3d(frame_numbers, self.pos_dim, self.grid, self.patches,
                                  self.spatial_base, self.temporal_base).to(features)
        z = self.joint(torch.cat([features, nn.functional.silu(self.pos(e))], dim=-1))
        return z.flatten(1, 2)
