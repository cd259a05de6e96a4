"""The Vid2Robot network (Jain et al. 2024), at any size from the paper's to a CPU test's.

Prompt frames (the human video) and state frames (the robot's cameras, the last S steps)
go through one ViT (torchvision's `VisionTransformer`); a Perceiver resampler turns each
set of frame tokens into a few latents; a state-prompt encoder (a transformer over the
prompt latents, the state latents and a proprio token) and an action decoder (C learned
queries attending to the encoder's output) give 256-way logits for every dimension of C
future 8-d joint actions. Frame embeddings (mean-pooled ViT tokens, projected) feed the
auxiliary losses in `baselines.vid2robot.learner`.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn
from torch.utils.checkpoint import checkpoint

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class ViTTokens(nn.Module):
    """torchvision's ViT trunk, returning every token (class token first), not the class logits."""

    def __init__(self, image_size: int, patch_size: int, layers: int, heads: int, width: int, mlp: int,
                 grad_checkpointing: bool = False, stem: list | None = None):
        super().__init__()
        from roboreel.torchvision_hook import prepare_torchvision

        prepare_torchvision()  # torchvision's CUDA-only wheel beside the CPU torch (see there)
        from torchvision.models import VisionTransformer

        self.vit = VisionTransformer(image_size, patch_size, layers, heads, width, mlp,
                                     conv_stem_configs=conv_stem(patch_size, stem))
        self.vit.heads = nn.Identity()
        self.grad_checkpointing = grad_checkpointing
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """(N, H, W, 3) uint8 -> (N, 1 + patches, width)."""
        x = (images.permute(0, 3, 1, 2).float() / 255.0 - self.mean) / self.std
        x = self.vit._process_input(x)
        x = torch.cat([self.vit.class_token.expand(len(x), -1, -1), x], dim=1)
        enc = self.vit.encoder
        x = enc.dropout(x + enc.pos_embedding)
        for layer in enc.layers:
            use_ckpt = self.grad_checkpointing and self.training and x.requires_grad
            x = checkpoint(layer, x, use_reentrant=False) if use_ckpt else layer(x)
        return enc.ln(x)


def conv_stem(patch_size: int, layers: list | None):
    """A convolutional stem in place of the ViT's one patchifying convolution (Xiao et al. 2021,
    "Early convolutions help transformers see better"; Octo tokenises with one too), built by
    torchvision's `ConvStemConfig`: `layers` is a list of [channels, kernel, stride] whose
    strides multiply to `patch_size`, so the tokens (and the transformer's cost) stay those of
    the plain ViT. None: the plain ViT (the paper's). GroupNorm, not torchvision's default
    BatchNorm: prompt and state frames go through the stem in separate calls, and the batch
    statistics of either are not the running ones evaluation uses."""
    if not layers:
        return None
    from functools import partial

    from torchvision.models.vision_transformer import ConvStemConfig

    strides = [int(layer[2]) for layer in layers]
    if math.prod(strides) != patch_size:
        raise ValueError(f"net.stem {[list(x) for x in layers]}: the strides {strides} must multiply to "
                         f"patch_size {patch_size} (each layer is [channels, kernel, stride])")
    return [ConvStemConfig(int(c), int(k), int(st), partial(nn.GroupNorm, 8), nn.ReLU) for c, k, st in layers]


