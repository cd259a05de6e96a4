"""Write the key manifest of LeRobot's PyTorch pi0.5 checkpoint layout, read from LeRobot's code.

The manifest (names and shapes of every tensor in ``lerobot/pi05_base``'s ``model.safetensors``)
is what `baselines.pi05.weights` maps onto our model; it is facts, not code, so it is committed
and the test of the loader needs neither the weights nor LeRobot's newer release.

It is read from the real code at a pinned commit of a LeRobot checkout: the model is built on
the meta device (nothing allocated) from that commit's ``src/lerobot/policies/pi_gemma.py``
(PaliGemma with pi0.5's Gemma, adaptive norms in the expert) with the sizes its
``modeling_pi05.py`` sets for pi05_base (gemma_2b + gemma_300m, 224 px, adaRMS in the expert
only), under ``model.paligemma_with_expert``, plus that file's four top-level projections
(``PI05Pytorch.__init__``: action_in_proj, action_out_proj, time_mlp_in, time_mlp_out).

    python scripts/pi05_manifest.py /path/to/lerobot [--commit SHA] [--out baselines/pi05/manifests/lerobot_pi05_base.json]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
import types
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

VLM = dict(width=2048, depth=18, mlp_dim=16384, num_heads=8, num_kv_heads=1, head_dim=256)  # gemma_2b
EXPERT = dict(width=1024, depth=18, mlp_dim=4096, num_heads=8, num_kv_heads=1, head_dim=256)  # gemma_300m
MAX_ACTION_DIM = 32


def pinned_pi_gemma(lerobot: Path, commit: str):
    """LeRobot's pi_gemma module at `commit`, imported from a temporary copy."""
    from roboreel.torchvision_hook import prepare_torchvision

    prepare_torchvision()
    source = subprocess.run(["git", "-C", str(lerobot), "show", f"{commit}:src/lerobot/policies/pi_gemma.py"],
                            check=True, capture_output=True, text=True).stdout
    shim = types.ModuleType("lerobot.utils.import_utils")  # the pinned file asks whether transformers is there
    shim._transformers_available = True
    sys.modules.setdefault("lerobot.utils.import_utils", shim)
    path = Path(tempfile.mkdtemp()) / "pi_gemma_pinned.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("pi_gemma_pinned", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def configs():
    """The pi05_base configs, as the pinned modeling_pi05.py's PaliGemmaWithExpertModel sets them."""
    from transformers.models.auto import CONFIG_MAPPING

    vlm = CONFIG_MAPPING["paligemma"]()
    vlm._vocab_size, vlm.image_token_index = 257152, 257152
    t = vlm.text_config
    t.hidden_size, t.intermediate_size, t.num_attention_heads = VLM["width"], VLM["mlp_dim"], VLM["num_heads"]
    t.head_dim, t.num_hidden_layers, t.num_key_value_heads = VLM["head_dim"], VLM["depth"], VLM["num_kv_heads"]
    t.hidden_activation, t.vocab_size, t.use_adarms, t.adarms_cond_dim = "gelu_pytorch_tanh", 257152, False, None
    v = vlm.vision_config
    v.image_size, v.intermediate_size, v.projection_dim, v.projector_hidden_act = 224, 4304, 2048, "gelu_fast"
    expert = CONFIG_MAPPING["gemma"](
        head_dim=EXPERT["head_dim"], hidden_size=EXPERT["width"], intermediate_size=EXPERT["mlp_dim"],
        num_attention_heads=EXPERT["num_heads"], num_hidden_layers=EXPERT["depth"],
        num_key_value_heads=EXPERT["num_kv_heads"], vocab_size=257152, hidden_activation="gelu_pytorch_tanh",
        use_adarms=True, adarms_cond_dim=EXPERT["width"])
    return vlm, expert


def manifest(lerobot: Path, commit: str) -> dict:
    pg = pinned_pi_gemma(lerobot, commit)
    vlm, expert = configs()
    keys = {}
    with torch.device("meta"):
        paligemma = pg.PaliGemmaForConditionalGenerationWithPiGemma(config=vlm)
        gemma_expert = pg.PiGemmaForCausalLM(config=expert)
    gemma_expert.model.embed_tokens = None  # as PaliGemmaWithExpertModel does
    for prefix, module in (("paligemma", paligemma), ("gemma_expert", gemma_expert)):
        for name, tensor in module.state_dict().items():
            keys[f"model.paligemma_with_expert.{prefix}.{name}"] = list(tensor.shape)
    w = EXPERT["width"]
    for name, (out, inp) in {"action_in_proj": (w, MAX_ACTION_DIM), "action_out_proj": (MAX_ACTION_DIM, w),
                             "time_mlp_in": (w, w), "time_mlp_out": (w, w)}.items():
        keys[f"model.{name}.weight"], keys[f"model.{name}.bias"] = [out, inp], [out]
    return dict(layout="lerobot_pi05", checkpoint="lerobot/pi05_base (model.safetensors)",
                source=f"huggingface/lerobot@{commit}: src/lerobot/policies/pi_gemma.py, "
                       "src/lerobot/policies/pi05/modeling_pi05.py",
                count=len(keys), keys=dict(sorted(keys.items())))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("lerobot", type=Path, help="a LeRobot git checkout (or bare repository)")
    ap.add_argument("--commit", default="HEAD")
    ap.add_argument("--out", type=Path, default=REPO / "baselines/pi05/manifests/lerobot_pi05_base.json")
    args = ap.parse_args()
    commit = subprocess.run(["git", "-C", str(args.lerobot), "rev-parse", args.commit], check=True,
                            capture_output=True, text=True).stdout.strip()
    doc = manifest(args.lerobot, commit)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"{args.out}: {doc['count']} keys from {doc['source']}")


if __name__ == "__main__":
    main()
