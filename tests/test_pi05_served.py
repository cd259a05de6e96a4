"""pi0.5 through openpi's websocket protocol, against a fake openpi server on 127.0.0.1."""

from __future__ import annotations

import json
import re
import socket

import numpy as np
import pytest

import roboreel
from baselines.pi05.fake_server import (
    Failing,
    FakeOpenpiServer,
    Replay,
    Sequence,
    Silent,
    WrongShape,
)

FAST = ("suite=PD", "suite.setting=clean", "eval.progress_bar=false", "task=pick_cube",
        "env.camera_width=64", "env.camera_height=64", "policy.model.image_size=[64,64]", "policy.backend=openpi")


def _records(path):
    return [json.loads(x) for x in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def oracle_chunks(tmp_path_factory):
    """The oracle's action chunks on PD-clean pick_cube, bank entries 0 and 1, as it ran them."""
    from tests.conftest import _composer

    tmp = tmp_path_factory.mktemp("oracle-actions")
    cfg = _composer("config")(*FAST[:4], "policy=oracle", "eval.rollouts=2", f"results_dir={tmp}",
                              "policy.model._target_=tests.policies.RecordingOracle",
                              f"+policy.model.record_to={tmp}")
    assert roboreel.run(cfg) == 100.0
    out = []
    for rollout in (0, 1):
        with np.load(tmp / f"rollout{rollout}.npz") as f:
            out.append([f[f"arr_{i}"] for i in range(len(f.files))])
    return out


def _served_run(compose, tmp_path, uri, *extra, policy="expert_pi05"):
    cfg = compose(*FAST, f"policy={policy}", f"policy.server.uri={uri}", f"results_dir={tmp_path}", *extra)
    roboreel.run(cfg)
    return _records(tmp_path / f"PD-clean/{policy}/pick_cube/run0.jsonl")


def test_replayed_oracle_actions_succeed_and_reversed_fail(compose, tmp_path, oracle_chunks):
    """Rollout 0 gets bank entry 0's oracle chunks as they ran; rollout 1 gets entry 1's actions
    in reverse order (one chunk). The rollout ends on success, so rollout 0 takes exactly its
    recorded chunks and the next call is rollout 1's."""
    forward, backward = oracle_chunks
    reverse = [np.concatenate(backward)[::-1]]
    horizon = f"task.max_episode_steps={max(sum(map(len, c)) for c in oracle_chunks) + 20}"
    meta = {"policy": "fake-pi05", "action_horizon": 10}
    with FakeOpenpiServer(Replay([*forward, *reverse]), metadata=meta) as srv:
        recs = _served_run(compose, tmp_path, srv.uri, "eval.rollouts=2", horizon)
    assert [(r["bank_entry"], r["success"]) for r in recs] == [(0, True), (1, False)]
    assert recs[1]["failure_reason"] == "timeout"
    assert recs[0]["versions"]["policy_served_by"] == srv.uri
    assert "action_horizon" in recs[0]["versions"]["policy_server_metadata"]


def _closed_port() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"ws://127.0.0.1:{s.getsockname()[1]}"


def test_server_failures_are_recorded_and_the_run_goes_on(compose, tmp_path):
    """A server error (its traceback as a text frame), a timeout, a wrong action shape, and a
    refused connection: each a recorded policy_error with the server's message; the run goes on."""
    extra = ("task.max_episode_steps=5", "policy.server.timeout_s=0.5", "policy.server.connect_timeout_s=2")
    with FakeOpenpiServer(Sequence(Failing(), Silent(2.0), WrongShape()), lifetime_s=30) as srv:
        recs = _served_run(compose, tmp_path / "served", srv.uri, "eval.rollouts=3", *extra)
    recs += _served_run(compose, tmp_path / "refused", _closed_port(), "eval.rollouts=1", *extra)
    assert [r["failure_reason"] for r in recs] == ["policy_error"] * 4
    for rec, message in zip(recs, ["policy server error.*Traceback.*CUDA out of memory",
                                   "TimeoutError.*timeout_s=0.5",
                                   r"actions of shape \(4, 7\); expected \(H, 8\)",
                                   "unreachable.*ConnectionRefused.*eval.retry_errors=true"], strict=True):
        assert re.search(message, rec["error"], re.S), rec["error"]


def test_the_key_is_read_from_the_variable_the_config_names_and_saved_nowhere(compose, tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOREEL_TEST_KEY", "sk-served")
    extra = ("eval.rollouts=1", "task.max_episode_steps=3", "policy.server.api_key_env=ROBOREEL_TEST_KEY")
    with FakeOpenpiServer(Replay([np.zeros((3, 8))])) as srv:
        _served_run(compose, tmp_path, srv.uri, *extra)
    assert srv.authorization == ["Api-Key sk-served"]
    saved = [p for p in tmp_path.rglob("*") if p.is_file() and "sk-served" in p.read_text(errors="ignore")]
    assert saved == []


def _policy(name, compose, **overrides):
    from hydra.utils import instantiate

    from roboreel.policies.base import EnvSpec

    cfg = compose(f"policy={name}", "policy.backend=openpi", *(f"{k}={v}" for k, v in overrides.items()))
    policy = instantiate(cfg.policy.model)
    spec = EnvSpec(num_envs=2, action_low=-np.ones(8), action_high=np.ones(8), proprio_dim=36,
                   cameras=("front", "hand"), image_size=(64, 64), device="cpu", control_freq=30)
    policy.setup(spec)
    return policy


def test_each_row_sends_what_its_policy_reads(compose, tmp_path):
    """Observation content per row, without the simulator: the demo frames (uniform or around
    the keyframes) with their frame numbers, the prompt (fixed, the task's, the VLM's), the state."""
    from roboreel.demos import uniform_indices
    from roboreel.policies.base import Episode
    from roboreel.vlm import FakeEndpoint
    from roboreel.vlm import Reply as VLMReply
    from tests.test_vlm import NUM_FRAMES, write_demo

    demo = write_demo(tmp_path, "pick_cube", "ND", 80)
    (demo.path / "keyframes.json").write_text(json.dumps({"keyframes": [5, 40], "source": "ground_truth"}))
    demo = type(demo)(demo.path)
    obs = {"proprio": np.arange(72, dtype=np.float32).reshape(2, 36),
           "images": {c: np.zeros((2, 64, 64, 3), np.uint8) for c in ("front", "hand")}}
    seen = {}
    for name in ("vid_pi05_uniform", "vid_pi05_keyframes", "expert_pi05", "vlm_pi05"):
        with FakeOpenpiServer(Replay([np.zeros((2, 8))])) as srv, \
                FakeEndpoint(responder=lambda body: VLMReply("Lift the blue cube.")) as vlm:
            policy = _policy(name, compose, **{"policy.server.uri": srv.uri, "vlm.endpoint.base_url": vlm.url,
                                               "policy.model.demo.size": "[48,48]"} if name.startswith("vid")
                             else {"policy.server.uri": srv.uri, "vlm.endpoint.base_url": vlm.url})
            ep = Episode("pick_cube", "Lift the cube above the table.", demo, None, seed=3)
            policy.reset([ep], np.array([1]))
            chunks = policy.act({"proprio": obs["proprio"][1:], "images": {c: v[1:] for c, v in obs["images"].items()}},
                                np.array([1]))
            assert np.asarray(chunks).shape == (1, 2, 8)
            seen[name] = (srv.responder.seen[0], policy.uses_demo, len(vlm.requests))
            policy.close()
    uniform, keyframes = seen["vid_pi05_uniform"][0], seen["vid_pi05_keyframes"][0]
    assert uniform["observation/demo_frames"] == (32, 48, 48, 3) and uniform["prompt"] == "complete the task"
    assert uniform["observation/demo_frame_ids"] == uniform_indices(NUM_FRAMES, 32).tolist()
    assert {5, 40} <= set(keyframes["observation/demo_frame_ids"]) != set(uniform["observation/demo_frame_ids"])
    assert uniform["observation/state"] == list(range(36, 45))  # sub-env 1's 9 joint positions
    assert uniform["observation/image"] == uniform["observation/wrist_image"] == (224, 224, 3)  # the paper's size
    expert, vlm_row = seen["expert_pi05"], seen["vlm_pi05"]
    assert expert[0]["prompt"] == "Lift the cube above the table." and "observation/demo_frames" not in expert[0]
    assert not expert[1] and expert[2] == 0  # no video, no VLM
    assert vlm_row[0]["prompt"] == "Lift the blue cube." and vlm_row[1] and vlm_row[2] == 1
