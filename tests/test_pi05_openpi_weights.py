"""openpi's JAX pi0.5 checkpoint layout onto our pi0.5 (`baselines.pi05.openpi_weights`).

Two kinds of evidence, neither needing JAX here: the committed manifest of pi05_base's
parameter tree (read from openpi's code) rewrites onto LeRobot's committed manifest key for
key and shape; and a small real openpi pi0.5 (`scripts/openpi_fixture.py`: openpi's model,
saved by orbax and read back by `read_orbax`, with its answers on a fixed batch) loaded into
our pi0.5 gives openpi's flow-matching loss and sampled actions.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from baselines.pi05.openpi_weights import to_lerobot
from baselines.pi05.weights import MANIFESTS, WeightsError, manifest

FIXTURE = Path(__file__).parent / "data/openpi_pi05_dummy.npz"


def openpi_manifest() -> dict[str, list[int]]:
    return json.loads((MANIFESTS / "openpi_pi05_base.json").read_text())["keys"]


def shaped(keys: dict[str, list[int]]) -> dict[str, np.ndarray]:
    """Full-size stand-ins that allocate nothing (a broadcast scalar)."""
    zero = np.zeros((), np.uint8)
    return {k: np.broadcast_to(zero, s) for k, s in keys.items()}


def test_openpi_manifest_rewrites_onto_lerobots_key_for_key():
    got = {k: list(v.shape) for k, v in to_lerobot(shaped(openpi_manifest())).items()}
    want = {k: v for k, v in manifest().items() if ".gemma_expert.lm_head." not in k}  # LeRobot's, never used
    assert got == want
    assert len(got) == 812


def test_the_rewrite_follows_big_visions_einsum_axes(reference):
    """Hand-placed entries land where the einsum names say (N heads, H head dim, D width), at the
    fixture's size: Gemma N 8, H 16, D 64; SigLIP N 2, H 16, D 32."""
    arrays = {k: np.zeros_like(v) for k, v in reference[0].items()}
    arrays["PaliGemma/llm/layers/attn/q_einsum/w"][3, 5, 7, 11] = 1.0  # (L, N, D, H)
    arrays["PaliGemma/llm/layers/attn/kv_einsum_1/w"][2, 1, 0, 9, 4] = 2.0  # (L, k|v, K, D, H)
    arrays["PaliGemma/llm/layers/attn/attn_vec_einsum/w"][1, 6, 2, 40] = 3.0  # (L, N, H, D)
    arrays["PaliGemma/img/Transformer/encoderblock/MultiHeadDotProductAttention_0/query/kernel"][0, 20, 1, 5] = 4.0
    arrays["PaliGemma/llm/layers/mlp/gating_einsum"][0, 1, 8, 100] = 5.0  # (L, gate|up, D, M)
    arrays["PaliGemma/img/embedding/kernel"][2, 13, 1, 30] = 6.0  # (P, P, C, W)
    out = to_lerobot(arrays)
    llm = "model.paligemma_with_expert.paligemma.model.language_model.layers."
    expert = "model.paligemma_with_expert.gemma_expert.model.layers."
    vit = "model.paligemma_with_expert.paligemma.model.vision_tower.vision_model."
    placed = {f"{llm}3.self_attn.q_proj.weight": ((5 * 16 + 11, 7), 1.0),  # torch (out, in): out = n*H + h
              f"{expert}2.self_attn.v_proj.weight": ((4, 9), 2.0),
              f"{llm}1.self_attn.o_proj.weight": ((40, 6 * 16 + 2), 3.0),
              f"{vit}encoder.layers.0.self_attn.q_proj.weight": ((1 * 16 + 5, 20), 4.0),
              f"{llm}0.mlp.up_proj.weight": ((100, 8), 5.0),
              f"{vit}embeddings.patch_embedding.weight": ((30, 1, 2, 13), 6.0)}  # (W, C, P, P)
    for key, (index, value) in placed.items():
        assert out[key][index] == value and np.count_nonzero(out[key]) == 1, key
    assert sum(np.count_nonzero(v) for k, v in out.items() if "lm_head" not in k) == len(placed)


def test_a_pi0_checkpoint_or_a_missing_parameter_is_named():
    keys = openpi_manifest()
    with pytest.raises(WeightsError, match=r"no place in pi0.5: state_proj/bias, state_proj/kernel \(a pi0 checkpoint"):
        to_lerobot(shaped({**keys, "state_proj/kernel": [32, 1024], "state_proj/bias": [1024]}))
    del keys["time_mlp_in/kernel"]
    with pytest.raises(WeightsError, match="has no time_mlp_in/kernel"):
        to_lerobot(shaped(keys))


@pytest.fixture(scope="module")
def reference():
    data = np.load(FIXTURE)
    params = {k[len("param:"):]: data[k] for k in data.files if k.startswith("param:")}
    return params, {k: data[k] for k in data.files if not k.startswith("param:")}


