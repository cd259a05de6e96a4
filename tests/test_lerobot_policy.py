"""LeRobot both ways: our export trained by LeRobot's own `lerobot-train`, its checkpoint evaluated by run.py."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import roboreel
from baselines.lerobot.checkpoint import LeRobotCheckpointError
from roboreel.policies.learned import VisualMismatchError
from tests.conftest import _composer

LEROBOT_TRAIN = Path(sys.executable).with_name("lerobot-train")
pytestmark = pytest.mark.skipif(not LEROBOT_TRAIN.is_file(), reason="the lerobot extra is not installed")
# A tiny ACT: LeRobot's ResNet-18 backbone (random init: nothing is downloaded) and a 1+1-layer transformer.
TINY_ACT = ("--policy.type=act", "--policy.device=cpu", "--policy.push_to_hub=false", "--policy.dim_model=32",
            "--policy.n_heads=2", "--policy.dim_feedforward=64", "--policy.n_encoder_layers=1",
            "--policy.n_decoder_layers=1", "--policy.chunk_size=8", "--policy.n_action_steps=4",
            "--policy.use_vae=false", "--policy.pretrained_backbone_weights=null")


# A tiny Diffusion Policy reading a 2-step observation history.
TINY_DIFFUSION = ("--policy.type=diffusion", "--policy.device=cpu", "--policy.push_to_hub=false",
                  "--policy.down_dims=[32,64]", "--policy.n_obs_steps=2", "--policy.horizon=8",
                  "--policy.n_action_steps=4", "--policy.num_inference_steps=2", "--policy.crop_shape=[56,56]",
                  "--policy.spatial_softmax_num_keypoints=8", "--policy.diffusion_step_embed_dim=32",
                  "--policy.pretrained_backbone_weights=null")


@pytest.fixture(scope="module")
def export(standin_data, tmp_path_factory):
    """The session's two pick_cube trajectories as a LeRobot dataset."""
    from roboreel.collect.lerobot_export import export_lerobot

    return export_lerobot(standin_data / "robot" / "pick_cube" / "ND", tmp_path_factory.mktemp("lerobot") / "export",
                          log=None)


def lerobot_train(export: Path, out: Path, policy: tuple[str, ...], steps: int) -> Path:
    """LeRobot's own `lerobot-train` on the export; its last `pretrained_model` folder."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}
    done = subprocess.run([str(LEROBOT_TRAIN), "--dataset.repo_id=roboreel/pick_cube-ND", f"--dataset.root={export}",
                           *policy, f"--steps={steps}", "--batch_size=2", f"--save_freq={steps}", "--num_workers=0",
                           "--log_freq=1", "--eval_freq=0", "--wandb.enable=false", f"--output_dir={out}", "--seed=0"],
                          cwd=out.parent, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    folder = out / "checkpoints" / "last" / "pretrained_model"
    assert (folder / "config.json").is_file() and (folder / "model.safetensors").is_file()
    return folder


@pytest.fixture(scope="module")
def act_checkpoint(standin_data, export):
    """A tiny ACT trained 4 steps by lerobot-train on the export."""
    return standin_data, export, lerobot_train(export, export.parent / "act", TINY_ACT, steps=4)


def _run(pretrained, tmp_path, *extra, label="ND"):
    cfg = _composer("config")("suite=ND", "task=pick_cube", "policy=lerobot", f"policy.pretrained={pretrained}",
                              "eval.rollouts=2", "task.max_episode_steps=12", "eval.progress_bar=false",
                              f"results_dir={tmp_path}", *extra)
    roboreel.run(cfg)
    return [json.loads(x) for x in (tmp_path / label / "lerobot" / "pick_cube" / "run0.jsonl").read_text().splitlines()]


def test_a_lerobot_train_checkpoint_is_evaluated_with_one_override(act_checkpoint, tmp_path):
    _, _, folder = act_checkpoint
    serial = _run(folder, tmp_path / "serial")
    assert [r["rollout"] for r in serial] == [0, 1] and all(r["failure_reason"] == "timeout" for r in serial)
    versions = serial[0]["versions"]
    assert versions["policy_lerobot_type"] == "act" and versions["policy_policy_class"] == "ACTPolicy"
    assert versions["policy_preset"] == "external" and len(versions["policy_checkpoint_sha256"]) == 64
    assert serial[0]["preset"] == "external"
    meta = json.loads((tmp_path / "serial/ND/lerobot/policy.json").read_text())
    assert meta["display_name"] == "ACT (LeRobot)"
    workers = _run(folder, tmp_path / "workers", "eval.executor=workers", "eval.workers=2")
    keys = ("steps", "action_sha256", "final_state_sha256", "config_hash")
    assert [[r[k] for k in keys] for r in serial] == [[r[k] for k in keys] for r in workers]


def test_a_diffusion_policy_keeps_one_history_a_sub_env_and_the_same_records_in_any_executor(export, tmp_path):
    """Diffusion reads n_obs_steps = 2 observations a decision: the loop hands it the step before each
    one (`history_steps`), and its sampling noise is the rollout's, so serial and workers agree."""
    folder = lerobot_train(export, export.parent / "diffusion", TINY_DIFFUSION, steps=2)
    serial = _run(folder, tmp_path / "serial")
    workers = _run(folder, tmp_path / "workers", "eval.executor=workers", "eval.workers=2")
    assert serial[0]["versions"]["policy_lerobot_type"] == "diffusion"
    keys = ("steps", "action_sha256", "final_state_sha256")
    assert [[r[k] for k in keys] for r in serial] == [[r[k] for k in keys] for r in workers]
    assert serial[0]["action_sha256"] != serial[1]["action_sha256"]  # two rollouts, two noise streams


