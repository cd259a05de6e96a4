"""Starting from released weights: LeRobot's PyTorch pi0.5 checkpoint onto our pi0.5.

``policy.pretrained=PATH`` with ``PATH/model.safetensors`` (LeRobot's ``lerobot/pi05_base``
layout) loads it into the flow model. The layout's key names and shapes are committed as a
manifest read from LeRobot's code at a pinned commit (``manifests/lerobot_pi05_base.json``,
written by ``scripts/pi05_manifest.py``), so the mapping is tested without the weights.

The mapping (LeRobot -> ours) is a few renames: the ``model.`` prefix is our ``flow.``; the
expert's adaptive norms keep their linear map as ``modulation`` (LeRobot: ``dense``); our gated
branches wrap the expert's ``o_proj`` and ``mlp`` (``.inner``). The expert's ``lm_head`` is
dropped (pi0.5 never uses it). What the checkpoint cannot hold, the video rows' demonstration
encoder, keeps its fresh initialisation, and the note says so. Anything else missing, left
over or of another shape is a `WeightsError` listing the first few.

An openpi checkpoint folder (orbax ``params/``, e.g. ``pi05_base`` from openpi's assets) is
rewritten into this layout first (`openpi_weights`: reading it needs the ``openpi-jax`` extra).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import torch

from baselines.pi05 import openpi_weights
from baselines.pi05.weights_error import WeightsError

MANIFESTS = Path(__file__).parent / "manifests"
RENAMES = [
    (r"^model\.", "flow."),
    (r"(gemma_expert\.model\.layers\.\d+\.self_attn\.o_proj)\.", r"\1.inner."),
    (r"(gemma_expert\.model\.layers\.\d+\.mlp)\.", r"\1.inner."),
    (r"(gemma_expert\.model\.(?:layers\.\d+\.)?(?:input_layernorm|post_attention_layernorm|norm))\.dense\.",
     r"\1.modulation."),
]
DROPPED = (re.compile(r"^model\.paligemma_with_expert\.gemma_expert\.lm_head\."),)
FRESH = (re.compile(r"^flow\.demo_encoder\."),)  # ours only: initialised here


def manifest(name: str = "lerobot_pi05_base") -> dict[str, list[int]]:
    return json.loads((MANIFESTS / f"{name}.json").read_text())["keys"]


def our_name(key: str) -> str | None:
    """Our parameter name for a LeRobot pi0.5 key, or None when it is dropped."""
    if any(p.match(key) for p in DROPPED):
        return None
    for pattern, repl in RENAMES:
        key = re.sub(pattern, repl, key)
    return key


def _few(names) -> str:
    names = sorted(names)
    return ", ".join(names[:5]) + (f" (and {len(names) - 5} more)" if len(names) > 5 else "")


def check(checkpoint: dict[str, list[int]], model: dict[str, list[int]]) -> dict[str, str]:
    """checkpoint key -> our key, after checking both ways; `WeightsError` on any mismatch."""
    mapping = {k: our_name(k) for k in checkpoint}
    mapping = {k: v for k, v in mapping.items() if v is not None}
    unknown = [k for k, v in mapping.items() if v not in model]
    if unknown:
        raise WeightsError(f"{len(unknown)} checkpoint keys have no place in this model: {_few(unknown)}")
    shaped = [f"{k} {list(checkpoint[k])} vs {list(model[v])}" for k, v in mapping.items()
              if list(checkpoint[k]) != list(model[v])]
    if shaped:
        raise WeightsError(f"{len(shaped)} keys have another shape (checkpoint vs model; is the preset the "
                           f"paper's size, the tokenizer PaliGemma's?): {_few(shaped)}")
    covered = set(mapping.values())
    missing = [k for k in model if k not in covered and not any(p.match(k) for p in FRESH)]
    if missing:
        raise WeightsError(f"{len(missing)} model parameters are not in the checkpoint: {_few(missing)}")
    return mapping


def has_weights(folder: str | Path) -> bool:
    """Whether `folder` holds a pi0.5 checkpoint either loader reads (else it may hold a tokenizer only)."""
    return (Path(folder).expanduser() / "model.safetensors").is_file() or openpi_weights.params_dir(folder) is not None


def load_pretrained(net: torch.nn.Module, folder: str | Path) -> str:
    """Load LeRobot's pi0.5 (``folder/model.safetensors``) or openpi's (``folder/params``, orbax)
    into `net`; returns the weights note."""
    folder = Path(folder).expanduser()
    path, params = folder / "model.safetensors", openpi_weights.params_dir(folder)
    if path.is_file():
        from safetensors.torch import load_file

        tensors = load_file(str(path))
    elif params is not None:
        path = params
        tensors = {k: torch.from_numpy(np.ascontiguousarray(v))
                   for k, v in openpi_weights.to_lerobot(openpi_weights.read_orbax(params)).items()}
    else:
        raise WeightsError(f"no {path} and no openpi params/ folder in {folder}; policy.pretrained names a folder "
                           "holding LeRobot's pi0.5 checkpoint (model.safetensors, e.g. lerobot/pi05_base) or "
                           "openpi's (params/, e.g. openpi-assets/checkpoints/pi05_base), downloaded elsewhere")
    ours = {k: v for k, v in net.state_dict().items() if k.startswith("flow.")}
    mapping = check({k: list(v.shape) for k, v in tensors.items()}, {k: list(v.shape) for k, v in ours.items()})
    state = {v: tensors[k].to(ours[v].dtype) for k, v in mapping.items()}
    net.load_state_dict(state, strict=False)
    fresh = sorted({k.split(".")[1] for k in ours if k not in state})
    return f"pi0.5 weights from {path}" + (f"; {', '.join(fresh)} initialised here" if fresh else "")
