"""pi0.5 in process: LeRobot 0.3's pi0 (`PI0FlowMatching`, `PaliGemmaWithExpertModel`) plus what
pi0.5 changes, as a subclass, and the video-conditioned variant's demonstration prefix.

What pi0.5 changes (and this subclass does):

* The state has no projection: it is discretised into the prompt (`state_prompt`), so the
  action suffix is the noisy actions alone.
* The action expert's RMSNorms are adaptive on the flow-matching time: a time MLP gives the
  condition, and each norm (the final one too) gets a zero-initialised linear map to a scale,
  a shift and a gate; the gate multiplies its residual branch (attention output, MLP output),
  so at initialisation every expert branch is closed, as in openpi.
* t ~ Beta(1.5, 1) scaled to (0.001, 1): LeRobot's pi0 already samples so (kept).

The sizes are config (`Pi05Size`): the full preset is PaliGemma's 2B Gemma + So400m/14 tower +
the 300M expert; a tiny preset keeps the same structure (both experts share attention, so
layers, heads, KV heads and head_dim match). LeRobot's own config builds only the 2B size (and
its dict branch is broken), so the configs are built here. The forward casts to bf16 (LeRobot's
`to_bfloat16_like_physical_intelligence`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import torch
from torch import nn
from torch.utils.checkpoint import checkpoint

from baselines.pi05.demo_encoder import DemoEncoder, pool_patches
from roboreel.collect.lerobot_compat import _from_lerobot

PI0 = "lerobot.policies.pi0.modeling_pi0"
PWE = "lerobot.policies.pi0.paligemma_with_expert"


@dataclass
class Pi05Size:
    """Both experts and the image tower (the full preset: pi0.5's sizes)."""

    text: dict = field(default_factory=lambda: dict(width=2048, layers=18, heads=8, kv_heads=1, head_dim=256,
                                                    mlp=16384, vocab=257152))
    vision: dict = field(default_factory=lambda: dict(width=1152, layers=27, heads=16, mlp=4304, patch=14,
                                                      image=224))
    expert: dict = field(default_factory=lambda: dict(width=1024, mlp=4096))


@dataclass
class FlowConfig:
    """The fields `PI0FlowMatching`'s methods read."""

    n_action_steps: int = 50
    max_action_dim: int = 32
    num_steps: int = 10
    use_cache: bool = True


def paligemma_config(size: Pi05Size, vocab: int):
    from transformers.models.auto import CONFIG_MAPPING

    t, v = size.text, size.vision
    tokens = (v["image"] // v["patch"]) ** 2
    return CONFIG_MAPPING["paligemma"](
        bos_token_id=2, eos_token_id=1, pad_token_id=0, hidden_size=t["width"], image_token_index=vocab,
        projection_dim=t["width"], _vocab_size=vocab,
        text_config=dict(model_type="gemma", hidden_activation="gelu_pytorch_tanh", hidden_size=t["width"],
                         intermediate_size=t["mlp"], num_attention_heads=t["heads"], num_hidden_layers=t["layers"],
                         num_key_value_heads=t["kv_heads"], head_dim=t["head_dim"], num_image_tokens=tokens,
                         vocab_size=vocab),
        vision_config=dict(model_type="siglip_vision_model", hidden_size=v["width"], intermediate_size=v["mlp"],
                           num_attention_heads=v["heads"], num_hidden_layers=v["layers"], patch_size=v["patch"],
                           image_size=v["image"], num_image_tokens=tokens, projection_dim=t["width"],
                           projector_hidden_act="gelu_fast", vision_use_head=False))


def expert_config(size: Pi05Size):
    from transformers.models.auto import CONFIG_MAPPING

    t, e = size.text, size.expert
    return CONFIG_MAPPING["gemma"](
        head_dim=t["head_dim"], hidden_act="gelu_pytorch_tanh", hidden_activation="gelu_pytorch_tanh",
        hidden_size=e["width"], intermediate_size=e["mlp"], num_attention_heads=t["heads"],
        num_hidden_layers=t["layers"], num_key_value_heads=t["kv_heads"], rms_norm_eps=1e-6, vocab_size=t["vocab"],
        bos_token_id=2, eos_token_id=1, pad_token_id=0, max_position_embeddings=8192)


class AdaRMSNorm(nn.Module):
    """RMSNorm modulated by a condition: x_n (1 + scale) + shift, and a gate for its branch."""

    def __init__(self, dim: int, cond_dim: int, eps: float = 1e-6):
        super().__init__()
        self.modulation = nn.Linear(cond_dim, 3 * dim)
        nn.init.zeros_(self.modulation.weight)
        nn.init.zeros_(self.modulation.bias)
        self.eps, self.cond, self.gate = eps, None, None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        xf = x.float()
        normed = xf * torch.rsqrt(xf.pow(2).mean(-1, keepdim=True) + self.eps)
        scale, shift, gate = self.modulation(self.cond.float())[:, None].chunk(3, dim=-1)
        self.gate = gate
        return (normed * (1 + scale) + shift).to(x.dtype)


class Gated(nn.Module):
    """A residual branch (attention output projection, MLP) scaled by its norm's gate."""

    def __init__(self, inner: nn.Module, norm: AdaRMSNorm):
        super().__init__()
        self.inner, self.norm = inner, [norm]  # a list: the norm is registered where it lives

    @property
    def weight(self) -> torch.Tensor:  # LeRobot reads o_proj.weight.dtype
        return self.inner.weight

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.inner(x)
        return (out.float() * self.norm[0].gate).to(out.dtype)


@functools.cache
def _recomputed(cls: type) -> type:
    """`cls` whose forward keeps no activations for the backward pass: recomputed there instead."""

    class Recomputed(cls):
        def forward(self, x):
            if self.training and torch.is_grad_enabled():
                return checkpoint(super().forward, x, use_reentrant=False)
            return super().forward(x)

    Recomputed.__name__ = Recomputed.__qualname__ = f"Recomputed{cls.__name__}"
    return Recomputed


def checkpoint_mlps(flow: nn.Module) -> int:
    """Gradient checkpointing of every Gemma MLP block (both experts); returns how many.

    LeRobot's pi0 runs its own layer loop (no transformers checkpointing flag reaches it), and the
    MLP blocks hold most of a layer's activations (gate, up and their product: 3 x mlp wide against
    the width of the input kept instead). The class is swapped in place, so parameter names, the
    weights' layouts and deep copies (the EMA) are unchanged.
    """
    pwe = flow.paligemma_with_expert
    layers = [*pwe.paligemma.language_model.layers, *pwe.gemma_expert.model.layers]
    for layer in layers:
        mlp = layer.mlp.inner if isinstance(layer.mlp, Gated) else layer.mlp
        mlp.__class__ = _recomputed(type(mlp))
    return len(layers)


@functools.cache
def pi05_flow_matching_class():
    """`Pi05FlowMatching`, defined once, on first use (LeRobot's pi0 imports transformers)."""
    (base,) = _from_lerobot(PI0, ("PI0FlowMatching",), "pi0.5 (policy.backend=torch)")
    (make_time,) = _from_lerobot(PI0, ("create_sinusoidal_pos_embedding",), "pi0.5 (policy.backend=torch)")

    class Pi05FlowMatching(base):
        """pi0 with pi0.5's changes; `demo` (features, frame numbers) prepends the demonstration prefix."""

        def __init__(self, config: FlowConfig, pwe_config, demo_encoder: DemoEncoder | None):
            nn.Module.__init__(self)  # pi0's __init__ builds the fixed 2B model and a state projection
            (pwe,) = _from_lerobot(PWE, ("PaliGemmaWithExpertModel",), "pi0.5 (policy.backend=torch)")
            self.config, self.demo_encoder, self._demo = config, demo_encoder, None
            self.paligemma_with_expert = pwe(pwe_config)
            self.paligemma_with_expert.gemma_expert.lm_head = None  # never used: actions leave by action_out_proj
            width = pwe_config.gemma_expert_config.hidden_size
            self.action_in_proj = nn.Linear(config.max_action_dim, width)
            self.action_out_proj = nn.Linear(width, config.max_action_dim)
            self.time_mlp_in, self.time_mlp_out = nn.Linear(width, width), nn.Linear(width, width)
            self.adaptive = self._adaptive_norms(width)

        def _adaptive_norms(self, width: int) -> list[AdaRMSNorm]:
            expert, norms = self.paligemma_with_expert.gemma_expert.model, []
            for layer in expert.layers:
                layer.input_layernorm = AdaRMSNorm(width, width)
                layer.self_attn.o_proj = Gated(layer.self_attn.o_proj, layer.input_layernorm)
                layer.post_attention_layernorm = AdaRMSNorm(width, width)
                layer.mlp = Gated(layer.mlp, layer.post_attention_layernorm)
                norms += [layer.input_layernorm, layer.post_attention_layernorm]
            expert.norm = AdaRMSNorm(width, width)
            return [*norms, expert.norm]

        def embed_prefix(self, images, img_masks, lang_tokens, lang_masks):
            embs, pad, att = super().embed_prefix(images, img_masks, lang_tokens, lang_masks)
            if self._demo is None:
                return embs, pad, att
            features, frame_numbers = self._demo
            z = self.demo_encoder(features.float(), frame_numbers).to(embs.dtype)
            ones = torch.ones(z.shape[:2], dtype=pad.dtype, device=pad.device)
            return torch.cat([z, embs], 1), torch.cat([ones, pad], 1), torch.cat([ones.to(att.dtype) * 0, att], 1)

        def embed_suffix(self, state, noisy_actions, timestep):
            """pi0.5's suffix: the noisy actions only (the state is in the prompt); the time conditions the norms."""
            width = self.action_in_proj.out_features
            t = make_time(timestep, width, min_period=4e-3, max_period=4.0, device=timestep.device).float()
            cond = nn.functional.silu(self.time_mlp_out(nn.functional.silu(self.time_mlp_in(t))))
            for norm in self.adaptive:
                norm.cond = cond
            embs = self.action_in_proj(noisy_actions)
            b, h = embs.shape[:2]
            pad = torch.ones(b, h, dtype=torch.bool, device=embs.device)
            att = torch.tensor([1] + [0] * (h - 1), dtype=embs.dtype, device=embs.device)[None].expand(b, h)
            return embs, pad, att

        def demo_features(self, frames: torch.Tensor, grid: int) -> torch.Tensor:
            """(B, T, 3, H, W) frames in [-1, 1] -> (B, T, grid*grid, width) pooled tower features (frozen)."""
            b, t = frames.shape[:2]
            with torch.no_grad():
                f = self.paligemma_with_expert.embed_image(frames.flatten(0, 1).to(torch.bfloat16))
            return pool_patches(f.float(), grid).reshape(b, t, grid * grid, -1)

        def loss(self, images, img_masks, tokens, masks, actions, demo=None):
            self._demo = demo
            try:
                return self.forward(images, img_masks, tokens, masks, None, actions)
            finally:
                self._demo = None

        def sample(self, images, img_masks, tokens, masks, batch: int, demo=None, noise=None):
            self._demo = demo
            state = torch.zeros(batch, 1, device=tokens.device)  # pi0's sample_actions reads its batch size
            try:
                return self.sample_actions(images, img_masks, tokens, masks, state, noise=noise)
            finally:
                self._demo = None

    return Pi05FlowMatching


def build_flow(size: Pi05Size, vocab: int, chunk: int, action_dim: int, num_steps: int, video: bool,
               grid: int = 4, pos_dim: int = 768, train_expert_only: bool = False, freeze_vision_encoder: bool = True,
               grad_checkpointing: bool = False):
    """The whole pi0.5 (video-conditioned when `video`): on the current default device (meta counts)."""
    (pwe_config_cls,) = _from_lerobot(PWE, ("PaliGemmaWithExpertConfig",), "pi0.5 (policy.backend=torch)")
    pwe = pwe_config_cls(freeze_vision_encoder=freeze_vision_encoder, train_expert_only=train_expert_only,
                         attention_implementation="eager")
    pwe.paligemma_config, pwe.gemma_expert_config = paligemma_config(size, vocab), expert_config(size)
    width = size.text["width"]
    patches = size.vision["image"] // size.vision["patch"]
    demo = DemoEncoder(feature_dim=width, pos_dim=pos_dim,
                       width=width, grid=grid, patches=patches) if video else None
    flow = FlowConfig(n_action_steps=chunk, max_action_dim=action_dim, num_steps=num_steps)
    model = pi05_flow_matching_class()(flow, pwe, demo)
    if grad_checkpointing:
        checkpoint_mlps(model)
    return model