class PerceiverLayer(nn.Module):
    """Latents attend to [tokens; latents] (Flamingo's resampler), then a feed-forward block."""

    def __init__(self, dim: int, heads: int, dim_head: int):
        super().__init__()
        inner = heads * dim_head
        self.heads = heads
        self.norm_x, self.norm_l = nn.LayerNorm(dim), nn.LayerNorm(dim)
        self.q, self.kv, self.o = nn.Linear(dim, inner, bias=False), nn.Linear(dim, 2 * inner, bias=False), nn.Linear(inner, dim, bias=False)
        self.ff = nn.Sequential(nn.LayerNorm(dim), nn.Linear(dim, 4 * dim), nn.GELU(), nn.Linear(4 * dim, dim))

    def forward(self, x: torch.Tensor, latents: torch.Tensor) -> torch.Tensor:
        b, h = len(x), self.heads
        lat = self.norm_l(latents)
        kv = torch.cat([self.norm_x(x), lat], dim=1)
        q = self.q(lat).view(b, -1, h, self.q.out_features // h).transpose(1, 2)
        k, v = (t.view(b, -1, h, self.q.out_features // h).transpose(1, 2) for t in self.kv(kv).chunk(2, dim=-1))
        out = F.scaled_dot_product_attention(q, k, v).transpose(1, 2).flatten(2)
        latents = latents + self.o(out)
        return latents + self.ff(latents)


class PerceiverResampler(nn.Module):
    """(B, F, N, D) frame tokens -> (B, num_latents, D), with a learned embedding per frame slot."""

    def __init__(self, dim: int, layers: int, num_latents: int, heads: int, dim_head: int, max_frames: int):
        super().__init__()
        self.latents = nn.Parameter(torch.randn(num_latents, dim) * 0.02)
        self.frame_embed = nn.Parameter(torch.zeros(max_frames, 1, dim))
        self.layers = nn.ModuleList([PerceiverLayer(dim, heads, dim_head) for _ in range(layers)])
        self.norm = nn.LayerNorm(dim)

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        b, f = tokens.shape[:2]
        x = (tokens + self.frame_embed[:f]).flatten(1, 2)
        lat = self.latents.expand(b, -1, -1)
        for layer in self.layers:
            lat = layer(x, lat)
        return self.norm(lat)


def transformer(dim: int, layers: int, heads: int, decoder: bool = False) -> nn.Module:
    kind = nn.TransformerDecoderLayer if decoder else nn.TransformerEncoderLayer
    layer = kind(dim, heads, 4 * dim, dropout=0.0, activation="gelu", batch_first=True, norm_first=True)
    stack = nn.TransformerDecoder if decoder else nn.TransformerEncoder
    return stack(layer, layers, norm=nn.LayerNorm(dim), **({} if decoder else {"enable_nested_tensor": False}))


def proprio_mask(keys: list[str] | None, dim: int, use_proprio: bool = True) -> torch.Tensor:
    """(dim,) ones on the parts of the proprio vector named in `keys` (`PROPRIO_LAYOUT`'s and
    `PROPRIO_VIEWS`' names; None: all of it), zeros elsewhere and everywhere when `use_proprio` is off.

    Why a policy would leave parts out: the previous action and the velocities tell a cloned
    policy what it just did, and "do it again" fits most training steps (Wen et al. 2020,
    "Fighting copycat agents"), so it is never learnt when to change course (to descend, to close).
    """
    from roboreel.tasks.proprio import PROPRIO_LAYOUT, PROPRIO_VIEWS

    if not use_proprio or keys is None:
        return torch.full((dim,), float(use_proprio))
    parts = {**PROPRIO_LAYOUT, **PROPRIO_VIEWS}
    unknown = sorted(set(keys) - set(parts))
    if unknown:
        raise ValueError(f"net.proprio_keys: unknown {unknown}; the proprio's parts are {list(parts)}")
    mask = torch.zeros(dim)
    for key in keys:
        mask[parts[key]] = 1.0
    return mask


class Vid2RobotNet(nn.Module):
    """See the module docstring. Sizes are the constructor's arguments (`conf/policy/vid2robot*.yaml`)."""

    def __init__(self, *, image_size: int, patch_size: int, vit_layers: int, vit_heads: int, vit_width: int,
                 vit_mlp: int, resampler_layers: int, num_latents: int, resampler_heads: int,
                 resampler_dim_head: int, model_dim: int, encoder_layers: int, decoder_layers: int, heads: int,
                 prompt_frames: int, state_frames: int, num_cameras: int, chunk: int, bins: int,
                 num_tasks: int, embed_dim: int = 128, action_dim: int = 8, proprio_dim: int = 36,
                 use_proprio: bool = True, proprio_keys: list[str] | None = None, relative: bool = False,
                 grad_checkpointing: bool = False, stem: list | None = None):
        super().__init__()
        self.relative = relative
        self.register_buffer("proprio_mask", proprio_mask(proprio_keys, proprio_dim, use_proprio), persistent=False)
        self.prompt_frames, self.state_frames, self.num_cameras = prompt_frames, state_frames, num_cameras
        self.chunk, self.bins, self.action_dim = chunk, bins, action_dim
        self.vit = ViTTokens(image_size, patch_size, vit_layers, vit_heads, vit_width, vit_mlp, grad_checkpointing, stem)
        res = dict(dim=vit_width, layers=resampler_layers, num_latents=num_latents, heads=resampler_heads,
                   dim_head=resampler_dim_head)
        self.prompt_resampler = PerceiverResampler(**res, max_frames=prompt_frames)
        self.state_resampler = PerceiverResampler(**res, max_frames=state_frames * num_cameras)
        self.to_model = nn.Linear(vit_width, model_dim)
        self.proprio = nn.Linear(proprio_dim, model_dim)
        self.segment = nn.Parameter(torch.zeros(3, 1, model_dim))  # prompt / state / proprio
        self.encoder = transformer(model_dim, encoder_layers, heads)
        self.queries = nn.Parameter(torch.randn(chunk, model_dim) * 0.02)
        self.decoder = transformer(model_dim, decoder_layers, heads, decoder=True)
        self.head = nn.Linear(model_dim, action_dim * bins)
        self.frame_proj = nn.Linear(vit_width, embed_dim)
        self.task_text = nn.Embedding(num_tasks, embed_dim)  # the offline stand-in for SigLIP's text tower
        self.logit_scale = nn.Parameter(torch.tensor([2.3, 2.3]))  # SigLIP's init, log 10
        self.logit_bias = nn.Parameter(torch.tensor([-10.0, -10.0]))

    def frame_tokens(self, frames: torch.Tensor) -> torch.Tensor:
        """(B, F, H, W, 3) uint8 -> (B, F, N, D) ViT tokens."""
        b, f = frames.shape[:2]
        return self.vit(frames.flatten(0, 1)).view(b, f, -1, self.vit.vit.hidden_dim)

    def frame_embeddings(self, tokens: torch.Tensor) -> torch.Tensor:
        """(B, F, N, D) tokens -> (B, F, embed_dim) per-frame embeddings (for TCC and contrastive)."""
        return self.frame_proj(tokens.mean(dim=2))

    def encode_prompt(self, prompt: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, P, H, W, 3) -> prompt latents (B, L, model_dim) and frame embeddings (B, P, E)."""
        tokens = self.frame_tokens(prompt)
        return self.to_model(self.prompt_resampler(tokens)), self.frame_embeddings(tokens)

    def encode_state(self, state: list[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """Per camera (B, S, H, W, 3) -> state latents (B, L, model_dim) and the first camera's
        frame embeddings (B, S, E)."""
        tokens = self.frame_tokens(torch.cat(state, dim=1))
        first = tokens[:, : self.state_frames]
        return self.to_model(self.state_resampler(tokens)), self.frame_embeddings(first)

    def action_logits(self, prompt_latents: torch.Tensor, state_latents: torch.Tensor,
                      proprio: torch.Tensor) -> torch.Tensor:
        """-> (B, C, action_dim, bins). `proprio` is normalised; the parts not in `proprio_keys`
        (all of it when `use_proprio` is off) are zeroed, so the token cannot read them."""
        p = self.proprio(proprio * self.proprio_mask)[:, None]
        seq = torch.cat([prompt_latents + self.segment[0], state_latents + self.segment[1], p + self.segment[2]], 1)
        memory = self.encoder(seq)
        out = self.decoder(self.queries.expand(len(seq), -1, -1), memory)
        return self.head(out).view(len(seq), self.chunk, self.action_dim, self.bins)

    def normalise_proprio(self, proprio: torch.Tensor) -> torch.Tensor:
        """Standardised with the training data's statistics (buffers set by `learner.build_net`)."""
        return (proprio.float() - self.proprio_mean) / self.proprio_std

    def action_reference(self, proprio: torch.Tensor) -> torch.Tensor:
        """(B, 8) what the bins are measured from: zero (absolute bins), or with `relative`
        the arm's current joint positions (the gripper stays absolute)."""
        ref = torch.zeros(len(proprio), self.action_dim, device=proprio.device)
        if self.relative:
            ref[:, :7] = proprio[:, :7].float()
        return ref

    def decode(self, logits: torch.Tensor, proprio: torch.Tensor, decoding: str = "argmax") -> torch.Tensor:
        """(B, C, action_dim, bins) -> (B, C, action_dim) absolute joint targets; `proprio` is
        the raw (B, 36) state the chunk was predicted from.

        ``argmax``: each dimension at its most likely bin's centre. ``expectation``: the arm
        joints at the mean of the bin centres under the softmax (the gripper, an open / close
        command, stays at its argmax). Where identical states were followed in training by
        "hold" for several steps and then "move" (the gripper closing on a cube, then the
        lift), argmax holds forever; the expectation moves a little, which changes the state.
        """
        def centre(k):  # bin index (float) -> action
            return self.bin_low + k / (self.bins - 1) * (self.bin_high - self.bin_low)

        binned = centre(logits.argmax(-1).float())
        if decoding == "expectation":
            index = torch.arange(self.bins, device=logits.device, dtype=torch.float32)
            mean = centre((logits.float().softmax(-1) * index).sum(-1))  # the centres are linear in k
            binned = torch.cat([mean[..., :7], binned[..., 7:]], dim=-1)
        elif decoding != "argmax":
            raise ValueError(f"unknown decoding {decoding!r}: argmax or expectation")
        return binned + self.action_reference(proprio)[:, None]