def dummy_flow(params):
    """Our pi0.5 at openpi's dummy size, loaded through the rewrite and our renames."""
    from baselines.pi05.model import Pi05Size, build_flow
    from baselines.pi05.weights import check

    gemma = dict(width=64, layers=4, heads=8, kv_heads=1, head_dim=16, mlp=128, vocab=512)
    size = Pi05Size(text=gemma, vision=dict(width=32, layers=1, heads=2, mlp=128, patch=14, image=224),
                    expert=dict(width=64, mlp=128))
    torch.manual_seed(0)
    flow = build_flow(size, vocab=512, chunk=10, action_dim=32, num_steps=10, video=False).eval()
    tensors = to_lerobot(params)
    ours = {f"flow.{k}": v for k, v in flow.state_dict().items()}
    mapping = check({k: list(v.shape) for k, v in tensors.items()}, {k: list(v.shape) for k, v in ours.items()})
    flow.load_state_dict({v[len("flow."):]: torch.from_numpy(np.ascontiguousarray(tensors[k])).to(ours[v].dtype)
                          for k, v in mapping.items()})
    return flow


def test_an_openpi_folder_as_policy_pretrained_loads_through_the_rewrite(reference, tmp_path, monkeypatch):
    """`load_pretrained` finds openpi's params/ folder and fills every parameter from it (the orbax
    read itself, which needs the openpi-jax extra, is run by scripts/openpi_fixture.py)."""
    from baselines.pi05 import openpi_weights
    from baselines.pi05.weights import has_weights, load_pretrained

    params = reference[0]
    (tmp_path / "params").mkdir()
    (tmp_path / "params/_METADATA").write_text("{}")
    monkeypatch.setattr(openpi_weights, "read_orbax", lambda folder: dict(params))
    holder = torch.nn.Module()
    holder.flow = dummy_flow({k: np.zeros_like(v) for k, v in params.items()})
    assert has_weights(tmp_path) and not has_weights(tmp_path / "params/none")
    note = load_pretrained(holder, tmp_path)
    assert note == f"pi0.5 weights from {tmp_path / 'params'}"
    q = holder.flow.paligemma_with_expert.gemma_expert.model.layers[1].self_attn.q_proj.weight
    want = params["PaliGemma/llm/layers/attn/q_einsum_1/w"][1].transpose(0, 2, 1).reshape(-1, 64)
    assert torch.equal(q.float(), torch.from_numpy(want).to(q.dtype).float())
    with pytest.raises(WeightsError, match="no .*model.safetensors and no openpi params/ folder"):
        load_pretrained(holder, tmp_path / "params/none")


def test_a_real_openpi_pi05_loaded_here_answers_as_openpi_does(reference):
    """Velocity, loss and 10-step sampled actions as openpi's JAX model gave them. LeRobot's pi0 runs
    the transformer in bfloat16 (openpi's reference ran in float32): measured here 0.06 and 0.03 of
    the answers' spread; a mapping with the action expert's k and v swapped gives 1.5 and 0.5, the
    SigLIP heads reversed 0.42 and 0.39, so the bound of 0.15 tells them apart."""
    from scripts.openpi_fixture import fixture_images

    params, ref = reference
    flow = dummy_flow(params)
    captured = {}
    flow.action_out_proj.register_forward_hook(lambda module, args, out: captured.__setitem__("v_t", out))
    images = [torch.from_numpy(i).permute(0, 3, 1, 2) for i in fixture_images()]
    image_masks = [torch.full((2,), bool(m)) for m in ref["camera_mask"]]
    tokens, token_mask = torch.from_numpy(ref["tokens"]).long(), torch.from_numpy(ref["token_mask"])
    noise, actions = torch.from_numpy(ref["noise"]), torch.from_numpy(ref["actions"])
    with torch.no_grad():
        loss = flow.forward(images, image_masks, tokens, token_mask, None, actions, noise.clone(),
                            torch.from_numpy(ref["time"])).mean(-1).float().numpy()
        v_t = captured["v_t"].float().numpy()
        sampled = flow.sample(images, image_masks, tokens, token_mask, 2, noise=noise.clone()).float().numpy()

    def off(ours, theirs):  # the largest difference in units of the reference's spread
        return float(np.abs(ours - theirs).max() / theirs.std())

    moved, moved_ref = sampled - ref["noise"], ref["sampled"] - ref["noise"]  # what the 10 steps did
    print(f"vs openpi: v_t {off(v_t, ref['v_t']):.3f}, sampled displacement {off(moved, moved_ref):.3f} of their "
          f"spread; loss {loss.mean():.4f} vs {ref['loss'].mean():.4f}")
    assert off(v_t, ref["v_t"]) < 0.15 and off(moved, moved_ref) < 0.15
    np.testing.assert_allclose(loss, ref["loss"], rtol=0.05)