def test_it_answers_chunks_of_its_n_action_steps(act_checkpoint, compose):
    """One call gives n_action_steps (4) actions a sub-env, batched: the executor's queue runs them."""
    import numpy as np
    from hydra.utils import instantiate

    from roboreel.policies.base import EnvSpec, Episode

    _, _, folder = act_checkpoint
    policy = instantiate(compose("policy=lerobot", f"policy.pretrained={folder}").policy.model)
    spec = EnvSpec(num_envs=3, action_low=-np.ones(8), action_high=np.ones(8), proprio_dim=36,
                   cameras=policy.cameras, image_size=(64, 64), device="cpu", control_freq=30,
                   robot_uids=policy.signature["robot_uids"])
    policy.setup(spec)
    policy.reset([Episode("pick_cube", "Pick up the cube.", None, None, seed=s) for s in (1, 2)], np.array([0, 2]))
    obs = {"proprio": np.zeros((2, 36), np.float32),
           "images": {c: np.zeros((2, 64, 64, 3), np.uint8) for c in policy.cameras}}
    assert np.asarray(policy.act(obs, np.array([0, 2]))).shape == (2, 4, 8)


def _broken(folder: Path, tmp_path: Path, edit) -> Path:
    copy = tmp_path / "broken"
    shutil.copytree(folder, copy)
    config = json.loads((copy / "config.json").read_text())
    edit(config)
    (copy / "config.json").write_text(json.dumps(config))
    return copy


@pytest.mark.parametrize("edit, message", [
    (lambda c: c.update(type="nonesuch"), r"cannot build a policy of type 'nonesuch'"),
    (lambda c: c["input_features"].update({"observation.images.wrist": c["input_features"].pop(
        "observation.images.hand")}), r"observation.images.wrist: no camera 'wrist' in the rig"),
    (lambda c: c["input_features"]["observation.state"].update(shape=[10]), r"observation.state of shape \[10\]"),
    (lambda c: c["output_features"]["action"].update(shape=[7]), r"action of shape \[7\].*8-d absolute joint targets"),
])
def test_a_checkpoint_it_cannot_evaluate_is_refused_with_the_fix(act_checkpoint, tmp_path, edit, message):
    _, _, folder = act_checkpoint
    with pytest.raises(LeRobotCheckpointError, match=message):
        _run(_broken(folder, tmp_path, edit), tmp_path / "results")


def test_a_folder_that_is_not_a_checkpoint_names_the_one_to_give(act_checkpoint, tmp_path):
    _, _, folder = act_checkpoint
    run_dir = folder.parents[2]  # lerobot-train's output_dir
    with pytest.raises(LeRobotCheckpointError, match=r"not a LeRobot checkpoint.*policy.pretrained=.*checkpoints/last/"):
        _run(run_dir, tmp_path)


def test_another_camera_size_than_the_exports_is_the_visual_mismatch(act_checkpoint, tmp_path):
    _, _, folder = act_checkpoint
    with pytest.raises(VisualMismatchError, match=r"camera size: trained at \[64, 64\], evaluated at \[32, 32\]"):
        _run(folder, tmp_path, "env.camera_width=32", "env.camera_height=32")


def test_a_policy_whose_backbone_is_not_in_the_offline_cache_names_the_repo_to_fetch(act_checkpoint, tmp_path):
    """SmolVLA builds its VLM's config and processor from the hub before any weight is read."""
    from lerobot.configs.policies import PreTrainedConfig

    from baselines.lerobot.policy import LeRobotPolicy

    _, _, folder = act_checkpoint
    act = PreTrainedConfig.from_pretrained(str(folder))
    smolvla = PreTrainedConfig.get_choice_class("smolvla")(
        input_features=act.input_features, output_features=act.output_features, device="cpu",
        vlm_model_name="roboreel-test/no-such-vlm")  # never in a cache, so the test cannot depend on one
    copy = tmp_path / "smolvla"
    shutil.copytree(folder, copy)
    smolvla._save_pretrained(copy)
    with pytest.raises(LeRobotCheckpointError, match=r"smolvla builds parts of itself from the Hugging Face hub "
                                                     r"\(roboreel-test/no-such-vlm.*HF_HUB_OFFLINE=1"):
        LeRobotPolicy(pretrained=str(copy), device="cpu")
