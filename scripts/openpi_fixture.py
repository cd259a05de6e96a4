"""Write the openpi reference fixture: a small real openpi pi0.5, its orbax checkpoint and its outputs.

openpi's own JAX pi0.5 (its code at a pinned commit, as `openpi_manifest.py` extracts it) is
built at openpi's ``dummy`` Gemma size for both experts, with a SigLIP of the ``mu/14`` variant
and a 512-token vocabulary (both patched in: openpi fixes So400m/14 and PaliGemma's vocabulary,
which would make the fixture 1.6 GB), all parameters random (the adaptive norms' zero init
would hide their mapping). It is saved as openpi saves ``params`` (orbax), read back with
`baselines.pi05.openpi_weights.read_orbax`, and written with the model's answers on a fixed
batch: the velocity and the flow-matching loss at a given noise and time (``compute_loss``'s body) and
``sample_actions`` from a given noise (10 Euler steps through the KV cache).

``tests/test_pi05_openpi_weights.py`` loads the same parameters through `to_lerobot` into our
pi0.5 and asks for the same answers, so the rewrite and our pi0.5 itself are checked against
openpi's model, not against our reading of it. Images are not stored: both sides draw them
from `fixture_images`.

    python scripts/openpi_fixture.py /path/to/openpi [--commit SHA] [--out tests/data/openpi_pi05_dummy.npz]
"""

from __future__ import annotations

import sys
import tempfile
import types
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "scripts"))

VOCAB, HORIZON, TOKENS, BATCH = 512, 10, 12, 2
CAMERAS = ("base_0_rgb", "left_wrist_0_rgb", "right_wrist_0_rgb")
CAMERA_MASK = (True, True, False)  # a missing third camera, as openpi pads it


def fixture_images(batch: int = BATCH, size: int = 224) -> list[np.ndarray]:
    """Smooth deterministic (B, H, W, 3) images in [-1, 1], one per camera (drawn, not stored)."""
    y, x = np.meshgrid(np.linspace(0, 1, size), np.linspace(0, 1, size), indexing="ij")
    return [np.stack([np.stack([np.sin(3 * (c + 1) * x + 5 * b * y + k + 0.7 * ch) for ch in range(3)], -1)
                      for b in range(batch)]).astype(np.float32) for k, c in enumerate(range(len(CAMERAS)))]


def patched_model():
    """openpi's Pi0 class and config, with the small SigLIP and vocabulary patched in."""
    import openpi.models.gemma as gemma
    import openpi.models.pi0 as pi0
    from openpi.models import pi0_config

    gemma.PALIGEMMA_VOCAB_SIZE = VOCAB  # read when the embedder is set up
    real = pi0._siglip.Module

    def small_siglip(**kwargs):
        return real(**{**kwargs, "variant": "mu/14"})

    pi0._siglip = types.SimpleNamespace(Module=small_siglip)
    return pi0_config.Pi0Config(pi05=True, paligemma_variant="dummy", action_expert_variant="dummy",
                                action_horizon=HORIZON, max_token_len=TOKENS, dtype="float32")


def randomise(state, seed: int = 0, std: float = 0.15):
    """Every parameter random: norms' scales about their identity, the rest N(0, std) (wide enough
    that attention is far from uniform and every branch moves the velocity)."""
    from flax import traverse_util

    rng = np.random.default_rng(seed)
    flat = traverse_util.flatten_dict(state.to_pure_dict(), sep="/")
    out = {}
    for key, value in flat.items():
        noise = rng.normal(0, std, value.shape).astype(np.float32)
        out[key] = noise + (1.0 if key.endswith("/scale") and "LayerNorm" in key or "encoder_norm/scale" in key else 0)
    state.replace_by_pure_dict(traverse_util.unflatten_dict(out, sep="/"))
    return out


def answers(model, rng: np.random.Generator) -> dict[str, np.ndarray]:
    import jax
    import jax.numpy as jnp
    from openpi.models import model as _model
    from openpi.models.pi0 import make_attn_mask

    images = fixture_images()
    tokens = rng.integers(0, VOCAB, (BATCH, TOKENS)).astype(np.int32)
    token_mask = np.arange(TOKENS)[None] < np.array([[TOKENS - 3], [TOKENS]])
    obs = _model.Observation(images={c: jnp.asarray(i) for c, i in zip(CAMERAS, images, strict=True)},
                             image_masks={c: jnp.full((BATCH,), m) for c, m in zip(CAMERAS, CAMERA_MASK, strict=True)},
                             state=jnp.zeros((BATCH, 32)), tokenized_prompt=jnp.asarray(tokens),
                             tokenized_prompt_mask=jnp.asarray(token_mask))
    actions = rng.normal(0, 0.5, (BATCH, HORIZON, 32)).astype(np.float32)
    noise = rng.normal(0, 1, (BATCH, HORIZON, 32)).astype(np.float32)
    time = np.array([0.3, 0.85], np.float32)
    x_t = time[:, None, None] * noise + (1 - time[:, None, None]) * actions  # compute_loss's body, its draws given
    prefix, prefix_mask, prefix_ar = model.embed_prefix(obs)
    suffix, suffix_mask, suffix_ar, cond = model.embed_suffix(obs, jnp.asarray(x_t), jnp.asarray(time))
    mask = jnp.concatenate([prefix_mask, suffix_mask], 1)
    attn = make_attn_mask(mask, jnp.concatenate([prefix_ar, suffix_ar], 0))
    (_, suffix_out), _ = model.PaliGemma.llm([prefix, suffix], mask=attn, positions=jnp.cumsum(mask, 1) - 1,
                                             adarms_cond=[None, cond])
    v_t = model.action_out_proj(suffix_out[:, -HORIZON:])
    loss = jnp.mean(jnp.square(v_t - (noise - actions)), -1)
    sampled = model.sample_actions(jax.random.key(0), obs, num_steps=10, noise=jnp.asarray(noise))
    return dict(tokens=tokens, token_mask=token_mask, actions=actions, noise=noise, time=time,
                camera_mask=np.array(CAMERA_MASK), v_t=np.asarray(v_t), loss=np.asarray(loss), sampled=np.asarray(sampled))


def main() -> None:
    from openpi_manifest import pinned_openpi

    args = pinned_openpi(__doc__.splitlines()[0], REPO / "tests/data/openpi_pi05_dummy.npz")
    commit = args.commit
    import jax
    import orbax.checkpoint as ocp
    from flax import nnx

    from baselines.pi05.openpi_weights import read_orbax

    model = patched_model().create(jax.random.key(0))
    params_state = nnx.state(model, nnx.Param)
    written = randomise(params_state)
    nnx.update(model, params_state)
    folder = Path(tempfile.mkdtemp()) / "pi05_dummy"
    with ocp.PyTreeCheckpointer() as writer:  # what openpi's save_state writes for "params"
        writer.save(folder / "params", {"params": params_state.to_pure_dict()})
    read = read_orbax(folder)
    assert read.keys() == written.keys() and all(np.array_equal(read[k], written[k]) for k in read), "orbax round trip"
    out = answers(model, np.random.default_rng(1))
    np.savez_compressed(args.out, commit=np.array(commit), **out, **{f"param:{k}": v for k, v in read.items()})
    print(f"{len(read)} parameters ({sum(v.size for v in read.values()):,} values), read back through read_orbax "
          f"from {folder}; loss {out['loss'].mean():.4f}, |sampled| {np.abs(out['sampled']).mean():.4f} -> {args.out}")


if __name__ == "__main__":
    main()
