"""pi0.5 in process (backend=torch): sizes, training, checkpoint reload, cells through run.py."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

import roboreel
from tests.conftest import _tiny, eval_overrides

TINY = ["vid_pi05_uniform_tiny", "vid_pi05_keyframes_tiny", "expert_pi05_tiny", "vlm_pi05_tiny"]
STEPS = 4
INSTRUCTION = "Lift the blue cube."


@pytest.fixture(scope="module")
def vlm_endpoint():
    """A fake VLM writing the same instruction for every video (training and evaluation)."""
    from roboreel.vlm import FakeEndpoint, Reply

    with FakeEndpoint(responder=lambda body: Reply(INSTRUCTION), lifetime_s=900) as fake:
        yield fake


@pytest.fixture(scope="module")
def trained(standin_data, compose_train, tmp_path_factory, vlm_endpoint):
    """``trained(name) -> (data root, checkpoints dir, trainer)``: each tiny preset trained once a module."""
    done = {}

    def get(name):
        if name not in done:
            with pytest.MonkeyPatch.context() as mp:  # the VLM row's training videos get instructions
                mp.setenv("ROBOREEL_VLM_BASE_URL", vlm_endpoint.url)
                done[name] = _tiny(name, STEPS, standin_data, compose_train, tmp_path_factory)
        return done[name]

    return get


@pytest.fixture(scope="module")
def full_flow():
    """The full preset (the video-conditioned pi0.5 at the paper's size), built on the meta device."""
    from baselines.pi05.model import Pi05Size, build_flow

    with torch.device("meta"):
        return build_flow(Pi05Size(), vocab=257152, chunk=50, action_dim=32, num_steps=10, video=True)


def test_full_preset_has_pi05s_size_without_allocating(full_flow):
    flow = full_flow
    total = sum(p.numel() for p in flow.parameters())
    encoder = sum(p.numel() for p in flow.demo_encoder.parameters())
    print(f"pi0.5 full preset: {total / 1e9:.3f} B parameters (pi0.5: about 3.3 B); demo encoder {encoder / 1e6:.2f} M "
          "(the paper: about 6.5 M)")
    assert abs(total / 3.3e9 - 1) < 0.05 and encoder == 6_359_808
    assert all(p.device.type == "meta" for p in flow.parameters())


def test_lerobot_pi05_manifest_maps_onto_the_full_preset(full_flow):
    """Every key of LeRobot's pi05_base layout (the committed manifest, read from its code) has a
    place of the same shape in our full preset, and every parameter but the demo encoder is covered."""
    from baselines.pi05.weights import WeightsError, check, manifest

    ours = {f"flow.{k}": list(v.shape) for k, v in full_flow.state_dict().items()}
    keys = manifest()
    mapping = check(keys, ours)
    assert len(mapping) == len(keys) - 1  # the expert's lm_head is dropped
    assert {k for k in ours if k not in set(mapping.values())} == {
        f"flow.demo_encoder.{n}" for n in ("pos.weight", "pos.bias", "joint.weight", "joint.bias")}
    bad = dict(keys)
    bad["model.time_mlp_in.weight"] = [1024, 7]
    with pytest.raises(WeightsError, match=r"another shape.*time_mlp_in.weight \[1024, 7\] vs \[1024, 1024\]"):
        check(bad, ours)
    with pytest.raises(WeightsError, match="no place in this model: model.extra.weight"):
        check({**keys, "model.extra.weight": [1]}, ours)
    del bad["model.time_mlp_in.weight"]
    with pytest.raises(WeightsError, match="not in the checkpoint: flow.time_mlp_in.weight"):
        check(bad, ours)


@pytest.mark.parametrize("name", TINY)
def test_tiny_trains_and_reloads_to_equal_outputs(name, trained):
    from baselines.pi05.policy import load_net
    from roboreel.training import checkpoint as ckpt_io

    _, ckpts, trainer = trained(name)
    ckpt = ckpt_io.load(ckpts / f"{name}/ND/last.pt")
    assert ckpt["step"] == STEPS and ckpt["weights"].startswith("random init")
    batch = trainer.learner.batch(trainer.data, np.random.default_rng(5), 3)
    if name.startswith("vlm"):
        assert batch["prompts"] == [INSTRUCTION] * 3
    elif name.startswith("expert"):
        assert batch["prompts"] == ["Lift the cube above the table."] * 3
    else:
        assert batch["demo"][0].shape[:2] == (3, 8) and batch["prompts"] == ["complete the task"] * 3
    noise = torch.randn(3, 8, 8, generator=torch.Generator().manual_seed(0))

    def chunk(net):
        return net.act(batch["images"], batch["proprio"], batch["prompts"], batch["demo"], noise.clone())

    reloaded = load_net(ckpt)
    assert np.array_equal(chunk(trainer.ema.model.eval()), chunk(reloaded))
    assert chunk(reloaded).shape == (3, 8, 8)
    if batch["demo"] is not None:  # the frozen tower's cached demo features give the loss of fresh ones
        losses = []
        for cache in (False, True, True):  # uncached, cache filled, cache read
            trainer.learner.cache_features = cache
            torch.manual_seed(3)
            losses.append(float(trainer.learner.loss(reloaded, batch)[0]))
        assert losses[0] == pytest.approx(losses[1], rel=1e-2) and losses[1] == losses[2]


@pytest.mark.parametrize("name", ["vid_pi05_uniform_tiny", "vlm_pi05_tiny"])
def test_two_rollout_cell_through_run_py(name, trained, compose, tmp_path, vlm_endpoint):
    """A cell through run.py; the VLM row's with no endpoint at all, its cache filled ahead by
    python -m roboreel.vlm instruct (as before a sweep): no request during the run."""
    from roboreel.vlm.__main__ import main as vlm_main

    root, ckpts, _ = trained(name)
    if name.startswith("vlm"):
        assert vlm_main(["instruct", "suite=ND", "task=pick_cube", "split=eval", "ids=80-81", f"data.root={root}",
                         f"vlm.endpoint.base_url={vlm_endpoint.url}"]) == 0
    asked = len(vlm_endpoint.requests)
    cfg = compose(*eval_overrides(root, ckpts, tmp_path, "eval.rollouts=2", "task.max_episode_steps=10",
                                  "vlm.endpoint.base_url=null", policy=name))
    roboreel.run(cfg)
    assert len(vlm_endpoint.requests) == asked
    recs = [json.loads(x) for x in (tmp_path / f"ND/{name}/pick_cube/run0.jsonl").read_text().splitlines()]
    assert len(recs) == 2 and all(r["error"] is None and r["steps"] == 10 for r in recs)
    assert recs[0]["versions"]["policy_checkpoint_step"] == STEPS and recs[0]["demo_id"] == 80
    from roboreel.results import aggregate_results

    frame = aggregate_results(tmp_path, expected_runs=1, expected_rollouts=2, charts=False)["ND"]
    assert list(frame["policy"]) == [name] and "tiny preset): the tiny preset" in (tmp_path / "ND/table.tex").read_text()


def test_state_and_noise_are_per_sub_env(trained, compose):
    """The batched contract's policy-isolation check: sub-env 0's rollout is the same whatever
    video sub-env 1 is shown (its demo prefix and its flow noise are its own)."""
    from tests.conftest import sub_env0_outcomes

    root, ckpts, _ = trained("vid_pi05_uniform_tiny")
    cfg = compose(*eval_overrides(root, ckpts, "/tmp/unused", "task.max_episode_steps=12",
                                  policy="vid_pi05_uniform_tiny"))
    a, b = sub_env0_outcomes(cfg, root)
    assert a.error is None and a.action_sha256 == b.action_sha256 and a.final_state_sha256 == b.final_state_sha256


def test_pretrained_lerobot_layout_loads_into_a_fresh_model(trained, tmp_path):
    """A checkpoint in LeRobot's pi0.5 layout (a trained tiny model written under LeRobot's names)
    loads through policy.pretrained into a freshly initialised model, which then acts identically."""
    from safetensors.torch import save_file

    from baselines.pi05.net import Pi05Net
    from baselines.pi05.policy import load_net
    from roboreel.training import checkpoint as ckpt_io

    _, ckpts, trainer = trained("expert_pi05_tiny")
    ckpt = ckpt_io.load(ckpts / "expert_pi05_tiny/ND/last.pt")
    source = load_net(ckpt)

    def lerobot_name(key):
        return "model." + key[len("flow."):].replace(".inner.", ".").replace(".modulation.", ".dense.")

    tensors = {lerobot_name(k): v.clone().contiguous() for k, v in source.state_dict().items() if k.startswith("flow.")}
    save_file(tensors, str(tmp_path / "model.safetensors"))
    args = ckpt["model_args"]
    torch.manual_seed(123)  # another initialisation than the source's
    fresh = Pi05Net(tokenizer_json=args["tokenizer_json"], stats=ckpt["stats"], video=False, cameras=args["cameras"],
                    pretrained=str(tmp_path), **args["net"]).eval()
    assert fresh.weights_note == f"pi0.5 weights from {tmp_path / 'model.safetensors'}"
    batch = trainer.learner.batch(trainer.data, np.random.default_rng(2), 2)
    noise = torch.randn(2, 8, 8, generator=torch.Generator().manual_seed(1))
    out = [net.act(batch["images"], batch["proprio"], batch["prompts"], None, noise.clone()) for net in (source, fresh)]
    assert np.array_equal(*out)


def test_grad_checkpointing_recomputes_the_mlps_to_equal_gradients():
    """`net.grad_checkpointing` (the VLM row's recipe): the same loss and gradients, fewer bytes kept
    for the backward pass, and the parameter names (so checkpoints and pretrained weights) unchanged."""
    from baselines.pi05.model import Pi05Size, build_flow

    gemma = dict(width=64, layers=2, heads=4, kv_heads=1, head_dim=16, mlp=256, vocab=64)
    size = Pi05Size(text=gemma, vision=dict(width=32, layers=1, heads=2, mlp=64, patch=14, image=56),
                    expert=dict(width=32, mlp=128))
    g = torch.Generator().manual_seed(0)
    images = [torch.rand(2, 3, 56, 56, generator=g) * 2 - 1]
    tokens, mask = torch.randint(0, 64, (2, 6), generator=g), torch.ones(2, 6, dtype=torch.bool)
    actions, noise = torch.randn(2, 4, 8, generator=g), torch.randn(2, 4, 8, generator=g)
    runs = []
    for recompute in (False, True):
        torch.manual_seed(0)
        flow = build_flow(size, vocab=64, chunk=4, action_dim=8, num_steps=2, video=False,
                          grad_checkpointing=recompute).train()
        kept = []

        def pack(t, kept=kept):
            kept.append(t.numel() * t.element_size())
            return t

        with torch.autograd.graph.saved_tensors_hooks(pack, lambda t: t):
            loss = flow.forward(images, [torch.ones(2, dtype=torch.bool)], tokens, mask, None, actions, noise.clone(),
                                torch.tensor([0.3, 0.7])).mean()
        loss.backward()
        grads = {n: p.grad.float().clone() for n, p in flow.named_parameters() if p.grad is not None}
        runs.append((flow, loss.item(), grads, sum(kept)))
    (plain, loss_a, grads_a, kept_a), (recomputed, loss_b, grads_b, kept_b) = runs
    print(f"bytes kept for the backward pass: {kept_a:,} plain, {kept_b:,} with the MLPs recomputed")
    assert type(recomputed.paligemma_with_expert.gemma_expert.model.layers[0].mlp.inner).__name__ == "RecomputedGemmaMLP"
    assert list(plain.state_dict()) == list(recomputed.state_dict())
    assert loss_a == loss_b and grads_a.keys() == grads_b.keys() and len(grads_a) > 20
    assert all(torch.allclose(grads_a[n], grads_b[n], rtol=1e-3, atol=1e-5) for n in grads_a)
    assert kept_b < 0.8 * kept_a
