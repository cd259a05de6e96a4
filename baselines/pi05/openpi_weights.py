"""openpi's JAX pi0.5 checkpoint (orbax ``params/``) onto our pi0.5, through LeRobot's layout.

``policy.pretrained=PATH``, where PATH is an openpi checkpoint folder (``pi05_base`` as
``gs://openpi-assets/checkpoints/pi05_base`` holds it: ``params/`` beside ``assets/``), is read
with orbax into a flat dict of float32 arrays (`read_orbax`), rewritten into LeRobot's PyTorch
names and shapes (`to_lerobot`), and then loaded like LeRobot's own checkpoint
(`weights.load_pretrained`: the same renames, the same checks against the model).

The layout's parameter paths and shapes are committed as a manifest read from openpi's code at
a pinned commit (``manifests/openpi_pi05_base.json``, written by ``scripts/openpi_manifest.py``),
so the mapping is tested against LeRobot's manifest without JAX or the weights.

What the rewrite has to know (big_vision's einsum names: N query heads, K kv heads, H head
dim, D width, M mlp width; layers are stacked on a leading axis by ``nn.scan``):
* Gemma: ``q_einsum`` (N, D, H), ``kv_einsum`` (2, K, D, H), ``attn_vec_einsum`` (N, H, D),
  ``gating_einsum`` (2, D, M) (gate, up), ``linear`` (M, D); RMSNorm scales are kept as stored
  (both apply ``1 + scale``). The action expert's parameters carry the suffix ``_1``, and its
  adaptive norms a ``Dense_0`` (D, 3D): scale, shift, gate, in LeRobot's order too.
* SigLIP: ``embedding`` (P, P, C, W) is the patch convolution; attention kernels (W, N, H) in
  and (N, H, W) out; ``head`` is PaliGemma's multi-modal projector.
* Linear kernels are (in, out); torch's weights are (out, in).
* PaliGemma ties its output head to the input embedding: LeRobot stores both.

Reading needs openpi's JAX stack (``pip install -e '.[openpi-jax]'``: jax 0.5.3 and
orbax-checkpoint 0.11.13, openpi's own pins, which co-install with numpy < 2); the rewrite needs
numpy only.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from baselines.pi05.weights_error import WeightsError

P = "model.paligemma_with_expert."
VIT = P + "paligemma.model.vision_tower.vision_model."
EXPERTS = {"": P + "paligemma.model.language_model.", "_1": P + "gemma_expert.model."}
ORBAX_MARKERS = ("_METADATA", "_CHECKPOINT_METADATA", "manifest.ocdbt", "checkpoint")

Rewrite = Callable[[np.ndarray], dict[str, np.ndarray]]


def params_dir(folder: str | Path) -> Path | None:
    """The orbax ``params`` folder of an openpi checkpoint (its root or ``params/`` itself), or None."""
    folder = Path(folder).expanduser()
    for candidate in (folder / "params", folder):
        if candidate.is_dir() and any((candidate / m).exists() for m in ORBAX_MARKERS):
            return candidate
    return None


def read_orbax(folder: str | Path) -> dict[str, np.ndarray]:
    """openpi's ``params`` tree as ``{"PaliGemma/llm/...": float32 array}`` (openpi's ``/value`` dropped)."""
    try:
        import jax
        import orbax.checkpoint as ocp
    except ImportError as e:
        raise WeightsError("reading openpi's JAX checkpoint needs jax and orbax-checkpoint: pip install -e "
                           "'.[openpi-jax]' (openpi's pins, beside numpy<2), or convert it to LeRobot's layout in "
                           "openpi's own environment first") from e
    path = params_dir(folder)
    if path is None:
        raise WeightsError(f"{folder} is not an openpi checkpoint (no orbax params/ folder in it)")
    with ocp.PyTreeCheckpointer() as reader:
        item = {"params": reader.metadata(path)["params"]}  # openpi saves {"params": tree}
        restore = jax.tree.map(lambda _: ocp.ArrayRestoreArgs(restore_type=np.ndarray, dtype=np.float32), item)
        tree = reader.restore(path, ocp.args.PyTreeRestore(item=item, restore_args=restore))["params"]
    flat = _flatten(tree)
    if flat and all(k.endswith("/value") for k in flat):  # written from an nnx.State during training
        flat = {k[: -len("/value")]: v for k, v in flat.items()}
    return flat


def _flatten(tree: Mapping, prefix: str = "") -> dict[str, np.ndarray]:
    out = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        out.update(_flatten(value, name + "/") if isinstance(value, Mapping) else {name: np.asarray(value)})
    return out


def to_lerobot(params: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """openpi's flat pi0.5 params -> LeRobot's ``model.*`` names and torch shapes (views where possible).

    Raises:
        WeightsError: a parameter pi0.5 does not have (e.g. a pi0 checkpoint's ``state_proj``), or
            one it needs that is missing.
    """
    left = dict(params)
    out: dict[str, np.ndarray] = {}

    def take(key: str) -> np.ndarray:
        if key not in left:
            raise WeightsError(f"the openpi checkpoint has no {key} (is it pi0.5's layout?)")
        return left.pop(key)

    _vision(take, out)
    for suffix, prefix in EXPERTS.items():
        _gemma(take, out, suffix, prefix)
    out[EXPERTS[""] + "embed_tokens.weight"] = take("PaliGemma/llm/embedder/input_embedding")
    out[P + "paligemma.lm_head.weight"] = out[EXPERTS[""] + "embed_tokens.weight"]
    for name in ("action_in_proj", "action_out_proj", "time_mlp_in", "time_mlp_out"):
        out[f"model.{name}.weight"] = take(f"{name}/kernel").T
        out[f"model.{name}.bias"] = take(f"{name}/bias")
    if left:
        few = sorted(left)[:5]
        raise WeightsError(f"{len(left)} openpi parameters have no place in pi0.5: {', '.join(few)}"
                           + (" (a pi0 checkpoint? pi0.5 has no state_proj)" if "state_proj/kernel" in left else ""))
    return out


def _heads_in(a: np.ndarray) -> np.ndarray:
    """A SigLIP q/k/v kernel (D, N, H) -> torch (N*H, D)."""
    return a.reshape(a.shape[0], -1).T


def _vision(take, out: dict) -> None:
    img = "PaliGemma/img/"
    out[VIT + "embeddings.patch_embedding.weight"] = take(img + "embedding/kernel").transpose(3, 2, 0, 1)
    out[VIT + "embeddings.patch_embedding.bias"] = take(img + "embedding/bias")
    pos = take(img + "pos_embedding")
    out[VIT + "embeddings.position_embedding.weight"] = pos.reshape(-1, pos.shape[-1])
    out[VIT + "post_layernorm.weight"] = take(img + "Transformer/encoder_norm/scale")
    out[VIT + "post_layernorm.bias"] = take(img + "Transformer/encoder_norm/bias")
    out[P + "paligemma.model.multi_modal_projector.linear.weight"] = take(img + "head/kernel").T
    out[P + "paligemma.model.multi_modal_projector.linear.bias"] = take(img + "head/bias")
    attn = "MultiHeadDotProductAttention_0/"
    per_layer: dict[str, Rewrite] = {
        "LayerNorm_0/scale": lambda a: {"layer_norm1.weight": a},
        "LayerNorm_0/bias": lambda a: {"layer_norm1.bias": a},
        "LayerNorm_1/scale": lambda a: {"layer_norm2.weight": a},
        "LayerNorm_1/bias": lambda a: {"layer_norm2.bias": a},
        "MlpBlock_0/Dense_0/kernel": lambda a: {"mlp.fc1.weight": a.T},
        "MlpBlock_0/Dense_0/bias": lambda a: {"mlp.fc1.bias": a},
        "MlpBlock_0/Dense_1/kernel": lambda a: {"mlp.fc2.weight": a.T},
        "MlpBlock_0/Dense_1/bias": lambda a: {"mlp.fc2.bias": a},
        **{f"{attn}{j}/kernel": (lambda a, t=t: {f"self_attn.{t}_proj.weight": _heads_in(a)})
           for j, t in (("query", "q"), ("key", "k"), ("value", "v"))},
        **{f"{attn}{j}/bias": (lambda a, t=t: {f"self_attn.{t}_proj.bias": a.reshape(-1)})
           for j, t in (("query", "q"), ("key", "k"), ("value", "v"))},
        f"{attn}out/kernel": lambda a: {"self_attn.out_proj.weight": a.reshape(-1, a.shape[-1]).T},
        f"{attn}out/bias": lambda a: {"self_attn.out_proj.bias": a},
    }
    _per_layer(take, out, img + "Transformer/encoderblock/", VIT + "encoder.layers.", per_layer)


def _gemma(take, out: dict, s: str, prefix: str) -> None:
    """One expert of the shared-attention Gemma pair (`s`: "" the VLM, "_1" the action expert)."""

    def q(a):  # (N, D, H) -> (N*H, D)
        return {"self_attn.q_proj.weight": a.transpose(0, 2, 1).reshape(-1, a.shape[1])}

    def kv(a):  # (2, K, D, H) -> k, v (K*H, D)
        k, v = (x.transpose(0, 2, 1).reshape(-1, x.shape[1]) for x in a)
        return {"self_attn.k_proj.weight": k, "self_attn.v_proj.weight": v}

    per_layer: dict[str, Rewrite] = {
        f"attn/q_einsum{s}/w": q,
        f"attn/kv_einsum{s}/w": kv,
        f"attn/attn_vec_einsum{s}/w": lambda a: {"self_attn.o_proj.weight": a.reshape(-1, a.shape[-1]).T},
        f"mlp{s}/gating_einsum": lambda a: {"mlp.gate_proj.weight": a[0].T, "mlp.up_proj.weight": a[1].T},
        f"mlp{s}/linear": lambda a: {"mlp.down_proj.weight": a.T},
    }
    norms = {"pre_attention_norm": "input_layernorm", "pre_ffw_norm": "post_attention_layernorm"}
    adaptive = s == "_1"  # pi0.5: the action expert's norms are conditioned on the flow time
    for jax_name, hf in norms.items():
        if adaptive:
            per_layer[f"{jax_name}{s}/Dense_0/kernel"] = lambda a, hf=hf: {f"{hf}.dense.weight": a.T}
            per_layer[f"{jax_name}{s}/Dense_0/bias"] = lambda a, hf=hf: {f"{hf}.dense.bias": a}
        else:
            per_layer[f"{jax_name}{s}/scale"] = lambda a, hf=hf: {f"{hf}.weight": a}
    _per_layer(take, out, "PaliGemma/llm/layers/", prefix + "layers.", per_layer)
    if adaptive:
        out[prefix + "norm.dense.weight"] = take(f"PaliGemma/llm/final_norm{s}/Dense_0/kernel").T
        out[prefix + "norm.dense.bias"] = take(f"PaliGemma/llm/final_norm{s}/Dense_0/bias")
    else:
        out[prefix + "norm.weight"] = take(f"PaliGemma/llm/final_norm{s}/scale")


def _per_layer(take, out: dict, src: str, dst: str, rules: Mapping[str, Rewrite]) -> None:
    """Unstack scanned parameters (leading layer axis) into ``dst{i}.<name>``."""
    for jax_name, rewrite in rules.items():
        for i, layer in enumerate(take(src + jax_name)):
            for name, value in rewrite(layer).items():
                out[f"{dst}{i}.{name}"] = value
